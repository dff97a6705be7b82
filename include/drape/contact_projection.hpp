#pragma once
// Position-level contacts of the `stable` response (drape's extension of the paper).
//
// The paper's responses change only velocities, so on a solid that the cloth wraps under tension
// every substep's stretch projection pulls the wrapped vertices back into the solid and the contact
// pushes them out one substep later: trembling, penetration and stretch. `stable` also projects the
// contacts inside the constraint solve, after the cloth constraints, so each substep ends outside
// the solid. The candidates come from the previous substep's search (with a speculative margin);
// each keeps its barycentric contact point, whose phi and grad phi are sampled anew on p.
#include <drape/contact_response.hpp>

#include <span>

namespace drape {

/// Re-samples every found contact at its barycentric point of the positions p: depth and normal
/// are updated, so active() says whether the constraint is violated there now.
void reevaluate_contacts(const ClothTopology& topology, std::span<const Vec3> p, const std::vector<Solid>& solids,
                         float thickness, ContactSet& contacts);

/// Moves p by the gathered corrections, then applies Coulomb friction at position level (Macklin et
/// al. 2014, "Unified Particle Physics for Real-Time Applications", eq. 24): the tangential
/// displacement of the substep, relative to the solid's surface, is removed when it is within mu
/// times the normal correction (static), else shortened by that much (kinetic).
void project_contacts(std::span<const VertexCorrection> corrections, std::span<const Vec3> x, std::span<Vec3> p,
                      float dt_s);

}  // namespace drape
