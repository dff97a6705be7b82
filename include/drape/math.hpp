#pragma once
// Small vector vocabulary shared by every drape module. Eigen's fixed-size Vector3f is 12 bytes
// with no alignment requirement, so std::vector<Vec3> is a dense float3 array.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace drape {

using Vec3 = Eigen::Vector3f;
using Vec2 = Eigen::Vector2f;
using Quat = Eigen::Quaternionf;
using Index = std::uint32_t;

/// Rotation of `degrees` about `axis` (need not be unit length; a zero axis gives the identity).
inline Quat axis_angle_degrees(const Vec3& axis, float degrees) {
  const float n = axis.norm();
  if (n == 0.0f || degrees == 0.0f) return Quat::Identity();
  return Quat(Eigen::AngleAxisf(degrees * 3.14159265358979f / 180.0f, axis / n));
}

}  // namespace drape
