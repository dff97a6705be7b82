#pragma once
// Position-level contacts of the `stable` response (drape's extension of the paper).
//
// The paper's responses change only velocities, so on a solid that the cloth wraps under tension
// every substep's stretch projection pulls the wrapped vertices back into the solid and the contact
// pushes them out one substep later: trembling, penetration and stretch. `stable` also projects the
// contacts inside the constraint solve, after the cloth constraints, so each substep ends outside
// the solid. The candidates come from the previous substep's search (with a speculative margin);
// each keeps its barycentric contact point, where the field is sampled anew on p while its normal
// stays within 25 degrees of the search's; past that the contact keeps the plane the search found
// (normal and phi), carried with a moving solid. Re-sampling alone flips the normal wherever the
// point crosses the medial axis of a thin part (a level set's bunny ear) and pushes the cloth
// through to the other side (docs/contact.md has the measurements).
#include <drape/contact_response.hpp>

#include <span>

namespace drape {

/// Takes every found contact to its barycentric point of the positions p: depth and normal from the
/// field there, or, where its normal turned too far, depth against the contact's plane moved with
/// its solid over `elapsed` seconds (the time since the contacts were last taken; 0 for a further
/// pass of the same substep). active() then says whether the constraint is violated there now.
void reevaluate_contacts(const ClothTopology& topology, std::span<const Vec3> p, const std::vector<Solid>& solids,
                         float thickness, float elapsed, ContactSet& contacts);

/// Moves p by the gathered corrections, then applies Coulomb friction at position level (Macklin et
/// al. 2014, "Unified Particle Physics for Real-Time Applications", eq. 24): the tangential
/// displacement of the substep, relative to the solid's surface, is removed when it is within mu
/// times the normal correction (static), else shortened by that much (kinetic).
void project_contacts(std::span<const VertexCorrection> corrections, std::span<const Vec3> x, std::span<Vec3> p,
                      float dt_s);

}  // namespace drape
