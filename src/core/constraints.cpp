#include <drape/constraints.hpp>

#include <drape/parallel.hpp>

#include <array>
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
  // A colour of fewer than two grains is one piece: one thread projects it, cheaper than sharing it.
  constexpr std::size_t grain = 256;
  constexpr std::size_t kBatch = 32;  // colours per entry into the scheduler (a grid has 8, a mesh a few more)
  std::array<PhaseCounters, kBatch> counters;
  for (std::size_t first = 0; first < group.colour_count(); first += kBatch) {
    const std::size_t n = std::min(kBatch, group.colour_count() - first);
    parallel_phases(std::span(counters).first(n), grain,
                    [&](std::size_t k) {
                      return ChunkRange(group.colour_offsets[first + k], group.colour_offsets[first + k + 1], grain);
                    },
                    [&](std::size_t, const ChunkRange& range) {
                      for (std::size_t k = range.begin(); k != range.end(); ++k)
                        project_distance(group.constraints[k], p, inv_mass, alpha_tilde, lambda[k]);
                    });
  }
}

}  // namespace drape
