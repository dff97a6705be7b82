#include <drape/constraints.hpp>

#include <drape/parallel.hpp>

#include <cmath>

namespace drape {

StrainPeak max_strain(const ConstraintGroup& group, std::span<const Vec3> x) {
  StrainPeak peak;
  for (const DistanceConstraint& c : group.constraints) {
    if (c.rest <= 0.0f) continue;
    const float strain = std::abs((x[c.a] - x[c.b]).norm() / c.rest - 1.0f);
    if (strain > peak.strain) peak = {strain, c.a};
  }
  return peak;
}

void project_group(const ConstraintGroup& group, std::span<Vec3> p, std::span<const float> inv_mass,
                   float compliance, float dt_s, std::span<float> lambda) {
  const float alpha_tilde = compliance / (dt_s * dt_s);
  // Small colours are cheaper on one thread than the cost of waking the others.
  constexpr std::size_t grain = 256;
  for (std::size_t c = 0; c < group.colour_count(); ++c) {
    const std::size_t begin = group.colour_offsets[c], end = group.colour_offsets[c + 1];
    parallel_each<Split::Even>(begin, end, grain, [&](std::size_t k) {
      project_distance(group.constraints[k], p, inv_mass, alpha_tilde, lambda[k]);
    });
  }
}

}  // namespace drape
