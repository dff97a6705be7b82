#pragma once
// What the viewer draws over a cloth to show what the contact handling did: the contacts found (a
// line along each normal from its contact point), the triangles the search culled, searched and
// found, the vertices inside a solid, and the mesh's edges.
#include <drape/contact_search.hpp>
#include <drape/render/renderer.hpp>

namespace drape::view {

struct OverlayOptions {
  bool contacts = false;     ///< contact points and normals, coloured by element kind
  bool search = false;       ///< triangles tinted by what the search did with them
  bool penetration = false;  ///< vertices inside a solid (phi < 0), red, seen through everything
  bool wireframe = false;    ///< the cloth's edges
  bool any() const { return contacts || search || penetration || wireframe; }
};

/// What build_overlay marked (for the viewer's panel and tests).
struct OverlayCounts {
  std::size_t contacts = 0;            ///< active contacts (depth > 0) of faces, edges and vertices
  std::size_t culled = 0, searched = 0, found = 0;  ///< triangles, by their furthest state over the solids
  std::size_t penetrating = 0;         ///< vertices with phi < 0
};

/// Marks colours, linear RGB with alpha.
namespace overlay_colour {
inline const Eigen::Vector4f kFaceContact(0.10f, 0.55f, 1.00f, 1.0f);
inline const Eigen::Vector4f kEdgeContact(1.00f, 0.25f, 0.90f, 1.0f);
inline const Eigen::Vector4f kVertexContact(1.00f, 0.85f, 0.10f, 1.0f);
inline const Eigen::Vector4f kSearched(1.00f, 0.90f, 0.20f, 0.35f);
inline const Eigen::Vector4f kFound(0.15f, 0.85f, 0.30f, 0.55f);
inline const Eigen::Vector4f kPenetrating(1.00f, 0.05f, 0.05f, 1.0f);
inline const Eigen::Vector4f kWire(0.05f, 0.05f, 0.08f, 0.55f);
}  // namespace overlay_colour

/// Appends the marks of one cloth at positions x to `out`, drawn shifted by `shift` (a viewer's
/// side-by-side twin). `contacts` is the cloth's last search against `solids`; normals are drawn
/// `normal_length` long.
OverlayCounts build_overlay(const ClothTopology& topology, std::span<const Vec3> x, const ContactSet& contacts,
                            const std::vector<Solid>& solids, const OverlayOptions& options, float normal_length,
                            const Vec3& shift, render::Overlay& out);

}  // namespace drape::view
