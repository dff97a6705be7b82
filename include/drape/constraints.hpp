#pragma once
// XPBD projections (Macklin, Mueller, Chentanez 2016, "XPBD: Position-Based Simulation of Compliant
// Constrained Dynamics"): small functions of positions, inverse masses and rest values, free of the
// cloth model so each one can be tested alone.
#include <drape/cloth.hpp>
#include <drape/parallel.hpp>

#include <cmath>
#include <span>
#include <vector>

namespace drape {

/// One XPBD step on C = |p_a - p_b| - rest with compliance alpha (m/N), on the ends pa, pb (inverse
/// masses wa, wb): updates them and lambda. alpha_tilde = alpha / dt_s^2. Eq. (18) of the XPBD
/// paper: dlambda = (-C - alpha_tilde lambda) / (w_a + w_b + alpha_tilde), dp = w grad C dlambda.
inline void project_ends(Vec3& pa, Vec3& pb, float wa, float wb, float rest, float alpha_tilde, float& lambda) {
  const float w = wa + wb + alpha_tilde;
  if (w == 0.0f) return;
  const Vec3 d = pa - pb;
  const float len2 = d.squaredNorm();
  if (len2 == 0.0f) return;
  const float len = std::sqrt(len2);
  // dlambda = scale * len and dp = w dlambda d / len, folded into one division: divisions, not
  // memory, bound a pass (one instead of four: the pass takes 25% less time).
  const float scale = (rest - len - alpha_tilde * lambda) / (w * len);
  lambda += scale * len;
  pa += (wa * scale) * d;
  pb -= (wb * scale) * d;
}

/// project_ends on constraint c of the positions p.
inline void project_distance(const DistanceConstraint& c, std::span<Vec3> p, std::span<const float> inv_mass,
                             float alpha_tilde, float& lambda) {
  project_ends(p[c.a], p[c.b], inv_mass[c.a], inv_mass[c.b], c.rest, alpha_tilde, lambda);
}

/// The largest strain |length / rest - 1| of a group at positions x (METRICS.md max_strain), and
/// the first vertex of the constraint that has it.
struct StrainPeak {
  float strain = 0.0f;
  Index vertex = 0;
};
StrainPeak max_strain(const ConstraintGroup& group, std::span<const Vec3> x);

/// What project_groups keeps from one call to the next, kept by its caller (the stepper keeps
/// one): the positions as three arrays of coordinates, where it projects (sized on first use, so
/// no pass allocates), and how its colours are shared among the threads.
struct PassScratch {
  std::vector<float> x, y, z;
  PhaseShares shares;
};

/// One projection of a group with its compliance (m/N) and multipliers, for project_groups.
struct GroupPass {
  const ConstraintGroup& group;
  float compliance;
  /// One multiplier per constraint of the group. Left as it is where the compliance is 0 (PBD):
  /// alpha_tilde lambda is then 0 whatever lambda holds, so a pass neither reads nor writes them.
  std::span<float> lambda;
  bool uses_multipliers() const { return compliance > 0.0f; }
};
/// Projects each pass's group once, colour after colour, pass after pass: the result of
/// project_distance over each colour's constraints in turn, to the bit, for any thread count
/// (the constraints of one colour touch disjoint vertices). The colours run as phases of one
/// parallel region (parallel_phases), on the positions copied into `scratch`: a colour's quads
/// (LaneQuad) four constraints at a time with whole-block loads and stores, its other
/// constraints one at a time by project_ends.
void project_groups(std::span<const GroupPass> passes, std::span<Vec3> p, std::span<const float> inv_mass,
                    float dt_s, PassScratch& scratch);
/// project_groups with a single pass.
void project_group(const ConstraintGroup& group, std::span<Vec3> p, std::span<const float> inv_mass,
                   float compliance, float dt_s, std::span<float> lambda, PassScratch& scratch);

}  // namespace drape
