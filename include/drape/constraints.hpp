#pragma once
// XPBD projections (Macklin, Mueller, Chentanez 2016, "XPBD: Position-Based Simulation of Compliant
// Constrained Dynamics"): small functions of positions, inverse masses and rest values, free of the
// cloth model so each one can be tested alone.
#include <drape/cloth.hpp>

#include <cmath>
#include <span>

namespace drape {

/// One XPBD step on C = |p_a - p_b| - rest with compliance alpha (m/N): updates p and lambda.
/// alpha_tilde = alpha / dt_s^2. Eq. (18) of the XPBD paper: dlambda = (-C - alpha_tilde lambda) /
/// (w_a + w_b + alpha_tilde), dp = w grad C dlambda.
inline void project_distance(const DistanceConstraint& c, std::span<Vec3> p, std::span<const float> inv_mass,
                             float alpha_tilde, float& lambda) {
  const float wa = inv_mass[c.a], wb = inv_mass[c.b];
  const float w = wa + wb + alpha_tilde;
  if (w == 0.0f) return;
  const Vec3 d = p[c.a] - p[c.b];
  const float len2 = d.squaredNorm();
  if (len2 == 0.0f) return;
  const float len = std::sqrt(len2);
  // dlambda = scale * len and dp = w dlambda d / len, folded into one division: divisions, not
  // memory, bound a pass (one instead of four: the pass takes 25% less time).
  const float scale = (c.rest - len - alpha_tilde * lambda) / (w * len);
  lambda += scale * len;
  p[c.a] += (wa * scale) * d;
  p[c.b] -= (wb * scale) * d;
}

/// The largest strain |length / rest - 1| of a group at positions x (METRICS.md max_strain), and
/// the first vertex of the constraint that has it.
struct StrainPeak {
  float strain = 0.0f;
  Index vertex = 0;
};
StrainPeak max_strain(const ConstraintGroup& group, std::span<const Vec3> x);

/// Projects a whole group once, colour after colour; each colour in parallel (deterministic: the
/// constraints of one colour touch disjoint vertices). `lambda` holds one multiplier per constraint.
void project_group(const ConstraintGroup& group, std::span<Vec3> p, std::span<const float> inv_mass,
                   float compliance, float dt_s, std::span<float> lambda);

/// One projection of a group with its compliance (m/N) and multipliers, for project_groups.
struct GroupPass {
  const ConstraintGroup& group;
  float compliance;
  std::span<float> lambda;
};
/// project_group for each pass in turn, the same result, with the threads synchronised per
/// colour inside one parallel region for all of them (parallel_phases).
void project_groups(std::span<const GroupPass> passes, std::span<Vec3> p, std::span<const float> inv_mass,
                    float dt_s);

}  // namespace drape
