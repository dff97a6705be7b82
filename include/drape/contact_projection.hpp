#pragma once
// Position-level contacts of the `stable` response (drape's extension of the paper).
//
// The paper's responses change only velocities, so on a solid that the cloth wraps under tension
// every substep's stretch projection pulls the wrapped vertices back into the solid and the contact
// pushes them out one substep later: trembling, penetration and stretch. `stable` also projects the
// vertices' contacts inside the constraint solve, after the cloth constraints, so each substep ends
// with the vertices outside the solid. The candidates are the vertices the previous substep's search
// found within a speculative margin; each is sampled anew at its moved position while the field's
// normal there stays within 25 degrees of the search's; past that the contact keeps the plane the
// search found (normal and phi), carried with a moving solid. Re-sampling alone flips the normal
// wherever the point crosses the medial axis of a thin part (a level set's bunny ear) and pushes the
// cloth through to the other side.
//
// Vertices, and of the faces only the tips, not every face and edge of the collision step: a face's
// or an edge's contact kept the barycentric point of the search, found on the positions before the
// solve moved them, and pushed its corners by how far that point is from the vertex. On a sphere's
// top that point jumps between the corners from one substep to the next and the push with it (a
// period-2 oscillation of 0.25 mm per substep at N = 64). But a solid's tip, sharper than the
// triangles, pokes between the vertices where no vertex contact sees it, and a face answered at
// velocity level once per collision step lets it through the sheet (a bunny's ears). So the faces
// whose deepest point lies well below their corners' field (ContactSettings::tip_depth) are held
// inside the solve too, each searched again on p from where the search left it. The other faces
// and the edges keep the velocity response of step 4, as in `proposed` (docs/contact.md has the
// measurements).
#include <drape/contact_response.hpp>

#include <span>

namespace drape {

/// The inverse masses by which the hierarchy's coarse levels weigh the cloth under `stable` (its
/// support), for the vertices [begin, end). The coarse levels solve the sheet's long-range
/// inextensibility before its contacts, which come last in the solve; weighed by the cloth's own
/// masses they drag the cloth that rests on a solid as readily as the free cloth, so a sheet held
/// up by a few vertices (on a bunny's ear tip) hangs from them ever longer until the strain guard
/// stops it. With the solid's support in the masses the free cloth moves toward the held cloth.
/// A vertex within `thickness` of a solid (its clearance, the least of the last search's and the
/// one's before, `previous`, where that is given) counts `support` times its mass, one
/// kSupportBand thicknesses further out its own mass, linearly in inverse mass between; pinned
/// vertices stay pinned. A band and the older search, not a step at the last contact: masses that
/// follow every bounce of a vertex feed it (a period-2 bounce of 2 mm that the solve turned into a
/// 9 mm jump through the surface, measured on the bunny; docs/contact.md).
inline constexpr float kSupportBand = 2.0f;
void support_inverse_masses(std::span<const float> inv_mass, std::span<const float> clearance,
                            std::span<const float> previous, float thickness, float support, std::span<float> out,
                            std::size_t begin, std::size_t end);

/// Holds the cloth's faces off the solids' tips that the last search listed (ContactSet::tips; a
/// part of the solid sharper than the triangles, which pokes between the vertices where the vertex
/// contacts cannot see it): each tip's face is searched again on p, and where its deepest point
/// lies within the thickness, that point is moved out by its depth along the field's normal by
/// the PBD projection over the corners (corner_pushes), with position-level Coulomb friction on
/// the point as for the vertices (its slip over the substep of dt_s, relative to the solid's
/// surface). Where the normal there has turned more than 25 degrees from the
/// search's, the point has crossed the medial axis of a thin part (an ear), and the face's own
/// normal, turned to the search's side, takes its place. Serial: a few hundred faces at most,
/// whose corners neighbouring tips share.
void project_tip_contacts(std::span<Vec3> p, std::span<const Vec3> x, const ClothTopology& topology,
                          std::span<const float> inv_mass, const std::vector<Solid>& solids,
                          const ContactSettings& settings, float dt_s, const ContactSet& contacts);

/// Takes every found vertex contact to the vertex's position in p: depth and normal from the field
/// there, or, where its normal turned too far, depth against the contact's plane moved with its
/// solid over `elapsed` seconds (the time since the contacts were last taken; 0 for a further pass
/// of the same substep). Then moves each vertex with a violated contact by its depth along the
/// normal (averaged over the solids it touches) and applies Coulomb friction at position level
/// (Macklin et al. 2014, "Unified Particle Physics for Real-Time Applications", eq. 24): the
/// tangential displacement of the substep from x, relative to the solid's surface, is removed when
/// it is within mu times the normal correction (static), else shortened by that much (kinetic).
/// Pinned vertices (inverse mass 0) stay. One parallel pass over the vertices.
void project_vertex_contacts(std::span<Vec3> p, std::span<const Vec3> x, std::span<const float> inv_mass,
                             const std::vector<Solid>& solids, float thickness, float elapsed, float dt_s,
                             ContactSet& contacts);

}  // namespace drape
