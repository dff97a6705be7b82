#pragma once
// Signed distance fields of the solids: phi(x) < 0 inside, grad phi is the outward contact normal.
// Every primitive has an exact distance (Quilez's formulas, https://iquilezles.org/articles/distfunctions/)
// and its analytic gradient; a LevelSet samples a distance field stored on a grid (a triangle
// mesh's). A Shape is a primitive or a union, placed by a rigid transform with uniform scale; a
// Solid adds the contact material (Coulomb friction) and its kinematic motion.
//
// Kernels that evaluate phi many times call Shape::visit once and then work with the concrete
// TypedShape<P>, so the per-sample dispatch is resolved at compile time.
#include <drape/math.hpp>
#include <drape/motion.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace drape {

struct SdfSample {
  float phi;
  Vec3 grad;  ///< unit length wherever phi is differentiable
};

/// world = translation + rotation * (scale * local). Uniform scale keeps distances exact (times scale).
struct Transform {
  Vec3 translation = Vec3::Zero();
  Quat rotation = Quat::Identity();
  float scale = 1.0f;

  Vec3 to_local(const Vec3& world) const { return rotation.conjugate() * (world - translation) / scale; }
  Vec3 to_world(const Vec3& local) const { return translation + rotation * (scale * local); }
  Vec3 direction_to_world(const Vec3& local) const { return rotation * local; }
};

// ---- primitives, in their local frame ----
struct Plane {  ///< half-space below the plane n.x = offset; n must be unit length
  Vec3 normal = Vec3::UnitY();
  float offset = 0.0f;
};
struct Sphere { float radius = 0.5f; };
struct Box { Vec3 half_extents = Vec3::Constant(0.5f); };
struct RoundedBox {  ///< box of outer half extents `half_extents` with edges rounded by `radius`
  Vec3 half_extents = Vec3::Constant(0.5f);
  float radius = 0.05f;
};
struct Capsule {  ///< segment from -half_length to +half_length along local y, swept by radius
  float radius = 0.1f;
  float half_length = 0.25f;
};
struct Cylinder {  ///< capped cylinder around local y
  float radius = 0.25f;
  float half_height = 0.25f;
};
struct Torus {  ///< ring in the local xz plane
  float major_radius = 0.3f;
  float minor_radius = 0.1f;
};

// The primitives' formulas are inline: the contact search samples them millions of times per second.
namespace sdf_detail {
inline float sign_of(float v) { return v < 0.0f ? -1.0f : 1.0f; }
/// Unit vector of v, or `fallback` where v has no direction.
[[gnu::always_inline]] inline Vec3 direction_or(const Vec3& v, const Vec3& fallback) {
  const float n = v.norm();
  return n > 0.0f ? Vec3(v * (1.0f / n)) : fallback;  // one division, not three
}
/// Radial unit vector in the local xz plane (axis of revolution y).
inline Vec3 radial_xz(const Vec3& x) { return direction_or(Vec3(x.x(), 0.0f, x.z()), Vec3::UnitX()); }
}  // namespace sdf_detail

[[gnu::always_inline]] inline SdfSample sample_local(const Plane& s, const Vec3& x) { return {s.normal.dot(x) - s.offset, s.normal}; }

[[gnu::always_inline]] inline SdfSample sample_local(const Sphere& s, const Vec3& x) {
  return {x.norm() - s.radius, sdf_detail::direction_or(x, Vec3::UnitY())};
}

[[gnu::always_inline]] inline SdfSample sample_local(const Box& s, const Vec3& x) {
  using sdf_detail::sign_of;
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

[[gnu::always_inline]] inline SdfSample sample_local(const RoundedBox& s, const Vec3& x) {
  const float r = std::min(s.radius, s.half_extents.minCoeff());
  SdfSample inner = sample_local(Box{s.half_extents - Vec3::Constant(r)}, x);
  return {inner.phi - r, inner.grad};
}

[[gnu::always_inline]] inline SdfSample sample_local(const Capsule& s, const Vec3& x) {
  const Vec3 on_axis(0.0f, std::clamp(x.y(), -s.half_length, s.half_length), 0.0f);
  const Vec3 d = x - on_axis;
  return {d.norm() - s.radius, sdf_detail::direction_or(d, Vec3::UnitX())};
}

[[gnu::always_inline]] inline SdfSample sample_local(const Cylinder& s, const Vec3& x) {
  const Vec3 u = sdf_detail::radial_xz(x);
  const float dr = std::hypot(x.x(), x.z()) - s.radius;
  const float dy = std::abs(x.y()) - s.half_height;
  const Vec3 axial(0.0f, sdf_detail::sign_of(x.y()), 0.0f);
  if (dr > 0.0f || dy > 0.0f) {
    const float wr = std::max(dr, 0.0f), wy = std::max(dy, 0.0f);
    const float len = std::hypot(wr, wy);
    return {len, Vec3((wr * u + wy * axial) / len)};
  }
  return dr > dy ? SdfSample{dr, u} : SdfSample{dy, axial};
}

[[gnu::always_inline]] inline SdfSample sample_local(const Torus& s, const Vec3& x) {
  const Vec3 u = sdf_detail::radial_xz(x);
  const float qr = std::hypot(x.x(), x.z()) - s.major_radius;
  const float qy = x.y();
  const float len = std::hypot(qr, qy);
  const Vec3 grad = len > 0.0f ? Vec3((qr * u + qy * Vec3::UnitY()) / len) : Vec3::UnitY();
  return {len - s.minor_radius, grad};
}

struct Shape;
/// Union of shapes: phi = min over children, grad of the nearest child. Exact outside; inside
/// overlapping children it is the deepest child's distance, which never overstates the depth.
struct Union { std::vector<Shape> children; };
SdfSample sample_local(const Union& s, const Vec3& x);

class LevelSetGrid;
/// A sampled signed distance field, e.g. of a triangle mesh (drape/level_set.hpp). The grid is
/// immutable and shared by every copy of the shape.
/// Triangles in a shape's local frame: what a sampled solid was built from, kept for drawing.
struct SurfaceMesh {
  std::vector<Vec3> positions;
  std::vector<std::array<Index, 3>> triangles;
};
struct LevelSet {
  std::shared_ptr<const LevelSetGrid> grid;
  std::shared_ptr<const SurfaceMesh> surface;  ///< may be empty (a level set read from a .vdb file)
};
SdfSample sample_local(const LevelSet& s, const Vec3& x);

using Geometry = std::variant<Plane, Sphere, Box, RoundedBox, Capsule, Cylinder, Torus, Union, LevelSet>;

/// A primitive of known type with its transform: the form the contact kernels are instantiated for.
/// The transform is expanded once into the columns of its rotation matrix, cheaper per sample than
/// the quaternion; sample() is forced inline because the contact loops call it for every element.
template <class P>
struct TypedShape {
  TypedShape(const P& geometry_, const Transform& transform_)
      : geometry(geometry_), transform(transform_), inverse_scale(1.0f / transform_.scale) {
    const Eigen::Matrix3f r = transform_.rotation.toRotationMatrix();
    axes = {r.col(0), r.col(1), r.col(2)};
  }

  const P& geometry;
  const Transform& transform;
  std::array<Vec3, 3> axes;  ///< the local axes in world coordinates
  float inverse_scale;

  // Written out in scalars: inside the large search loops GCC leaves Eigen's small expressions as calls.
  /// A world point in the primitive's frame.
  [[gnu::always_inline]] Vec3 to_local(const Vec3& world) const {
    const float dx = world.x() - transform.translation.x(), dy = world.y() - transform.translation.y(),
                dz = world.z() - transform.translation.z();
    auto along = [&](const Vec3& axis) { return inverse_scale * (axis.x() * dx + axis.y() * dy + axis.z() * dz); };
    return {along(axes[0]), along(axes[1]), along(axes[2])};
  }
  [[gnu::always_inline]] SdfSample sample(const Vec3& world) const {
    const SdfSample local = sample_local(geometry, to_local(world));
    const float gx = local.grad.x(), gy = local.grad.y(), gz = local.grad.z();
    auto component = [&](int k) { return gx * axes[0][k] + gy * axes[1][k] + gz * axes[2][k]; };
    return {local.phi * transform.scale, Vec3(component(0), component(1), component(2))};
  }
  float phi(const Vec3& world) const { return sample(world).phi; }
};

struct Shape {
  Geometry geometry;
  Transform transform;

  /// Calls f(TypedShape<P>) for the concrete primitive type P.
  template <class F>
  decltype(auto) visit(F&& f) const {
    return std::visit([&](const auto& g) { return f(TypedShape<std::decay_t<decltype(g)>>{g, transform}); },
                      geometry);
  }

  SdfSample sample(const Vec3& world) const {
    return visit([&](const auto& typed) -> SdfSample { return typed.sample(world); });
  }
  float phi(const Vec3& world) const { return sample(world).phi; }
};

/// A scene solid: a shape, its contact material and its kinematic motion.
struct Solid {
  Solid() = default;
  /// Not an aggregate, so {name, shape, friction} needs no initialiser for the members that follow.
  Solid(std::string name_, Shape shape_, float friction_ = 0.0f, Motion motion_ = {})
      : name(std::move(name_)), shape(std::move(shape_)), friction(friction_), motion(std::move(motion_)) {}

  std::string name;
  Shape shape;            ///< placement now: at rest as given, moved by the Stepper in its copies
  float friction = 0.0f;  ///< Coulomb coefficient (static = kinetic)
  Motion motion;          ///< an offset from the placement at rest; none by default
  RigidVelocity velocity; ///< now, about the origin shape.transform.translation (set with the placement)

  /// Velocity of the solid's surface point x (contacts and metrics take velocities relative to it).
  Vec3 surface_velocity(const Vec3& x) const { return velocity.at(x, shape.transform.translation); }
};

/// A solid at rest at `rest`, placed at time t by its motion.
void place_at(Solid& solid, const Transform& rest, double t);

/// The solid nearest a point (least phi) and the field there.
struct SolidSample {
  SdfSample sdf;
  std::size_t solid = 0;
};
SolidSample nearest_solid(const std::vector<Solid>& solids, const Vec3& x);
/// nearest_solid of many points: each solid's type is dispatched once, the points run in parallel.
void nearest_solids(const std::vector<Solid>& solids, std::span<const Vec3> x, std::span<SolidSample> out);

/// Signed distance to the union of all solids (the METRICS.md phi): min over solids.
SdfSample sample_solids(const std::vector<Solid>& solids, const Vec3& x);

}  // namespace drape
