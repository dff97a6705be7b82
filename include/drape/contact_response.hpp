#pragma once
// Contact response (paper Sec. 3-4): the PBD projection of C = phi(p) - thickness (eq. 2-4),
// distributed to the element's vertices by barycentric weights and inverse masses (corner_pushes in
// contact_search.hpp, which the search computes per contact), gathered per vertex, turned into a
// velocity correction v_c = dp / dt_s, and applied by one of the responses:
//   Baseline : v = v + v_c                      (the previous method; trembles at rest)
//   Proposed : v = v_t + v_c                    (normal velocity removed whenever in contact)
//   Stable   : Proposed, plus the vertices' contacts and the faces over a solid's tips projected on
//              positions inside the constraint solve and the deformation damped (drape's
//              extension: contact_projection.hpp, damping.hpp, docs/contact.md)
// All apply Coulomb friction to the tangential velocity, bounded by mu |v_c| per substep, so
// baseline and proposed differ only in how they treat the normal velocity. Against a moving solid,
// v is taken relative to the solid's surface velocity u (v - u is split and damped, then u is added
// back), so the response and friction act in the solid's frame.
#include <drape/contact_search.hpp>

#include <span>
#include <string_view>
#include <optional>

namespace drape {

enum class ResponseMethod { Baseline, Proposed, Stable };
/// Every response, in the order reports list them.
std::span<const ResponseMethod> all_response_methods();
std::string_view to_string(ResponseMethod m);
std::optional<ResponseMethod> parse_response_method(std::string_view name);

/// The one correction a vertex receives: contacts touching it are averaged, never summed (SCENES.md:
/// a vertex shared by several contacting triangles must not get the sum of their corrections).
struct VertexCorrection {
  Vec3 dp = Vec3::Zero();      ///< averaged position correction
  Vec3 normal = Vec3::Zero();  ///< unit contact normal (weighted mean of the contributing normals)
  float friction = 0.0f;       ///< weighted mean friction coefficient of the touching solids
  int contributions = 0;       ///< contacts averaged (0: not in contact)
  Vec3 surface_velocity = Vec3::Zero();  ///< weighted mean velocity of the solids' surface at the contacts
};

/// The running sum of the pushes a vertex receives, and their per-vertex average: the one rule of
/// the collision step's gather and of the stable response's contacts inside the solve.
struct CorrectionSum {
  Vec3 dp = Vec3::Zero();                ///< sum of the pushes
  Vec3 surface_velocity = Vec3::Zero();  ///< sum of the solids' surface velocities, weighted by push
  float friction = 0.0f, weight = 0.0f;  ///< sums of mu times push and of the pushes
  int count = 0;
  /// A push of `magnitude` along the unit `normal` from `solid` at `point`; `moving`: the solid's
  /// surface has a velocity there (a resting solid's would add only zeros, so it is skipped).
  void add(float magnitude, const Vec3& normal, const Solid& solid, const Vec3& point, bool moving) {
    dp += magnitude * normal;
    friction += magnitude * solid.friction;
    if (moving) surface_velocity += magnitude * solid.surface_velocity(point);
    weight += magnitude;
    ++count;
  }
  /// The average: dp over the count, the pushes' direction, friction and surface velocity weighted
  /// by push. All zero (contributions 0) when nothing was added. Inline: called, its result came
  /// back through the stack in 4-byte stores that the caller's 8-byte copy stalled on.
  VertexCorrection average() const {
    VertexCorrection vc;
    vc.contributions = count;
    if (count == 0) return vc;
    // Reciprocals, then products: three divisions where there were nine.
    vc.dp = dp * (1.0f / static_cast<float>(count));
    const float nn = dp.norm();
    vc.normal = nn > 0.0f ? Vec3(dp * (1.0f / nn)) : Vec3::UnitY();
    const float per_weight = 1.0f / weight;
    vc.friction = friction * per_weight;
    vc.surface_velocity = surface_velocity * per_weight;
    return vc;
  }
};

/// Gathers, per vertex, the corrections of all active contacts that touch it. Deterministic and
/// parallel over vertices (each vertex reads its incident elements; nothing is scattered).
void gather_corrections(const ClothTopology& topology, const ContactSet& contacts, const std::vector<Solid>& solids,
                        std::span<VertexCorrection> out);

/// Applies the velocity response to every corrected vertex; returns how many were corrected.
std::size_t apply_response(ResponseMethod method, float dt_s, std::span<const VertexCorrection> corrections,
                           std::span<Vec3> v);

}  // namespace drape
