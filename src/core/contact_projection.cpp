#include <drape/contact_projection.hpp>

#include <drape/parallel.hpp>

namespace drape {
namespace {

/// cos 25 degrees: how far the normal may turn from the search's within one substep's solve.
/// Measured (docs/contact.md): 0 or 0.5 still push the cloth through the bunny's ears; 0.9 to 0.98
/// hold both meshes and the table alike; always the plane (no re-sampling) lets the table's
/// sheet tremble where it wraps the box's edge.
constexpr float kSameFacing = 0.9f;

/// The contact taken to `point`: the field there where it still faces the way the contact did
/// (round a box's edge the normal turns with the surface); where it has turned further, the
/// contact's own plane, carried with the solid, holds instead: the point crossed the medial axis of
/// a thin part (a bunny's ear, where the field would push it through), or a level set's gradient
/// jumped between cells.
template <class Shape>
void carry(const Solid& solid, const Shape& shape, bool moving, const Vec3& point, float elapsed, float thickness,
           Contact& c) {
  const SdfSample sample = shape.sample(point);
  if (sample.grad.dot(c.normal) > kSameFacing) {
    c.depth = thickness - sample.phi;
    c.normal = sample.grad;
  } else {
    Vec3 surface = c.point;
    if (moving) {
      surface += elapsed * solid.surface_velocity(c.point);
      c.normal = (c.normal + elapsed * solid.velocity.angular.cross(c.normal)).normalized();
    }
    c.depth -= c.normal.dot(point - surface);
  }
  c.point = point;
}

}  // namespace

void project_vertex_contacts(std::span<Vec3> p, std::span<const Vec3> x, std::span<const float> inv_mass,
                             const std::vector<Solid>& solids, float thickness, float elapsed, float dt_s,
                             ContactSet& contacts) {
  const std::size_t ns = contacts.solid_count;
  if (ns == 0 || contacts.vertices.size() == 0) return;
  const std::size_t nv = contacts.vertices.size() / ns;
  // Vertex i's correction: the collision step's per-vertex average (CorrectionSum), each violated
  // contact asking for its depth along its normal; its contacts with every solid are taken to p[i]
  // by then.
  auto project = [&](std::size_t i) {
    CorrectionSum sum;
    for (std::size_t s = 0; s < ns; ++s)
      if (const Contact* c = contacts.vertices.active(s * nv + i))
        sum.add(c->depth, c->normal, solids[s], c->point, !solids[s].velocity.at_rest());
    const VertexCorrection vc = sum.average();
    const float push = vc.dp.norm();
    if (push <= 0.0f) return;  // nothing violated, or opposite pushes of two solids cancelled
    p[i] += vc.dp;
    const Vec3 moved = p[i] - x[i] - dt_s * vc.surface_velocity;
    const Vec3 tangential = moved - moved.dot(vc.normal) * vc.normal;
    const float slip = tangential.norm();
    const float limit = vc.friction * push;
    p[i] -= slip <= limit ? tangential : Vec3(tangential * (limit / slip));
  };
  for (std::size_t s = 0; s < ns; ++s) {
    const Solid& solid = solids[s];
    const bool moving = elapsed > 0.0f && !solid.velocity.at_rest();
    const bool last = s + 1 == ns;  // the last solid's pass also projects: one pass for one solid
    solid.shape.visit([&](const auto& shape) {
      parallel_each(0, nv, 2048, [&](std::size_t i) {
        if (inv_mass[i] <= 0.0f) return;
        if (contacts.vertices.found(s * nv + i))
          carry(solid, shape, moving, p[i], elapsed, thickness, contacts.vertices.contacts[s * nv + i]);
        if (last) project(i);
      });
    });
  }
}

}  // namespace drape
