#include <drape/constraints.hpp>

#include <drape/parallel.hpp>

#include <array>
#include <cmath>
#include <utility>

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

void project_groups(std::span<const GroupPass> passes, std::span<Vec3> p, std::span<const float> inv_mass,
                    float dt_s) {
  // The passes' colours in order, as phases of one parallel region. A colour of fewer than two
  // grains is one piece: one thread projects it, cheaper than sharing it.
  constexpr std::size_t grain = 256;
  constexpr std::size_t kBatch = 32;  // colours per entry into the scheduler (a grid's group has 8)
  std::array<PhaseCounters, kBatch> counters;
  std::array<std::pair<const GroupPass*, std::size_t>, kBatch> colours;  // a batch's (pass, colour)
  auto run = [&](std::size_t n) {
    parallel_phases(std::span(counters).first(n), grain,
                    [&](std::size_t k) {
                      const auto& [pass, c] = colours[k];
                      return ChunkRange(pass->group.colour_offsets[c], pass->group.colour_offsets[c + 1], grain);
                    },
                    [&](std::size_t k, const ChunkRange& range) {
                      const GroupPass& pass = *colours[k].first;
                      const float alpha_tilde = pass.compliance / (dt_s * dt_s);
                      for (std::size_t j = range.begin(); j != range.end(); ++j)
                        project_distance(pass.group.constraints[j], p, inv_mass, alpha_tilde, pass.lambda[j]);
                    });
  };
  std::size_t n = 0;
  for (const GroupPass& pass : passes)
    for (std::size_t c = 0; c < pass.group.colour_count(); ++c) {
      colours[n++] = {&pass, c};
      if (n == kBatch) run(std::exchange(n, 0));
    }
  if (n > 0) run(n);
}

void project_group(const ConstraintGroup& group, std::span<Vec3> p, std::span<const float> inv_mass,
                   float compliance, float dt_s, std::span<float> lambda) {
  const GroupPass pass{group, compliance, lambda};
  project_groups({&pass, 1}, p, inv_mass, dt_s);
}

}  // namespace drape
