#include <drape/contact_projection.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <array>

namespace drape {
namespace {

/// The vertices as one-corner elements, so they share the faces' and edges' code.
struct VertexList {
  std::size_t count;
  std::size_t size() const { return count; }
  std::array<Index, 1> operator[](std::size_t i) const { return {static_cast<Index>(i)}; }
};

/// cos 25 degrees: how far the normal may turn from the search's within one substep's solve.
/// Measured (docs/contact.md): 0 or 0.5 still push the cloth through the bunny's ears; 0.9 to 0.98
/// hold both meshes and the table alike; always the plane (no re-sampling) lets the table's
/// sheet tremble where it wraps the box's edge.
constexpr float kSameFacing = 0.9f;

template <class Elements, class Shape>
void carry(const Solid& solid, const Shape& shape, const Elements& elements, std::span<const Vec3> p, float elapsed,
           float thickness, const SlotState* state, Contact* slots) {
  const bool moving = elapsed > 0.0f && !solid.velocity.at_rest();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, elements.size(), 1024), [&](const auto& range) {
    for (std::size_t e = range.begin(); e != range.end(); ++e) {
      if (state[e] != SlotState::Found) continue;
      Contact& c = slots[e];
      Vec3 point = Vec3::Zero();
      const auto corners = elements[e];
      for (std::size_t k = 0; k < corners.size(); ++k)
        point += c.weights[static_cast<Eigen::Index>(k)] * p[corners[k]];
      // The field at the moved point where it still faces the way the contact did (round a box's
      // edge the normal turns with the surface); where it has turned further, the contact's own
      // plane, carried with the solid, holds instead: the point crossed the medial axis of a thin
      // part (a bunny's ear, where the field would push it through), or a level set's gradient
      // jumped between cells.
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
  });
}

}  // namespace

void reevaluate_contacts(const ClothTopology& topology, std::span<const Vec3> p, const std::vector<Solid>& solids,
                         float thickness, float elapsed, ContactSet& contacts) {
  const std::size_t ns = contacts.solid_count;
  if (ns == 0) return;
  const std::size_t nf = contacts.faces.size() / ns, ne = contacts.edges.size() / ns,
                    nv = contacts.vertices.size() / ns;
  for (std::size_t s = 0; s < ns; ++s) {
    const Solid& solid = solids[s];
    solid.shape.visit([&](const auto& shape) {
      if (nf > 0) carry(solid, shape, topology.triangles, p, elapsed, thickness, contacts.faces.state.data() + s * nf,
                        contacts.faces.contacts.data() + s * nf);
      if (ne > 0) carry(solid, shape, topology.edges, p, elapsed, thickness, contacts.edges.state.data() + s * ne,
                        contacts.edges.contacts.data() + s * ne);
      if (nv > 0) carry(solid, shape, VertexList{nv}, p, elapsed, thickness, contacts.vertices.state.data() + s * nv,
                        contacts.vertices.contacts.data() + s * nv);
    });
  }
}

void project_contacts(std::span<const VertexCorrection> corrections, std::span<const Vec3> x, std::span<Vec3> p,
                      float dt_s) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), 2048), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const VertexCorrection& c = corrections[i];
      if (c.contributions == 0) continue;
      p[i] += c.dp;
      const Vec3 moved = p[i] - x[i] - dt_s * c.surface_velocity;
      const Vec3 tangential = moved - moved.dot(c.normal) * c.normal;
      const float length = tangential.norm();
      const float limit = c.friction * c.dp.norm();
      p[i] -= length <= limit ? tangential : Vec3(tangential * (limit / length));
    }
  });
}

}  // namespace drape
