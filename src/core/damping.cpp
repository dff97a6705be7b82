#include <drape/damping.hpp>
#include <drape/parallel.hpp>

#include "lanes.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>

namespace drape {
namespace {

/// Mass-weighted sums about the origin: mass, first moments of x and v, angular momentum, and the
/// second moments sum m x x^T (six entries), from which the inertia tensor follows. Shifted to the
/// centre of mass once, at the end.
struct Moments {
  double mass = 0;
  Eigen::Vector3d mx = Eigen::Vector3d::Zero(), mv = Eigen::Vector3d::Zero(), angular = Eigen::Vector3d::Zero();
  std::array<double, 6> second{};  // xx, yy, zz, xy, xz, yz of sum m x x^T

  void join(const Moments& o) {
    mass += o.mass;
    mx += o.mx;
    mv += o.mv;
    angular += o.angular;
    for (std::size_t k = 0; k < second.size(); ++k) second[k] += o.second[k];
  }
  /// sum m (|x|^2 I - x x^T), the inertia tensor about the origin.
  Eigen::Matrix3d inertia() const {
    const auto& [xx, yy, zz, xy, xz, yz] = second;
    Eigen::Matrix3d i;
    i << yy + zz, -xy, -xz, -xy, xx + zz, -yz, -xz, -yz, xx + yy;
    return i;
  }
};

/// The moments of the vertices [begin, end), four at a time in float lanes about the first of them,
/// r: offsets d = x - r within a piece are the piece's own size, not its distance from the
/// origin, so float keeps about seven digits of each sum. Moved to the origin in double:
/// sum m (r + d) = M r + sum m d, sum m (r + d) x v = r x sum m v + sum m d x v, and
/// sum m (r + d)(r + d)^T = M r r^T + r (sum m d)^T + (sum m d) r^T + sum m d d^T.
Moments piece_moments(std::span<const Vec3> x, std::span<const Vec3> v, std::span<const float> mass,
                      std::size_t begin, std::size_t end) {
  using namespace lanes;
  const Vec3 r = x[begin];
  const V3 origin = V3::splat(r);
  F4 m_sum = splat(0.0f), s[6] = {m_sum, m_sum, m_sum, m_sum, m_sum, m_sum};
  V3 md{m_sum, m_sum, m_sum}, mv = md, angular = md;
  auto add = [&](F4 m, const V3& position, const V3& vel) {
    const V3 d = position - origin, w = m * d;
    m_sum += m;
    md = md + w;
    mv = mv + m * vel;
    angular = angular + cross(w, vel);
    s[0] += w.x * d.x;
    s[1] += w.y * d.y;
    s[2] += w.z * d.z;
    s[3] += w.x * d.y;
    s[4] += w.x * d.z;
    s[5] += w.y * d.z;
  };
  std::size_t i = begin;
  for (; i + 4 <= end; i += 4) add(load(&mass[i]), V3::load(&x[i]), V3::load(&v[i]));
  if (i < end) {  // the last vertices, the spare lanes repeating the last one, weighed 0
    Index at[4];
    F4 m = splat(0.0f);
    for (std::size_t j = 0; j < 4; ++j) {
      at[j] = static_cast<Index>(std::min(i + j, end - 1));
      if (i + j < end) m[j] = mass[i + j];
    }
    add(m, V3::gather(x.data(), at), V3::gather(v.data(), at));
  }
  auto total = [](F4 l) {
    const auto lane = [&](int k) { return static_cast<double>(l[k]); };
    return (lane(0) + lane(1)) + (lane(2) + lane(3));
  };
  auto total3 = [&](const V3& lanes) { return Eigen::Vector3d(total(lanes.x), total(lanes.y), total(lanes.z)); };
  const double mass_total = total(m_sum);
  const Eigen::Vector3d at = r.cast<double>(), first = total3(md), momentum = total3(mv);
  Moments out;
  out.mass = mass_total;
  out.mx = mass_total * at + first;
  out.mv = momentum;
  out.angular = at.cross(momentum) + total3(angular);
  // xx, yy, zz, xy, xz, yz, as Moments::second lists them
  constexpr int row[6] = {0, 1, 2, 0, 0, 1}, col[6] = {0, 1, 2, 1, 2, 2};
  for (int k = 0; k < 6; ++k)
    out.second[k] = mass_total * at[row[k]] * at[col[k]] + at[row[k]] * first[col[k]] + first[row[k]] * at[col[k]] +
                    total(s[k]);
  return out;
}

}  // namespace

std::span<const float> VertexMasses::of(std::span<const float> inv_mass) {
  if (!std::equal(inv_mass.begin(), inv_mass.end(), inv_mass_.begin(), inv_mass_.end())) {
    inv_mass_.assign(inv_mass.begin(), inv_mass.end());
    // Scaled by a power of two, so that the heaviest free vertex weighs between 1/2 and 1: the
    // rigid motion does not change with the unit of mass, no float sum overflows however heavy
    // the cloth, and the scaling is exact, so the sums are the unscaled ones' to the bit wherever
    // those do not overflow. The quotient in double (rounded once more to float, it is the float
    // quotient): a subnormal inverse mass has no float reciprocal.
    float lightest_inverse = 0.0f;
    for (float w : inv_mass)
      if (w > 0.0f && (lightest_inverse == 0.0f || w < lightest_inverse)) lightest_inverse = w;
    const double unit = lightest_inverse > 0.0f ? std::ldexp(1.0, std::ilogb(lightest_inverse)) : 1.0;
    mass_.resize(inv_mass.size());
    for (std::size_t i = 0; i < inv_mass.size(); ++i)
      mass_[i] = inv_mass[i] > 0.0f ? static_cast<float>(unit / static_cast<double>(inv_mass[i])) : 0.0f;
  }
  return mass_;
}

RigidMotion rigid_motion(std::span<const Vec3> x, std::span<const Vec3> v, std::span<const float> mass) {
  // Split the same way for any thread count, so the sums, and every damped velocity, are bit for
  // bit reproducible. Pieces of 1024 vertices: a 64 x 64 sheet's sums in four, which two threads
  // share (in pieces of 4096 one thread summed it alone: 7% of `stable`'s frame there).
  const Moments m = parallel_deterministic_fold(
      0, x.size(), 1024, Moments{},
      [&](const ChunkRange& range, Moments acc) {
        acc.join(piece_moments(x, v, mass, range.begin(), range.end()));
        return acc;
      },
      [](Moments a, const Moments& b) {
        a.join(b);
        return a;
      });
  RigidMotion rigid;
  if (m.mass <= 0.0) return rigid;
  const Eigen::Vector3d c = m.mx / m.mass, u = m.mv / m.mass;
  // Parallel axis theorem: the inertia and the angular momentum about the centre of mass.
  Eigen::Matrix3d inertia = m.inertia();
  inertia -= m.mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
  const Eigen::Vector3d angular = m.angular - m.mass * c.cross(u);
  // Pseudo-inverse: an axis the cloth has no inertia about (a line of vertices) gets no spin.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(inertia);
  const Eigen::Vector3d lambda = eigen.eigenvalues();
  const double floor = 1e-9 * std::max(lambda.maxCoeff(), 0.0);
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    if (lambda[k] > floor && lambda[k] > 0.0) {
      const Eigen::Vector3d axis = eigen.eigenvectors().col(k);
      omega += axis * (axis.dot(angular) / lambda[k]);
    }
  rigid.centre = c.cast<float>();
  rigid.linear = u.cast<float>();
  rigid.angular = omega.cast<float>();
  return rigid;
}

void damp(std::span<Vec3> v, std::span<const Vec3> x, std::span<const float> inv_mass, const RigidMotion& rigid,
          float kept, std::size_t begin, std::size_t end) {
  using namespace lanes;
  const V3 centre = V3::splat(rigid.centre), linear = V3::splat(rigid.linear), w = V3::splat(rigid.angular);
  const F4 keep = splat(kept), zero = splat(0.0f);
  std::size_t i = begin;
  for (; i + 4 <= end; i += 4) {
    const V3 r = linear + cross(w, V3::load(&x[i]) - centre), vel = V3::load(&v[i]);  // velocity_at's
    select(load(&inv_mass[i]) > zero, r + keep * (vel - r), vel).store(&v[i]);
  }
  for (; i < end; ++i)
    if (inv_mass[i] > 0.0f) v[i] = damped(v[i], x[i], rigid, kept);
}

}  // namespace drape
