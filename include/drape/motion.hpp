#pragma once
// Kinematic solids: how a solid moves, as a rigid offset from its placement at rest. The offset
// rotates the solid about its origin (the rest translation) and then translates it; it is given by
// constant linear and angular velocities or by keyframes (time -> translation, rotation), which are
// interpolated linearly and by slerp and held before the first and after the last.
#include <drape/math.hpp>

#include <vector>

namespace drape {

/// Velocity of a rigid body: of its origin, and angular (rad/s, world axes).
struct RigidVelocity {
  Vec3 linear = Vec3::Zero();
  Vec3 angular = Vec3::Zero();
  /// Velocity of the body's point x when its origin is at `origin`.
  Vec3 at(const Vec3& x, const Vec3& origin) const { return linear + angular.cross(x - origin); }
  /// At rest: every point's velocity is exactly zero.
  bool at_rest() const { return linear.isZero(0.0f) && angular.isZero(0.0f); }
};

/// Where a moving solid is at one time, relative to rest: x = origin + translation +
/// rotation * (x_rest - origin), and how fast that changes.
struct RigidOffset {
  Vec3 translation = Vec3::Zero();
  Quat rotation = Quat::Identity();
  RigidVelocity velocity;
};

struct Keyframe {
  double time = 0.0;  ///< s
  Vec3 translation = Vec3::Zero();
  Quat rotation = Quat::Identity();
};

struct Motion {
  Vec3 velocity = Vec3::Zero();          ///< m/s
  Vec3 angular_velocity = Vec3::Zero();  ///< rad/s, about the solid's origin
  std::vector<Keyframe> keyframes;       ///< strictly increasing times; when given, replace the velocities

  bool moving() const { return !keyframes.empty() || !velocity.isZero(0.0f) || !angular_velocity.isZero(0.0f); }
  /// The offset at time t (s). Between keyframes the velocity is that of the segment.
  RigidOffset at(double t) const;
};

}  // namespace drape
