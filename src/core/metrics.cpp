#include <drape/metrics.hpp>

#include <algorithm>
#include <cmath>

namespace drape {

MetricsRecorder::MetricsRecorder(const ClothTopology& topology, const std::vector<Solid>& solids, const Vec3& gravity,
                                 MetricsConfig config)
    : topology_(topology), solids_(solids), gravity_(gravity), config_(config) {}

void MetricsRecorder::start(const ClothState& state) {
  const std::size_t n = state.size();
  previous_x_ = state.x;
  previous_phi_.resize(n);
  for (std::size_t i = 0; i < n; ++i) previous_phi_[i] = sample_solids(solids_, state.x[i]).phi;
  phi_mean_.assign(n, 0.0);
  phi_m2_.assign(n, 0.0);
  always_in_contact_.assign(n, 1);
  window_samples_ = 0;
  jitter_sum_sq_ = normal_speed_sum_sq_ = 0.0;
  jitter_count_ = 0;
  max_penetration_ = max_strain_ = 0.0f;
  centroid0_ = Vec3::Zero();
  for (const Vec3& x : state.x) centroid0_ += x;
  if (n > 0) centroid0_ /= static_cast<float>(n);
  slide_t_.clear();
  slide_s_.clear();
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

  double displacement = 0.0, contact_dphi_sq = 0.0;
  std::size_t contact_pairs = 0;
  Vec3 centroid = Vec3::Zero();
  if (in_window) ++window_samples_;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = state.x[i];
    displacement += (x - previous_x_[i]).norm();
    centroid += x;
    // The solids as the stepper placed them at this substep: phi in their frames at time t.
    const SolidSample nearest = nearest_solid(solids_, x);
    const SdfSample& sdf = nearest.sdf;
    row.penetration = std::max(row.penetration, -sdf.phi);
    const bool in_contact = sdf.phi < band;
    if (in_contact && previous_phi_[i] < band) {
      const double dphi = static_cast<double>(sdf.phi) - previous_phi_[i];
      contact_dphi_sq += dphi * dphi;
      ++contact_pairs;
      if (in_window) {
        jitter_sum_sq_ += dphi * dphi;
        const double vn = sdf.grad.dot(state.v[i] - solids_[nearest.solid].surface_velocity(x));
        normal_speed_sum_sq_ += vn * vn;
        ++jitter_count_;
      }
    }
    if (in_window) {
      if (!in_contact) always_in_contact_[i] = 0;
      // Welford's update of the mean and second moment of phi over the window.
      const double delta = sdf.phi - phi_mean_[i];
      phi_mean_[i] += delta / static_cast<double>(window_samples_);
      phi_m2_[i] += delta * (sdf.phi - phi_mean_[i]);
    }
    previous_phi_[i] = sdf.phi;
    previous_x_[i] = x;
  }
  row.penetration = std::max(row.penetration, 0.0f);
  row.mean_displacement = n > 0 ? static_cast<float>(displacement / static_cast<double>(n)) : 0.0f;
  if (contact_pairs > 0) row.contact_normal_rms = static_cast<float>(std::sqrt(contact_dphi_sq / static_cast<double>(contact_pairs)));
  if (after_landing) max_penetration_ = std::max(max_penetration_, row.penetration);

  if (in_window) {
    for (const DistanceConstraint& c : topology_.stretch.constraints) {
      if (c.rest <= 0.0f) continue;
      const float strain = std::abs((state.x[c.a] - state.x[c.b]).norm() / c.rest - 1.0f);
      max_strain_ = std::max(max_strain_, strain);
    }
  }
  if (config_.slide_direction && n > 0) {
    centroid /= static_cast<float>(n);
    row.downhill = (centroid - centroid0_).dot(*config_.slide_direction);
    if (t >= config_.slide_begin && t <= config_.slide_end) {
      slide_t_.push_back(t);
      slide_s_.push_back(*row.downhill);
    }
  }
  return row;
}

MetricsSummary MetricsRecorder::summary() const {
  MetricsSummary m;
  m.max_penetration = max_penetration_;
  m.max_strain = max_strain_;
  m.jitter_samples = jitter_count_;
  if (jitter_count_ > 0) {
    m.jitter_rms = static_cast<float>(std::sqrt(jitter_sum_sq_ / static_cast<double>(jitter_count_)));
    m.normal_speed_rms = static_cast<float>(std::sqrt(normal_speed_sum_sq_ / static_cast<double>(jitter_count_)));
  }
  if (window_samples_ > 1) {
    double sum_std = 0.0;
    for (std::size_t i = 0; i < always_in_contact_.size(); ++i) {
      if (!always_in_contact_[i]) continue;
      sum_std += std::sqrt(phi_m2_[i] / static_cast<double>(window_samples_));
      ++m.steady_contact_vertices;
    }
    if (m.steady_contact_vertices > 0)
      m.normal_std = static_cast<float>(sum_std / static_cast<double>(m.steady_contact_vertices));
  }
  if (config_.slide_direction && slide_t_.size() >= 3) {
    // Least squares s(t) = a + b t + c t^2 / 2, with t centred for conditioning.
    const double tm = 0.5 * (slide_t_.front() + slide_t_.back());
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < slide_t_.size(); ++k) {
      const double tau = slide_t_[k] - tm;
      const Eigen::Vector3d row(1.0, tau, 0.5 * tau * tau);
      ata += row * row.transpose();
      atb += row * slide_s_[k];
    }
    const double accel = ata.ldlt().solve(atb)[2];
    m.slide_accel = static_cast<float>(accel);
    // Expected: g (sin theta - mu cos theta) = g.d - mu |g.n| with n the solid's normal under the sheet.
    if (config_.slide_solid < solids_.size()) {
      const Solid& solid = solids_[config_.slide_solid];
      const Vec3 n = solid.shape.sample(centroid0_).grad;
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
