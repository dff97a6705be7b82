#include <drape/metrics.hpp>

#include <drape/constraints.hpp>
#include <drape/parallel.hpp>

#include <algorithm>
#include <cmath>

namespace drape {

MetricsRecorder::MetricsRecorder(const ClothTopology& topology, const std::vector<Solid>& solids, const Vec3& gravity,
                                 MetricsConfig config)
    : topology_(topology), solids_(solids), gravity_(gravity), config_(config) {}

void MetricsRecorder::start(const ClothState& state) {
  const std::size_t n = state.size();
  acc_.previous_x = state.x;
  acc_.previous_phi.resize(n);
  nearest_.resize(n);
  nearest_solids(solids_, state.x, nearest_);
  for (std::size_t i = 0; i < n; ++i) acc_.previous_phi[i] = nearest_[i].sdf.phi;
  acc_.phi_mean.assign(n, 0.0);
  acc_.phi_m2.assign(n, 0.0);
  acc_.always_in_contact.assign(n, 1);
  acc_.window_samples = 0;
  acc_.jitter_sum_sq = acc_.normal_speed_sum_sq = 0.0;
  acc_.jitter_count = 0;
  acc_.max_penetration = acc_.max_strain = 0.0f;
  acc_.centroid0 = Vec3::Zero();
  for (const Vec3& x : state.x) acc_.centroid0 += x;
  if (n > 0) acc_.centroid0 /= static_cast<float>(n);
  acc_.slide_t.clear();
  acc_.slide_s.clear();
}

SubstepMetrics MetricsRecorder::record(double t, const ClothState& state, std::size_t contacts) {
  const std::size_t n = state.size();
  const bool after_landing = t >= config_.penetration_after;
  const bool in_window = t >= config_.window_begin && t <= config_.window_end;
  const float band = config_.contact_band;
  SubstepMetrics row;
  row.t = t;
  row.contacts = contacts;
  row.centre_y = state.x[topology_.center_vertex].y();

  if (in_window) ++acc_.window_samples;
  // The solids as the stepper placed them at this substep: phi in their frames at time t.
  nearest_.resize(n);
  nearest_solids(solids_, state.x, nearest_);
  // Each vertex updates its own entries of acc_; the sums over vertices are split the same way for
  // any thread count, so they too are the same to the bit.
  struct Sums {
    double displacement = 0.0, contact_dphi_sq = 0.0, jitter_sq = 0.0, normal_speed_sq = 0.0;
    std::size_t contact_pairs = 0, jitter_count = 0;
    float penetration = 0.0f;
    Sums operator+(const Sums& o) const {
      return {displacement + o.displacement, contact_dphi_sq + o.contact_dphi_sq, jitter_sq + o.jitter_sq,
              normal_speed_sq + o.normal_speed_sq,  contact_pairs + o.contact_pairs,
              jitter_count + o.jitter_count,        std::max(penetration, o.penetration)};
    }
  };
  const Sums sums = parallel_deterministic_fold(
      0, n, 2048, Sums{},
      [&](const ChunkRange& range, Sums sum) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const Vec3& x = state.x[i];
          sum.displacement += (x - acc_.previous_x[i]).norm();
          const SolidSample& nearest = nearest_[i];
          const SdfSample& sdf = nearest.sdf;
          sum.penetration = std::max(sum.penetration, -sdf.phi);
          const bool in_contact = sdf.phi < band;
          if (in_contact && acc_.previous_phi[i] < band) {
            const double dphi = static_cast<double>(sdf.phi) - acc_.previous_phi[i];
            sum.contact_dphi_sq += dphi * dphi;
            ++sum.contact_pairs;
            if (in_window) {
              sum.jitter_sq += dphi * dphi;
              const double vn = sdf.grad.dot(state.v[i] - solids_[nearest.solid].surface_velocity(x));
              sum.normal_speed_sq += vn * vn;
              ++sum.jitter_count;
            }
          }
          if (in_window) {
            if (!in_contact) acc_.always_in_contact[i] = 0;
            // Welford's update of the mean and second moment of phi over the window.
            const double delta = sdf.phi - acc_.phi_mean[i];
            acc_.phi_mean[i] += delta / static_cast<double>(acc_.window_samples);
            acc_.phi_m2[i] += delta * (sdf.phi - acc_.phi_mean[i]);
          }
          acc_.previous_phi[i] = sdf.phi;
          acc_.previous_x[i] = x;
        }
        return sum;
      },
      std::plus<>());
  acc_.jitter_sum_sq += sums.jitter_sq;
  acc_.normal_speed_sum_sq += sums.normal_speed_sq;
  acc_.jitter_count += sums.jitter_count;
  row.penetration = std::max(sums.penetration, 0.0f);
  row.mean_displacement = n > 0 ? static_cast<float>(sums.displacement / static_cast<double>(n)) : 0.0f;
  if (sums.contact_pairs > 0)
    row.contact_normal_rms = static_cast<float>(std::sqrt(sums.contact_dphi_sq / static_cast<double>(sums.contact_pairs)));
  if (after_landing) acc_.max_penetration = std::max(acc_.max_penetration, row.penetration);

  if (in_window) acc_.max_strain = std::max(acc_.max_strain, max_strain(topology_.stretch, state.x).strain);
  if (config_.slide_direction && n > 0) {
    Vec3 centroid = Vec3::Zero();
    for (const Vec3& x : state.x) centroid += x;
    centroid /= static_cast<float>(n);
    row.downhill = (centroid - acc_.centroid0).dot(*config_.slide_direction);
    if (t >= config_.slide_begin && t <= config_.slide_end) {
      acc_.slide_t.push_back(t);
      acc_.slide_s.push_back(*row.downhill);
    }
  }
  return row;
}

MetricsSummary MetricsRecorder::summary() const {
  MetricsSummary m;
  m.max_penetration = acc_.max_penetration;
  m.max_strain = acc_.max_strain;
  m.jitter_samples = acc_.jitter_count;
  if (acc_.jitter_count > 0) {
    m.jitter_rms = static_cast<float>(std::sqrt(acc_.jitter_sum_sq / static_cast<double>(acc_.jitter_count)));
    m.normal_speed_rms = static_cast<float>(std::sqrt(acc_.normal_speed_sum_sq / static_cast<double>(acc_.jitter_count)));
  }
  if (acc_.window_samples > 1) {
    double sum_std = 0.0;
    for (std::size_t i = 0; i < acc_.always_in_contact.size(); ++i) {
      if (!acc_.always_in_contact[i]) continue;
      sum_std += std::sqrt(acc_.phi_m2[i] / static_cast<double>(acc_.window_samples));
      ++m.steady_contact_vertices;
    }
    if (m.steady_contact_vertices > 0)
      m.normal_std = static_cast<float>(sum_std / static_cast<double>(m.steady_contact_vertices));
  }
  if (config_.slide_direction && acc_.slide_t.size() >= 3) {
    // Least squares s(t) = a + b t + c t^2 / 2, with t centred for conditioning.
    const double tm = 0.5 * (acc_.slide_t.front() + acc_.slide_t.back());
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < acc_.slide_t.size(); ++k) {
      const double tau = acc_.slide_t[k] - tm;
      const Eigen::Vector3d row(1.0, tau, 0.5 * tau * tau);
      ata += row * row.transpose();
      atb += row * acc_.slide_s[k];
    }
    const double accel = ata.ldlt().solve(atb)[2];
    m.slide_accel = static_cast<float>(accel);
    // Expected: g (sin theta - mu cos theta) = g.d - mu |g.n| with n the solid's normal under the sheet.
    if (config_.slide_solid < solids_.size()) {
      const Solid& solid = solids_[config_.slide_solid];
      const Vec3 n = solid.shape.sample(acc_.centroid0).grad;
      const double expected = gravity_.dot(*config_.slide_direction) - solid.friction * std::abs(gravity_.dot(n));
      if (expected > 0.0) {
        m.slide_accel_expected = static_cast<float>(expected);
        m.slide_accel_ratio = static_cast<float>(accel / expected);
      }
    }
  }
  return m;
}

}  // namespace drape
