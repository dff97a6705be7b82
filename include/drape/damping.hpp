#pragma once
// Damping of the cloth's deformation (Mueller et al. 2007, "Position Based Dynamics", Sec. 3.5).
// Each substep draws every free vertex's velocity toward the rigid motion of the whole cloth (its
// centre of mass's velocity plus its angular velocity about that centre), so that a swinging skirt
// or a rippling fold comes to rest, while a sheet that falls, slides down an incline or turns on a
// turntable as one piece is not slowed at all: that part of the motion is exactly kept.
//
// Off for the paper's two responses (their results are the paper's); on for `stable`, whose
// wrapped sheet would otherwise still be swinging next to the sphere through the whole metrics
// window (docs/contact.md measures it: most of the sphere's jitter_rms was that swing).
#include <drape/math.hpp>

#include <cmath>
#include <span>
#include <vector>

namespace drape {

/// The motion of the cloth as one rigid body.
struct RigidMotion {
  Vec3 centre = Vec3::Zero();   ///< centre of mass
  Vec3 linear = Vec3::Zero();   ///< velocity of the centre of mass
  Vec3 angular = Vec3::Zero();  ///< angular velocity about the centre, I^-1 L
  Vec3 velocity_at(const Vec3& x) const { return linear + angular.cross(x - centre); }
};

/// The masses rigid_motion weighs the vertices by, 1 / inv_mass in a unit of mass near the
/// heaviest free vertex's (0 where pinned), kept between calls: worked out again only when the
/// inverse masses changed since the last call (a viewer's grab pins a vertex live), where each
/// call divided once per vertex.
class VertexMasses {
 public:
  std::span<const float> of(std::span<const float> inv_mass);

 private:
  std::vector<float> inv_mass_;  ///< the inverse masses mass_ was worked out from
  std::vector<float> mass_;
};

/// The rigid motion of the free vertices (mass > 0, VertexMasses): mass-weighted sums over pieces
/// of the cloth in float, each about its first vertex, joined in double in a fixed order, so the
/// result is the same for any thread count. Where the vertices cannot turn about an axis (all on
/// one line) there is no angular velocity about it. All zero when no vertex is free.
RigidMotion rigid_motion(std::span<const Vec3> x, std::span<const Vec3> v, std::span<const float> mass);

/// The fraction of the deformation's velocity that a substep keeps: exp(-rate dt_s), so the
/// deformation decays as exp(-rate t) whatever the substeps (rate in 1/s; 0 keeps it all).
inline float kept_fraction(float rate, float dt_s) { return std::exp(-rate * dt_s); }

/// v drawn toward the rigid motion at x, keeping `kept` of the difference.
inline Vec3 damped(const Vec3& v, const Vec3& x, const RigidMotion& rigid, float kept) {
  const Vec3 r = rigid.velocity_at(x);
  return r + kept * (v - r);
}

/// v[i] = damped(v[i], x[i], rigid, kept) for the free vertices (inv_mass > 0) of [begin, end),
/// four at a time, each lane damped's result to the bit.
void damp(std::span<Vec3> v, std::span<const Vec3> x, std::span<const float> inv_mass, const RigidMotion& rigid,
          float kept, std::size_t begin, std::size_t end);

}  // namespace drape
