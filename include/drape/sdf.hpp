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

#include <array>
#include <memory>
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

SdfSample sample_local(const Plane& s, const Vec3& x);
SdfSample sample_local(const Sphere& s, const Vec3& x);
SdfSample sample_local(const Box& s, const Vec3& x);
SdfSample sample_local(const RoundedBox& s, const Vec3& x);
SdfSample sample_local(const Capsule& s, const Vec3& x);
SdfSample sample_local(const Cylinder& s, const Vec3& x);
SdfSample sample_local(const Torus& s, const Vec3& x);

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
template <class P>
struct TypedShape {
  const P& geometry;
  const Transform& transform;

  SdfSample sample(const Vec3& world) const {
    SdfSample local = sample_local(geometry, transform.to_local(world));
    return {local.phi * transform.scale, transform.direction_to_world(local.grad)};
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

/// Signed distance to the union of all solids (the METRICS.md phi): min over solids.
SdfSample sample_solids(const std::vector<Solid>& solids, const Vec3& x);

}  // namespace drape
