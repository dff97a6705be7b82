#include <drape/contact_projection.hpp>

#include <drape/parallel.hpp>

#include "sphere_lanes.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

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

/// Position-level Coulomb friction (Macklin et al. 2014, eq. 24): of a contact point's displacement
/// `moved` over the substep (relative to the solid's surface), the tangential part to take back,
/// all of it within `limit` (mu times the normal correction: static), else `limit` of it (kinetic).
Vec3 friction_taken_back(const Vec3& moved, const Vec3& normal, float limit) {
  const Vec3 tangential = moved - moved.dot(normal) * normal;
  const float slip = tangential.norm();
  return slip <= limit ? tangential : Vec3(tangential * (limit / slip));
}

/// The vertices [begin, end) of the loop below, four at a time, where their only solid is a sphere
/// at rest: carry and the projection of one contact (CorrectionSum with one push, its average, the
/// friction) written lane-wise in the scalar code's order of operations (lanes.hpp), so each vertex
/// and contact ends to the bit where the scalar loop leaves it (tested). Returns where it stopped:
/// the scalar loop takes the last vertices. A push's square roots and divisions bound the scalar
/// loop (a third of `stable`'s extra cost per substep at N = 128 was here).
std::size_t project_on_resting_sphere(const SphereLanes& sphere, const Solid& solid, std::span<Vec3> p,
                                      std::span<const Vec3> x, std::span<const float> inv_mass, float thickness,
                                      ContactSlots& slots, std::size_t begin, std::size_t end) {
  using namespace lanes;
  const F4 zero = splat(0.0f), one = splat(1.0f);
  std::size_t i = begin;
  for (; i + 4 <= end; i += 4) {
    bool any = false;
    M4 found;
    for (int k = 0; k < 4; ++k) {
      const bool f = inv_mass[i + k] > 0.0f && slots.state[i + k] == SlotState::Found;
      found[k] = f ? -1 : 0;
      any |= f;
    }
    if (!any) continue;
    // Lanes not found take their own position as the contact's: computed, never kept.
    const Index at[4] = {static_cast<Index>(i), static_cast<Index>(i + 1), static_cast<Index>(i + 2),
                         static_cast<Index>(i + 3)};
    const V3 point = V3::gather(p.data(), at);
    V3 normal = V3::splat(Vec3::UnitY()), surface = point;
    F4 depth = zero;
    for (int k = 0; k < 4; ++k) {
      if (!found[k]) continue;
      const Contact& c = slots.contacts[i + k];
      normal.x[k] = c.normal.x(), normal.y[k] = c.normal.y(), normal.z[k] = c.normal.z();
      surface.x[k] = c.point.x(), surface.y[k] = c.point.y(), surface.z[k] = c.point.z();
      depth[k] = c.depth;
    }
    // carry
    const SphereLanes::Field field = sphere.sample(point);
    const M4 facing = dot(field.grad, normal) > splat(kSameFacing);
    depth = select(facing, splat(thickness) - field.phi, depth - dot(normal, point - surface));
    normal = select(facing, field.grad, normal);
    for (int k = 0; k < 4; ++k) {
      if (!found[k]) continue;
      Contact& c = slots.contacts[i + k];
      c.depth = depth[k];
      c.normal = normal.lane(k);
      c.point = point.lane(k);
    }
    // project: one push of `depth` along `normal`, averaged over one contribution. On the lanes
    // kept (depth > 0) the average's identities are exact and left out: dp * (1 / 1) is dp, so the
    // push is |dp|; the sums of friction and weight start from 0 + a positive value; the surface
    // of a solid at rest has no velocity. The sum of dp keeps its 0 + (0 + -0 is +0).
    const V3 dp = V3{zero, zero, zero} + depth * normal;
    const F4 push = lanes::sqrt(dot(dp, dp));
    const V3 direction = select(push > zero, (one / push) * dp, V3::splat(Vec3::UnitY()));
    const F4 friction = (depth * splat(solid.friction)) * (one / depth);
    const M4 apply = found & (depth > zero) & ~(push <= zero);
    const V3 pushed = point + dp;
    const V3 moved = pushed - V3::gather(x.data(), at);
    const V3 tangential = moved - dot(moved, direction) * direction;
    const F4 slip = lanes::sqrt(dot(tangential, tangential));
    const F4 limit = friction * push;
    const V3 kept = select(slip <= limit, tangential, (limit / slip) * tangential);
    const V3 result = select(apply, pushed - kept, point);
    for (int k = 0; k < 4; ++k) p[i + k] = result.lane(k);
  }
  return i;
}

}  // namespace

void support_inverse_masses(std::span<const float> inv_mass, std::span<const float> clearance,
                            std::span<const float> previous, float thickness, float support, std::span<float> out,
                            std::size_t begin, std::size_t end) {
  const float least = 1.0f / support, band = 1.0f / (kSupportBand * thickness);
  const bool held = previous.size() == clearance.size();
  for (std::size_t i = begin; i != end; ++i) {
    const float nearest = held ? std::min(clearance[i], previous[i]) : clearance[i];
    const float u = std::clamp((nearest - thickness) * band, 0.0f, 1.0f);
    out[i] = inv_mass[i] * (least + (1.0f - least) * u);
  }
}

void project_tip_contacts(std::span<Vec3> p, std::span<const Vec3> x, const ClothTopology& topology,
                          std::span<const float> inv_mass, const std::vector<Solid>& solids,
                          const ContactSettings& settings, float dt_s, const ContactSet& contacts) {
  const std::size_t nf = topology.triangles.size();
  for (const std::size_t slot : contacts.tip_slots) {
    const Contact& tip = contacts.tips.contacts[slot];
    const Triangle& t = topology.triangles[slot % nf];
    const Solid& solid = solids[slot / nf];
    // phi is 1-Lipschitz and no point of the face moved further than its corners since the search:
    // a face that was further than that beyond the thickness is still beyond it, if the solid is
    // where it was.
    const float moved_most = std::sqrt(std::max({(p[t[0]] - x[t[0]]).squaredNorm(), (p[t[1]] - x[t[1]]).squaredNorm(),
                                                 (p[t[2]] - x[t[2]]).squaredNorm()}));
    if (solid.velocity.at_rest() && tip.depth + moved_most < 0.0f) continue;
    // From the search's deepest point: the face has moved little since (x is where it searched).
    Vec3 start;
    closest_point_on_triangle(tip.point, x[t[0]], x[t[1]], x[t[2]], start);
    const SurfacePoint deepest = deepest_point_on_triangle_from(solid.shape, p[t[0]], p[t[1]], p[t[2]], start, settings);
    const float depth = settings.thickness - deepest.sdf.phi;
    if (depth <= 0.0f) continue;
    Vec3 normal = deepest.sdf.grad;
    if (normal.dot(tip.normal) < kSameFacing) {
      normal = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
      if (!(normal.squaredNorm() > 0.0f)) continue;
      normal.normalize();
      if (normal.dot(tip.normal) < 0.0f) normal = -normal;
    }
    Vec3 correction = depth * normal;
    const Vec3& w = deepest.bary;
    Vec3 moved = deepest.point + correction - (w[0] * x[t[0]] + w[1] * x[t[1]] + w[2] * x[t[2]]);
    if (!solid.velocity.at_rest()) moved -= dt_s * solid.surface_velocity(deepest.point);
    correction -= friction_taken_back(moved, normal, solid.friction * depth);
    // The point's correction shared over the corners as the PBD projection shares a push.
    const Vec3 share = corner_pushes(1.0f, w, std::array<float, 3>{inv_mass[t[0]], inv_mass[t[1]], inv_mass[t[2]]});
    for (std::size_t k = 0; k < 3; ++k)
      if (share[static_cast<int>(k)] > 0.0f) p[t[k]] += share[static_cast<int>(k)] * correction;
  }
}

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
    p[i] -= friction_taken_back(p[i] - x[i] - dt_s * vc.surface_velocity, vc.normal, vc.friction * push);
  };
  for (std::size_t s = 0; s < ns; ++s) {
    const Solid& solid = solids[s];
    const bool moving = elapsed > 0.0f && !solid.velocity.at_rest();
    const bool last = s + 1 == ns;  // the last solid's pass also projects: one pass for one solid
    solid.shape.visit([&](const auto& shape) {
      parallel_chunks(0, nv, 2048, [&](const ChunkRange& range) {
        std::size_t i = range.begin();
        if constexpr (std::is_same_v<std::decay_t<decltype(shape)>, TypedShape<Sphere>>)
          if (ns == 1 && solid.velocity.at_rest())
            i = project_on_resting_sphere(SphereLanes{shape}, solid, p, x, inv_mass, thickness,
                                          contacts.vertices, i, range.end());
        for (; i != range.end(); ++i) {
          if (inv_mass[i] <= 0.0f) continue;
          if (contacts.vertices.found(s * nv + i))
            carry(solid, shape, moving, p[i], elapsed, thickness, contacts.vertices.contacts[s * nv + i]);
          if (last) project(i);
        }
      });
    });
  }
}

}  // namespace drape
