#include <drape/view/overlay.hpp>

#include <algorithm>

namespace drape::view {
namespace {

/// The contacts of one kind of element: a point and a line along its normal for each active one.
std::size_t mark_contacts(const ContactSlots& slots, const Eigen::Vector4f& colour, float length, const Vec3& shift,
                          render::Overlay& out) {
  std::size_t count = 0;
  for (std::size_t slot = 0; slot < slots.size(); ++slot) {
    const Contact* c = slots.active(slot);
    if (!c) continue;
    const Vec3 p = c->point + shift;
    out.points.add(p, colour);
    out.lines.add(p, colour);
    out.lines.add(p + length * c->normal, colour);
    ++count;
  }
  return count;
}

}  // namespace

OverlayCounts build_overlay(const ClothTopology& topology, std::span<const Vec3> x, const ContactSet& contacts,
                            const std::vector<Solid>& solids, const OverlayOptions& options, float normal_length,
                            const Vec3& shift, render::Overlay& out) {
  OverlayCounts counts;
  const std::size_t nf = topology.triangles.size();
  if (options.search && contacts.faces.size() == nf * contacts.solid_count) {
    for (std::size_t f = 0; f < nf; ++f) {
      SlotState state = SlotState::Culled;
      for (std::size_t s = 0; s < contacts.solid_count; ++s) state = std::max(state, contacts.faces.state[s * nf + f]);
      if (state == SlotState::Culled) {
        ++counts.culled;
        continue;  // most triangles: left as they are drawn
      }
      const Eigen::Vector4f& colour = state == SlotState::Found ? overlay_colour::kFound : overlay_colour::kSearched;
      ++(state == SlotState::Found ? counts.found : counts.searched);
      for (const Index i : topology.triangles[f]) out.triangles.add(x[i] + shift, colour);
    }
  }
  if (options.wireframe)
    for (const Edge& e : topology.edges) {
      out.lines.add(x[e[0]] + shift, overlay_colour::kWire);
      out.lines.add(x[e[1]] + shift, overlay_colour::kWire);
    }
  if (options.contacts) {
    counts.contacts += mark_contacts(contacts.faces, overlay_colour::kFaceContact, normal_length, shift, out);
    counts.contacts += mark_contacts(contacts.edges, overlay_colour::kEdgeContact, normal_length, shift, out);
    counts.contacts += mark_contacts(contacts.vertices, overlay_colour::kVertexContact, normal_length, shift, out);
  }
  if (options.penetration && !solids.empty())
    for (const Vec3& p : x)
      if (nearest_solid(solids, p).sdf.phi < 0.0f) {
        out.on_top.add(p + shift, overlay_colour::kPenetrating);
        ++counts.penetrating;
      }
  return counts;
}

}  // namespace drape::view
