#include <drape/damping.hpp>
#include <drape/parallel.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>

namespace drape {
namespace {

/// Mass-weighted sums about the origin: mass, first moments of x and v, angular momentum, and the
/// second moments sum m x x^T (six entries), from which the inertia tensor follows. Shifted to the
/// centre of mass once, at the end.
struct Moments {
  double mass = 0;
  Eigen::Vector3d mx = Eigen::Vector3d::Zero(), mv = Eigen::Vector3d::Zero(), angular = Eigen::Vector3d::Zero();
  std::array<double, 6> second{};  // xx, yy, zz, xy, xz, yz of sum m x x^T

  void add(const Vec3& xf, const Vec3& vf, double m) {
    const Eigen::Vector3d x = xf.cast<double>(), v = vf.cast<double>();
    const Eigen::Vector3d weighted = m * x;  // every moment below is linear in it
    mass += m;
    mx += weighted;
    mv += m * v;
    angular += weighted.cross(v);
    second[0] += weighted.x() * x.x();
    second[1] += weighted.y() * x.y();
    second[2] += weighted.z() * x.z();
    second[3] += weighted.x() * x.y();
    second[4] += weighted.x() * x.z();
    second[5] += weighted.y() * x.z();
  }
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

}  // namespace

std::span<const double> VertexMasses::of(std::span<const float> inv_mass) {
  if (!std::equal(inv_mass.begin(), inv_mass.end(), inv_mass_.begin(), inv_mass_.end())) {
    inv_mass_.assign(inv_mass.begin(), inv_mass.end());
    mass_.resize(inv_mass.size());
    for (std::size_t i = 0; i < inv_mass.size(); ++i)
      mass_[i] = inv_mass[i] > 0.0f ? 1.0 / static_cast<double>(inv_mass[i]) : 0.0;
  }
  return mass_;
}

RigidMotion rigid_motion(std::span<const Vec3> x, std::span<const Vec3> v, std::span<const double> mass) {
  // Split the same way for any thread count, so the sums, and every damped velocity, are bit for
  // bit reproducible. Pieces of 1024 vertices: a 64 x 64 sheet's sums in four, which two threads
  // share (in pieces of 4096 one thread summed it alone: 7% of `stable`'s frame there).
  const Moments m = parallel_deterministic_fold(
      0, x.size(), 1024, Moments{},
      [&](const ChunkRange& range, Moments acc) {
        for (std::size_t i = range.begin(); i != range.end(); ++i)
          if (mass[i] > 0.0) acc.add(x[i], v[i], mass[i]);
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

}  // namespace drape
