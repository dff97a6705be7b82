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

template <class Elements, class Shape>
void reevaluate(const Shape& shape, const Elements& elements, std::span<const Vec3> p, float thickness,
                const SlotState* state, Contact* slots) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, elements.size(), 1024), [&](const auto& range) {
    for (std::size_t e = range.begin(); e != range.end(); ++e) {
      if (state[e] != SlotState::Found) continue;
      Contact& c = slots[e];
      c.point = Vec3::Zero();
      const auto corners = elements[e];
      for (std::size_t k = 0; k < corners.size(); ++k)
        c.point += c.weights[static_cast<Eigen::Index>(k)] * p[corners[k]];
      const SdfSample s = shape.sample(c.point);
      c.depth = thickness - s.phi;
      c.normal = s.grad;
    }
  });
}

}  // namespace

void reevaluate_contacts(const ClothTopology& topology, std::span<const Vec3> p, const std::vector<Solid>& solids,
                         float thickness, ContactSet& contacts) {
  const std::size_t ns = contacts.solid_count;
  if (ns == 0) return;
  const std::size_t nf = contacts.faces.size() / ns, ne = contacts.edges.size() / ns,
                    nv = contacts.vertices.size() / ns;
  for (std::size_t s = 0; s < ns; ++s) {
    solids[s].shape.visit([&](const auto& shape) {
      if (nf > 0) reevaluate(shape, topology.triangles, p, thickness, contacts.faces.state.data() + s * nf,
                                contacts.faces.contacts.data() + s * nf);
      if (ne > 0) reevaluate(shape, topology.edges, p, thickness, contacts.edges.state.data() + s * ne,
                                contacts.edges.contacts.data() + s * ne);
      if (nv > 0) reevaluate(shape, VertexList{nv}, p, thickness, contacts.vertices.state.data() + s * nv,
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
