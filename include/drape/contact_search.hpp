#pragma once
// Contact detection on faces, edges and vertices (paper Sec. 3; Macklin et al. 2020, "Local
// Optimization for Robust Signed Distance Field Collision").
//
// Per element: bounding-sphere culling, with spheres centred on the corners (radius: the corner's
// longest edge), so the vertices' own samples decide it and culling costs no sample of its own
// (phi is 1-Lipschitz: no point of the sphere is deeper than phi(centre) - radius), then the
// deepest point of the element in the solid,
//   closed form where the solid has one (plane: lowest corner; sphere: closest point to the centre;
//   capsule: closest point to the axis; box and rounded box: the lowest corner over one face's
//   region, and outside beside one edge the point nearest the edge or a corner; cylinder: the
//   lowest corner over a cap's region),
//   projected gradient descent x_{i+1} = P(x_i - alpha grad phi(x_i)) otherwise.
// Faces are searched before edges: with a closed form, an edge of a face out of contact is culled
// too (it is part of that face, so no deeper than the face's deepest point).
// The descent never increases phi: a step that would is shortened (backtracking) until it does not,
// since with alpha = 1 m the plain step overshoots on solids smaller than about a metre.
// Each descent starts from the deepest of the element's corners, its centroid and (warm start) the
// point where the search before left it; from there its line searches try short steps first, so a
// cloth that moved little takes a step or two of a few samples each.
// Each contact found carries its PBD projection split over the element's corners (corner_pushes,
// eq. 2-4), computed here where the element's corners are at hand: the response gathers them.
#include <drape/cloth.hpp>
#include <drape/sdf.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace drape {

struct ContactSettings {
  float thickness = 0.002f;      ///< contact offset (m): the constraint is C = phi(p) - thickness >= 0
  int descent_iterations = 20;   ///< cap of projected gradient descent iterations
  float descent_step = 1.0f;     ///< alpha (m per unit gradient)
  float descent_tolerance = 1e-7f;  ///< stop once a step moves the point less than this (m)
  bool faces = true;             ///< search triangle faces
  bool edges = true;             ///< search mesh edges
  bool vertices = true;          ///< test vertices
  bool closed_form = true;       ///< use the closed-form deepest point where the solid has one (a plane, a sphere, a capsule; a box where the element lies over one face or beside one edge, a cylinder over a cap)
  /// Start each face's and edge's descent also from the deepest point the search before found
  /// on it (DescentStarts): the cloth moves little in a substep, so the descent there is mostly
  /// done, and it keeps to the same local minimum from one substep to the next.
  bool warm_start = true;
  /// Vertices with phi < thickness + vertex_margin are reported too (as found, not yet active): the
  /// `stable` response re-evaluates them on the predicted positions inside the constraint solve.
  /// Faces and edges are found only where they are in contact (tips, below, within the tip band).
  float vertex_margin = 0.0f;
  /// Tips (the `stable` response; 0 lists none): on every solid but planes and spheres (whose
  /// closed forms list none), a face
  /// whose deepest point lies more than tip_depth deeper than its corners' field interpolated
  /// there (a part of the solid sharper than the cloth's triangles, poking between the vertices
  /// where only the face sees it), within the tip band, is also listed in ContactSet::tips.
  float tip_depth = 0.0f;
  /// The band tips are listed in: thickness + max(vertex_margin, thickness). A thickness past the
  /// contact at least, so a face that the solve left at the thickness stays listed at rest (in a
  /// band of the margin alone the bunny's 12 drops trembled 1.3 times as much).
  float tip_band() const { return thickness + std::max(vertex_margin, thickness); }
};

/// A point of a triangle (or segment) with its barycentric weights and the field there.
struct SurfacePoint {
  Vec3 point;
  Vec3 bary;  ///< weights of the corners (third is 0 on a segment)
  SdfSample sdf;
  int iterations = 0;  ///< accepted descent steps (0 for closed form)
};

/// Closest point of triangle abc to q (Ericson, Real-Time Collision Detection, 5.1.5): the projection P.
Vec3 closest_point_on_triangle(const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c, Vec3& bary);
/// Closest point of segment ab to q; t in [0, 1] is the weight of b.
Vec3 closest_point_on_segment(const Vec3& q, const Vec3& a, const Vec3& b, float& t);

/// Deepest point of a triangle / segment: closed form where available (and enabled), else descent.
SurfacePoint deepest_point_on_triangle(const Shape& shape, const Vec3& a, const Vec3& b, const Vec3& c,
                                       const ContactSettings& settings);
SurfacePoint deepest_point_on_segment(const Shape& shape, const Vec3& a, const Vec3& b,
                                      const ContactSettings& settings);
/// The projected gradient descent alone, whatever the shape (to test it against the closed forms).
SurfacePoint descend_on_triangle(const Shape& shape, const Vec3& a, const Vec3& b, const Vec3& c,
                                 const ContactSettings& settings);
/// deepest_point_on_triangle, where the descent runs from the point of barycentric weights `start`
/// alone: a face searched again after a small move (a tip inside the solve) takes a step or two
/// from where the last search left it.
SurfacePoint deepest_point_on_triangle_from(const Shape& shape, const Vec3& a, const Vec3& b, const Vec3& c,
                                            const Vec3& start, const ContactSettings& settings);

/// A corner's push where it takes none (a pinned corner, or no corner of the element free to move).
inline constexpr float kNoPush = -1.0f;

/// The PBD projection (paper eq. 2-4) of a contact `depth` deep at the point with barycentric
/// weights w over an element's K corners of inverse masses inv_mass: for C(x_1..x_K) =
/// phi(sum_j w_j x_j) - thickness, grad_{x_j} C = w_j n, so corner k moves along n by
///   push_k = -C w_k m_k^-1 / sum_j w_j^2 m_j^-1,
/// or takes none (kNoPush). Corners past K take none.
template <std::size_t K>
Vec3 corner_pushes(float depth, const Vec3& w, const std::array<float, K>& inv_mass) {
  float denom = 0.0f;
  for (int j = 0; j < static_cast<int>(K); ++j) denom += w[j] * w[j] * inv_mass[static_cast<std::size_t>(j)];
  Vec3 push = Vec3::Constant(kNoPush);
  for (int k = 0; k < static_cast<int>(K); ++k) {
    const float own = w[k] * inv_mass[static_cast<std::size_t>(k)];
    if (!(denom <= 0.0f || own <= 0.0f)) push[k] = depth * own / denom;
  }
  return push;
}

/// One contact of an element (face, edge or vertex) with one solid, and its projection split over
/// the element's corners. The search computes the projection where it finds the contact, once per
/// contact; the response's gather, which meets each contact once per corner, only adds it.
struct Contact {
  Vec3 push = Vec3::Constant(kNoPush);  ///< corner_pushes of the element's corners, as found by the search
  Vec3 normal = Vec3::UnitY();  ///< grad phi at the contact point
  float depth = 0.0f;           ///< -C = thickness - phi(p); the constraint is violated when > 0
  bool active() const { return depth > 0.0f; }
  Vec3 point = Vec3::Zero();    ///< the contact point p (world): where the solid's surface velocity is taken
};

/// What the search did with one element and one solid.
enum class SlotState : std::uint8_t {
  Culled,    ///< rejected without a deepest point: by its bounding spheres, or (an edge) by its faces
  Searched,  ///< deepest point computed, not in contact (a vertex: beyond thickness + vertex_margin)
  Found,     ///< in contact (a vertex: within thickness + vertex_margin): its Contact is written
};

/// The contacts of one kind of element against every solid, slot = solid * element_count + element.
/// Most elements are culled: they cost one byte of `state`, and their Contact is left unwritten
/// (the search writes and the response reads only the contacts found).
struct ContactSlots {
  std::vector<SlotState> state;
  std::vector<Contact> contacts;  ///< valid only where found
  std::size_t size() const { return state.size(); }
  void resize(std::size_t n) {
    state.resize(n);
    contacts.resize(n);
  }
  bool found(std::size_t slot) const { return state[slot] == SlotState::Found; }
  /// The contact of a slot, or nullptr when the element was not found.
  const Contact* get(std::size_t slot) const { return found(slot) ? &contacts[slot] : nullptr; }
  const Contact* active(std::size_t slot) const {
    const Contact* c = get(slot);
    return c && c->active() ? c : nullptr;
  }
};

/// Where the descents of one search ended, for the next to start from (ContactSettings::warm_start):
/// per slot (as ContactSet::faces and edges), the barycentric weights of the deepest point the
/// latest descent there found, or kNoStart where none ever ran. A slot this search did not descend
/// on (culled, or a closed form) keeps what it held: a start is only one more candidate, so the
/// elements that never descend store nothing. Empty where no solid may be searched by descent, or
/// without ContactSettings::warm_start.
struct DescentStarts {
  std::vector<Vec3> faces, edges;
};
inline const Vec3 kNoStart = Vec3::Constant(-1.0f);
/// The weights of a start, or nullptr for kNoStart (weights a rounding below 0 still count).
inline const Vec3* start_at(const Vec3& weights) { return weights.x() < -0.5f ? nullptr : &weights; }

/// The result of one search.
struct ContactSet {
  ContactSlots faces, edges, vertices;
  std::size_t solid_count = 0;
  std::vector<float> vertex_phi;  ///< scratch of the search: phi of each vertex against the solid searched last
  std::vector<Vec3> vertex_grad;  ///< scratch: grad phi there
  /// Per vertex: phi against the nearest solid (the least over the solids), for the `stable`
  /// response's support weights (contact_projection.hpp).
  std::vector<float> clearance;
  /// Per vertex: 1 when it is a corner of some contact in contact at the search (a vertex found
  /// only within the margin is not), so the response skips the others at once.
  std::vector<std::uint8_t> touched;
  /// Per face and solid (slots as `faces`; empty when no tips are asked for): the tips found
  /// (ContactSettings::tip_depth), Contact::normal the field's gradient at the face's deepest
  /// point (the side the face must stay on), Contact::depth thickness - phi there and
  /// Contact::point the point. The corners of a tip count as that close to the solid in
  /// `clearance`: the tip holds them up as a contact holds a vertex.
  ContactSlots tips;
  std::vector<std::size_t> tip_slots;  ///< the slots of `tips` found, in order
  DescentStarts starts;  ///< where this search's descents ended
};

struct SearchStats {
  std::size_t elements = 0;    ///< element-solid pairs considered
  std::size_t culled = 0;      ///< rejected without a search (SlotState::Culled)
  std::size_t searched = 0;    ///< deepest point computed
  std::size_t in_contact = 0;  ///< with phi(p) < thickness
  std::size_t descended = 0;   ///< of the searched, faces and edges searched by the projected descent
  std::size_t descent_iterations = 0;  ///< summed over searched elements
  std::size_t tips = 0;        ///< faces listed as tips (ContactSettings::tip_depth)
};

/// Searches every enabled element of the cloth at positions x (of inverse masses inv_mass, for the
/// contacts' pushes) against every solid, in parallel. out is resized once and reused: no
/// allocation after the first call. `warm`: where the search before ended its descents (its
/// ContactSet::starts, for the same cloth and solids; ignored unless settings.warm_start).
void find_contacts(const ClothTopology& topology, std::span<const Vec3> x, std::span<const float> inv_mass,
                   const std::vector<Solid>& solids, const ContactSettings& settings, ContactSet& out,
                   SearchStats& stats, const DescentStarts* warm = nullptr);

}  // namespace drape
