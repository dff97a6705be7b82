#include <drape/sdf.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace drape {
namespace {

float sign_of(float v) { return v < 0.0f ? -1.0f : 1.0f; }

/// Unit vector of v, or `fallback` where v has no direction.
Vec3 direction_or(const Vec3& v, const Vec3& fallback) {
  const float n = v.norm();
  return n > 0.0f ? Vec3(v / n) : fallback;
}

/// Radial unit vector in the local xz plane (axis of revolution y).
Vec3 radial_xz(const Vec3& x) { return direction_or(Vec3(x.x(), 0.0f, x.z()), Vec3::UnitX()); }

}  // namespace

SdfSample sample_local(const Plane& s, const Vec3& x) { return {s.normal.dot(x) - s.offset, s.normal}; }

SdfSample sample_local(const Sphere& s, const Vec3& x) {
  return {x.norm() - s.radius, direction_or(x, Vec3::UnitY())};
}

SdfSample sample_local(const Box& s, const Vec3& x) {
  const Vec3 q = x.cwiseAbs() - s.half_extents;
  const Vec3 outside = q.cwiseMax(0.0f);
  const float out_len = outside.norm();
  if (out_len > 0.0f) {
    const Vec3 signs(sign_of(x.x()), sign_of(x.y()), sign_of(x.z()));
    return {out_len, Vec3(outside.cwiseProduct(signs) / out_len)};
  }
  // Inside: the nearest face is the axis with the largest (least negative) q.
  Eigen::Index axis = 0;
  const float inside = q.maxCoeff(&axis);
  Vec3 grad = Vec3::Zero();
  grad[axis] = sign_of(x[axis]);
  return {inside, grad};
}

SdfSample sample_local(const RoundedBox& s, const Vec3& x) {
  const float r = std::min(s.radius, s.half_extents.minCoeff());
  SdfSample inner = sample_local(Box{s.half_extents - Vec3::Constant(r)}, x);
  return {inner.phi - r, inner.grad};
}

SdfSample sample_local(const Capsule& s, const Vec3& x) {
  const Vec3 on_axis(0.0f, std::clamp(x.y(), -s.half_length, s.half_length), 0.0f);
  const Vec3 d = x - on_axis;
  return {d.norm() - s.radius, direction_or(d, Vec3::UnitX())};
}

SdfSample sample_local(const Cylinder& s, const Vec3& x) {
  const Vec3 u = radial_xz(x);
  const float dr = std::hypot(x.x(), x.z()) - s.radius;
  const float dy = std::abs(x.y()) - s.half_height;
  const Vec3 axial(0.0f, sign_of(x.y()), 0.0f);
  if (dr > 0.0f || dy > 0.0f) {
    const float wr = std::max(dr, 0.0f), wy = std::max(dy, 0.0f);
    const float len = std::hypot(wr, wy);
    return {len, Vec3((wr * u + wy * axial) / len)};
  }
  return dr > dy ? SdfSample{dr, u} : SdfSample{dy, axial};
}

SdfSample sample_local(const Torus& s, const Vec3& x) {
  const Vec3 u = radial_xz(x);
  const float qr = std::hypot(x.x(), x.z()) - s.major_radius;
  const float qy = x.y();
  const float len = std::hypot(qr, qy);
  const Vec3 grad = len > 0.0f ? Vec3((qr * u + qy * Vec3::UnitY()) / len) : Vec3::UnitY();
  return {len - s.minor_radius, grad};
}

SdfSample sample_local(const Union& s, const Vec3& x) {
  SdfSample best{std::numeric_limits<float>::infinity(), Vec3::UnitY()};
  for (const Shape& child : s.children) {
    const SdfSample c = child.sample(x);
    if (c.phi < best.phi) best = c;
  }
  return best;
}

void place_at(Solid& solid, const Transform& rest, double t) {
  const RigidOffset offset = solid.motion.at(t);
  solid.shape.transform.translation = rest.translation + offset.translation;
  solid.shape.transform.rotation = (offset.rotation * rest.rotation).normalized();
  solid.shape.transform.scale = rest.scale;
  solid.velocity = offset.velocity;
}

SolidSample nearest_solid(const std::vector<Solid>& solids, const Vec3& x) {
  SolidSample best{{std::numeric_limits<float>::infinity(), Vec3::UnitY()}, 0};
  for (std::size_t k = 0; k < solids.size(); ++k) {
    const SdfSample c = solids[k].shape.sample(x);
    if (c.phi < best.sdf.phi) best = {c, k};
  }
  return best;
}

SdfSample sample_solids(const std::vector<Solid>& solids, const Vec3& x) { return nearest_solid(solids, x).sdf; }

}  // namespace drape
