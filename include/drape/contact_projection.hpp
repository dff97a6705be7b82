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
// Only vertices, not the faces and edges of the collision step: a face's or an edge's contact keeps
// the barycentric point of the search, found on the positions before the solve moved them, and
// pushes its corners by how far that point is from the vertex. On a sphere's top that point jumps
// between the corners from one substep to the next and the push with it (a period-2 oscillation of
// 0.25 mm per substep at N = 64). Faces and edges keep the velocity response of step 4, as in
// `proposed` (docs/contact.md has the measurements).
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
