#include <drape/contact_search.hpp>

#include <drape/parallel.hpp>

#include "sphere_lanes.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <limits>
#include <optional>
#include <type_traits>

// Flattening (every call inlined, recursively) is for optimised builds: under the sanitizers'
// instrumentation it took GCC over 20 minutes and 5 GB for this file.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define DRAPE_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define DRAPE_SANITIZED 1
#endif
#endif
#if defined(__OPTIMIZE__) && !defined(DRAPE_SANITIZED)
#define DRAPE_FLATTEN gnu::flatten
#else
#define DRAPE_FLATTEN
#endif

namespace drape {
namespace {

// The projections are forced inline into the search loops: called, their Vec3 results go through
// the stack and the next load stalls on that store (a quarter of an edge's search time).
[[gnu::always_inline]] inline Vec3 project_on_triangle(const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c,
                                                      Vec3& bary) {
  const Vec3 ab = b - a, ac = c - a, ap = q - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0f && d2 <= 0.0f) {
    bary = Vec3(1, 0, 0);
    return a;
  }
  const Vec3 bp = q - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0f && d4 <= d3) {
    bary = Vec3(0, 1, 0);
    return b;
  }
  const float vc = d1 * d4 - d3 * d2;
  // Each edge case also asks for the edge's squared length (d1 - d3 = |ab|^2 and so on) to be
  // positive: on a collapsed edge its case would divide 0 by 0, and the corners' and the other
  // edges' cases below find the point.
  if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f && d1 - d3 > 0.0f) {
    const float t = d1 / (d1 - d3);
    bary = Vec3(1 - t, t, 0);
    return a + t * ab;
  }
  const Vec3 cp = q - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0f && d5 <= d6) {
    bary = Vec3(0, 0, 1);
    return c;
  }
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f && d2 - d6 > 0.0f) {
    const float t = d2 / (d2 - d6);
    bary = Vec3(1 - t, 0, t);
    return a + t * ac;
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0.0f && (d4 - d3) >= 0.0f && (d5 - d6) >= 0.0f && (d4 - d3) + (d5 - d6) > 0.0f) {
    const float t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    bary = Vec3(0, 1 - t, t);
    return b + t * (c - b);
  }
  const float area = va + vb + vc;  // twice the area, squared: 0 only if the corners are collinear
  if (!(area > 0.0f)) {  // a sliver the cases above missed by rounding: its first corner, not NaN
    bary = Vec3(1, 0, 0);
    return a;
  }
  const float denom = 1.0f / area;
  const float v = vb * denom, w = vc * denom;
  bary = Vec3(1 - v - w, v, w);
  return a + v * ab + w * ac;
}

[[gnu::always_inline]] inline Vec3 project_on_segment(const Vec3& q, const Vec3& a, const Vec3& b, float& t) {
  const Vec3 ab = b - a;
  const float len2 = ab.squaredNorm();
  t = len2 > 0.0f ? std::clamp((q - a).dot(ab) / len2, 0.0f, 1.0f) : 0.0f;
  return a + t * ab;
}

}  // namespace

Vec3 closest_point_on_triangle(const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c, Vec3& bary) {
  return project_on_triangle(q, a, b, c, bary);
}

Vec3 closest_point_on_segment(const Vec3& q, const Vec3& a, const Vec3& b, float& t) {
  return project_on_segment(q, a, b, t);
}

namespace {

/// gap > reach, for a reach given squared.
inline bool clear_of(float gap, float reach_squared) { return gap > 0.0f && gap * gap > reach_squared; }

/// A triangle or a segment: its corners and the projection P onto it.
struct TriangleElement {
  Vec3 a, b, c;
  [[gnu::always_inline]] Vec3 project(const Vec3& q, Vec3& bary) const { return project_on_triangle(q, a, b, c, bary); }
  Vec3 centroid() const { return (a + b + c) / 3.0f; }
  float extent() const {
    return std::sqrt(std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()}));
  }
  /// Whether phi exceeds `band` all over the triangle, from phi at its corners: each corner's
  /// sphere of radius its longer edge holds the triangle, and phi is 1-Lipschitz. Compared
  /// squared, so culling takes no root.
  bool beyond(float band, float phi_a, float phi_b, float phi_c) const {
    const float ab = (b - a).squaredNorm(), bc = (c - b).squaredNorm(), ca = (a - c).squaredNorm();
    return clear_of(phi_a - band, std::max(ab, ca)) || clear_of(phi_b - band, std::max(ab, bc)) ||
           clear_of(phi_c - band, std::max(bc, ca));
  }
  /// The part of a direction that moves within the triangle's plane.
  Vec3 tangential(const Vec3& g) const {
    const Vec3 n = (b - a).cross(c - a);
    const float n2 = n.squaredNorm();
    return n2 > 0.0f ? Vec3(g - (g.dot(n) / n2) * n) : g;
  }
  static constexpr int corners = 3;
  const Vec3& corner(int k) const { return k == 0 ? a : k == 1 ? b : c; }
  Vec3& corner(int k) { return k == 0 ? a : k == 1 ? b : c; }
};

struct SegmentElement {
  Vec3 a, b;
  [[gnu::always_inline]] Vec3 project(const Vec3& q, Vec3& bary) const {
    float t = 0;
    const Vec3 p = project_on_segment(q, a, b, t);
    bary = Vec3(1 - t, t, 0);
    return p;
  }
  Vec3 centroid() const { return 0.5f * (a + b); }
  float extent() const { return (b - a).norm(); }
  /// Whether phi exceeds `band` all over the segment: at a point t of the way from a, phi is at
  /// least both phi_a - t L and phi_b - (1 - t) L, so at least their mean.
  bool beyond(float band, float phi_a, float phi_b) const {
    return clear_of(phi_a + phi_b - 2.0f * band, (b - a).squaredNorm());
  }
  /// The part of a direction that moves along the segment.
  Vec3 tangential(const Vec3& g) const {
    const Vec3 u = b - a;
    const float u2 = u.squaredNorm();
    return u2 > 0.0f ? Vec3((g.dot(u) / u2) * u) : g;
  }
  static constexpr int corners = 2;
  const Vec3& corner(int k) const { return k == 0 ? a : b; }
  Vec3& corner(int k) { return k == 0 ? a : b; }
};

Vec3 corner_weights(int k) { return Vec3::Unit(k); }

/// The point of the convex hull of two or three vectors nearest the origin.
Vec3 shortest_in_hull(std::span<const Vec3> g) {
  Vec3 unused;
  float t = 0.0f;
  return g.size() == 2 ? project_on_segment(Vec3::Zero(), g[0], g[1], t)
                       : project_on_triangle(Vec3::Zero(), g[0], g[1], g[2], unused);
}

/// Where a descent starts, as barycentric weights over the element's corners.
struct DescentStart {
  /// The element's deepest point in the search before (or kNoStart): a candidate besides the usual.
  /// Read only where the descent runs: the culled elements and the closed forms never load it.
  const Vec3* warm = nullptr;
  const Vec3* only = nullptr;  ///< the one point to start from
};

/// Projected gradient descent x <- P(x - step grad phi(x)) with a backtracking line search; phi never increases.
/// Starts from the deepest of the corners and the centroid, so it is never worse than a vertex test,
/// and of start.warm where given; or, given start.only, from that point alone.
/// corner_sample(k) is the field at corner k (the search has it from its vertex pass).
/// Flattened: everything it calls within this file inlined. GCC left Eigen's small vector
/// expressions (the line search's steps, the projections' sums) as calls, each result through the
/// stack: the bunny's search at N = 32 took 1.25 times as long.
template <class S, class E, class CornerSample>
[[gnu::noinline, DRAPE_FLATTEN]] SurfacePoint descend(const S& shape, const E& element,
                                                     const ContactSettings& settings, CornerSample&& corner_sample,
                                                     DescentStart start = {}) {
  auto at = [&](const Vec3& weights) {
    Vec3 point = Vec3::Zero();
    for (int k = 0; k < E::corners; ++k) point += weights[k] * element.corner(k);
    return SurfacePoint{point, weights, shape.sample(point), 0};
  };
  SurfacePoint best;
  bool from_last = false;  // starting where an earlier descent ended
  if (start.only) {
    best = at(*start.only);
    from_last = true;
  } else {
    best = {element.centroid(), Vec3::Constant(1.0f / E::corners), shape.sample(element.centroid()), 0};
    if constexpr (E::corners == 2) best.bary.z() = 0.0f;
    if (const Vec3* weights = start.warm ? start_at(*start.warm) : nullptr) {
      // Before the corners, so that a corner as deep as the point the last descent found does not
      // move the start away from it.
      const SurfacePoint last = at(*weights);
      from_last = last.sdf.phi <= best.sdf.phi;
      if (from_last) best = last;
    }
    for (int k = 0; k < E::corners; ++k) {
      const SdfSample s = corner_sample(k);
      if (s.phi < best.sdf.phi) {
        best = {element.corner(k), corner_weights(k), s, 0};
        from_last = false;
      }
    }
  }
  // Line search over the steps alpha, alpha/4, alpha/16, ... along -direction (alpha capped as
  // below): shorten while that lowers phi, then keep the best. Taking the first step that merely
  // decreases phi crawls along edges, since a step much longer than the distance to the medial
  // axis (alpha = 1 m on a 0.25 m sphere) lands on the far side and projects back to a point
  // barely better than the start.
  constexpr int max_tries = 20;
  // The tries run over the moves within the element from twice its extent (a longer step lands
  // outside and projects onto the boundary, as a shorter one would: alpha = 1 m against elements
  // of centimetres) down to 3e-4 of it (or the tolerance): nearer, phi changes by less than any
  // contact uses. At a minimum of the element every step fails, so this span is the cost of
  // finding that out, and each step is a quarter of the one before: seven samples for the span
  // where halving took fourteen. Against brute force over 900 cloth-sized triangles each, the
  // deepest phi found is at most 29 um too high on a box's ridges and 15 um on a cylinder's
  // (halving down to 1e-4: 9 and 5 um), under 0.4 um on the smooth solids; the bunny's search at
  // N = 32 takes about 30% less time (docs/performance.md).
  constexpr float step_ratio = 0.25f;
  const float longest_move = 2.0f * element.extent();
  const float shortest_move = std::max(settings.descent_tolerance, 3e-4f * element.extent());
  // A descent that starts where an earlier one ended (the cloth moved a fraction of a millimetre
  // since) has little way to go: its line searches begin at a short move, 1/64 of the longest
  // (about a millimetre on a cloth's triangle), then at four times the last move accepted, and
  // lengthen the step while it improves; from there, or from the longest move otherwise, they
  // shorten it as above. On the bunny that halves the line searches' samples.
  float first_move = from_last ? longest_move / 64.0f : longest_move;
  auto line_search = [&](const Vec3& direction, SurfacePoint& next, Vec3& last_tried) {
    last_tried = best.point;
    const float across = element.tangential(direction).norm();  // move within the element per unit step
    if (!(across > 0.0f)) return false;
    // Where -direction lies in the element's normal cone at the point (a corner or an edge it
    // points out of), the projection of every step is the point itself: nothing to search.
    Vec3 unused;
    const Vec3 nudged = element.project(best.point - (shortest_move / across) * direction, unused);
    if ((nudged - best.point).norm() < 1e-3f * shortest_move) return false;
    auto lowers = [&](float step) {  // whether the step lowers phi below next's; if so it is next
      Vec3 bary;
      last_tried = element.project(best.point - step * direction, bary);
      const SdfSample s = shape.sample(last_tried);
      if (!(s.phi < next.sdf.phi)) return false;
      next = {last_tried, bary, s, best.iterations + 1};
      return true;
    };
    float step = std::min(settings.descent_step, first_move / across);
    if (first_move < longest_move) {
      if (lowers(step)) {
        for (step /= step_ratio; step * across <= longest_move && step <= settings.descent_step && lowers(step);
             step /= step_ratio) {
        }
        return true;
      }
      step *= step_ratio;
    }
    bool improving = false;
    for (int k = 0; k < max_tries && step * across >= shortest_move; ++k, step *= step_ratio) {
      if (lowers(step)) improving = true;
      else if (improving) break;  // the previous, longer step was the best of the sequence
    }
    return improving;
  };
  // On a ridge of phi (inside a box, where two or three faces are equally near) the gradient flips
  // from one side to the other and plain steps zigzag across it with little progress. The steepest
  // descent direction of such a max-type function is the shortest vector in the hull of the
  // gradients on both sides (a bundle method): it is tried whenever the last step crossed a ridge,
  // and gathered from the points just across when the steps along the gradient stall.
  Vec3 previous_gradient = Vec3::Zero();
  for (int it = 0; it < settings.descent_iterations; ++it) {
    SurfacePoint next = best;
    Vec3 last_tried;
    const Vec3 gradient = element.tangential(best.sdf.grad);
    bool improved = line_search(best.sdf.grad, next, last_tried);
    std::array<Vec3, 3> bundle{gradient};
    std::size_t size = 1;
    if (previous_gradient.dot(gradient) < 0.9f * previous_gradient.norm() * gradient.norm()) {
      bundle[size++] = previous_gradient;
      const Vec3 d = shortest_in_hull(std::span<const Vec3>(bundle.data(), size));
      if (d.squaredNorm() > 1e-12f) improved |= line_search(d.normalized(), next, last_tried);
    }
    auto stalled = [&] { return !improved || (next.point - best.point).norm() < settings.descent_tolerance; };
    for (; stalled() && size < bundle.size(); ++size) {
      // A line search that tried nothing left last_tried at the point, whose field is known.
      bundle[size] = element.tangential(last_tried == best.point ? best.sdf.grad : shape.sample(last_tried).grad);
      // The gradient just across much the same as the last one: no ridge there, nothing new to try
      // (the common case at a minimum, where this would only repeat the search that failed).
      const Vec3& before = bundle[size - 1];
      if (bundle[size].dot(before) >= 0.9f * bundle[size].norm() * before.norm()) break;
      const Vec3 d = shortest_in_hull(std::span<const Vec3>(bundle.data(), size + 1));
      if (d.squaredNorm() < 1e-12f) break;
      improved |= line_search(d.normalized(), next, last_tried);
    }
    if (!improved) break;  // a minimum of the element
    const float moved = (next.point - best.point).norm();
    if (from_last) first_move = std::min(longest_move, 4.0f * moved);
    previous_gradient = gradient;
    best = next;
    if (moved < settings.descent_tolerance) break;
  }
  return best;
}

template <class S>
constexpr bool has_closed_form = std::is_same_v<S, TypedShape<Plane>> || std::is_same_v<S, TypedShape<Sphere>> ||
                                 std::is_same_v<S, TypedShape<Capsule>>;

/// Whether deepest() may descend on an element of solid S: everywhere but where a closed form takes
/// every element (a box descends only on the elements beyond one face's region).
template <class S>
bool may_descend(const ContactSettings& settings) {
  return !(settings.closed_form && has_closed_form<S>);
}

/// Parameters s, t of the closest points p0 + s (p1 - p0) and q0 + t (q1 - q0) of two segments
/// (Ericson, Real-Time Collision Detection, 5.1.9), either of which may be a point.
[[gnu::always_inline]] inline void closest_on_segments(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1,
                                                       float& s, float& t) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const float a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  s = t = 0.0f;
  if (!(a > 0.0f)) {
    if (e > 0.0f) t = std::clamp(f / e, 0.0f, 1.0f);
    return;
  }
  const float c = d1.dot(r);
  if (!(e > 0.0f)) {
    s = std::clamp(-c / a, 0.0f, 1.0f);
    return;
  }
  const float b = d1.dot(d2), denom = a * e - b * b;
  s = denom > 0.0f ? std::clamp((b * f - c * e) / denom, 0.0f, 1.0f) : 0.0f;  // parallel: any s
  t = (b * s + f) / e;
  if (t < 0.0f) {
    t = 0.0f;
    s = std::clamp(-c / a, 0.0f, 1.0f);
  } else if (t > 1.0f) {
    t = 1.0f;
    s = std::clamp((b - c) / a, 0.0f, 1.0f);
  }
}

/// The point of an element nearest the segment ab, with its barycentric weights. Of a segment
/// and a triangle, the nearest points are where they cross, or include an end of the segment
/// (its point nearest the triangle) or a point of a side of the triangle (nearest the segment).
template <class E>
Vec3 nearest_to_segment(const E& element, const Vec3& a, const Vec3& b, Vec3& bary) {
  if constexpr (E::corners == 2) {
    float s = 0.0f, t = 0.0f;
    closest_on_segments(element.a, element.b, a, b, s, t);
    bary = Vec3(1 - s, s, 0);
    return element.a + s * (element.b - element.a);
  } else {
    float best = std::numeric_limits<float>::infinity();
    Vec3 nearest = element.a;
    auto consider = [&](const Vec3& p, const Vec3& w) {
      float t = 0.0f;
      const float d2 = (project_on_segment(p, a, b, t) - p).squaredNorm();
      if (d2 < best) best = d2, nearest = p, bary = w;
    };
    Vec3 w;
    for (const Vec3* end : {&a, &b}) {
      const Vec3 p = element.project(*end, w);
      consider(p, w);
    }
    for (int k = 0; k < 3; ++k) {
      const int next = (k + 1) % 3;
      float s = 0.0f, t = 0.0f;
      closest_on_segments(element.corner(k), element.corner(next), a, b, s, t);
      w = Vec3::Zero();
      w[k] = 1 - s;
      w[next] = s;
      consider(element.corner(k) + s * (element.corner(next) - element.corner(k)), w);
    }
    const Vec3 n = (element.b - element.a).cross(element.c - element.a);
    const float da = n.dot(a - element.a), db = n.dot(b - element.a);
    if ((da <= 0.0f) != (db <= 0.0f)) {  // the segment crosses the triangle's plane
      const Vec3 p = element.project(a + (da / (da - db)) * (b - a), w);
      consider(p, w);
    }
    return nearest;
  }
}

/// The field at each corner of `element`, sampled.
template <class S, class E>
auto sampled_corners(const S& shape, const E& element) {
  return [&](int k) { return shape.sample(element.corner(k)); };
}

/// The element's lowest corner, by the corners' samples: the deepest point where the field is linear.
template <class E, class CornerSample>
SurfacePoint lowest_corner(const E& element, CornerSample&& corner_sample) {
  SurfacePoint best{element.a, corner_weights(0), corner_sample(0), 0};
  for (int k = 1; k < E::corners; ++k) {
    const SdfSample s = corner_sample(k);
    if (s.phi < best.sdf.phi) best = {element.corner(k), corner_weights(k), s, 0};
  }
  return best;
}

/// Boxes (and rounded ones) have a closed form over the elements that lie within one face's
/// region of the field, or outside beside one edge (box_closed_form); cylinders over the elements
/// within a cap's region (cap_closed_form).
template <class S>
constexpr bool has_partial_closed_form = std::is_same_v<S, TypedShape<Box>> ||
                                         std::is_same_v<S, TypedShape<RoundedBox>> ||
                                         std::is_same_v<S, TypedShape<Cylinder>>;

/// The deepest point of an element against a box (a rounded box: its inner box, whose field
/// it offsets by the radius), where the field has a closed form over the whole element; nothing
/// where it has not (the descent decides). In local coordinates q, half extents h:
/// - Of face (i, s) the field is s q_i - h_i over the region s q_i >= 0, |q_j| <= min(h_j, h_j -
///   h_i + s q_i) (j != i), inside the box and outside alike. The region is convex, so an element
///   whose corners all lie in it lies in it too, and the deepest point is the lowest corner.
/// - Outside the box, beside the edge of faces (i, s_i) and (j, s_j), the field is the distance,
///   in the plane of (u, w) = (s_i q_i - h_i, s_j q_j - h_j), to the quadrant u, w <= 0. Over an
///   element whose corners lie there (no coordinate beyond the box but those two, on those sides)
///   and which does not reach into the quadrant, that distance is least at a corner or at the
///   point nearest the quadrant's apex: of two disjoint convex sets in a plane, the nearest
///   points include a vertex of one of them.
/// These are where a cloth resting on a box lies: on a table most faces are in the top's region
/// (the descent found the same corner after a line search), and those over its edges are tips,
/// where the descent took 7-12 iterations along the edge.
template <class S, class E, class CornerSample>
std::optional<SurfacePoint> box_closed_form(const S& shape, const E& element, CornerSample&& corner_sample) {
  Vec3 h = shape.geometry.half_extents;
  if constexpr (std::is_same_v<S, TypedShape<RoundedBox>>) {
    h -= Vec3::Constant(std::min(shape.geometry.radius, h.minCoeff()));
  }
  constexpr int K = E::corners;
  std::array<Vec3, K> q;
  for (int k = 0; k < K; ++k) q[static_cast<std::size_t>(k)] = shape.to_local(element.corner(k));
  Eigen::Index i = 0;
  (q[0].cwiseAbs() - h).maxCoeff(&i);  // the face nearest the first corner (or that it lies beyond)
  const float s_i = q[0][i] < 0.0f ? -1.0f : 1.0f;
  const bool in_face_region = std::all_of(q.begin(), q.end(), [&](const Vec3& c) {
    if (s_i * c[i] < 0.0f) return false;  // across the middle, where the opposite face is nearer
    const float beyond_face = s_i * c[i] - h[i];
    for (Eigen::Index j = 0; j < 3; ++j) {
      const float beyond_side = std::abs(c[j]) - h[j];
      if (j != i && (beyond_side > 0.0f || beyond_side > beyond_face)) return false;
    }
    return true;
  });
  if (in_face_region) return lowest_corner(element, corner_sample);

  // Beside an edge: the coordinates beyond the box, over all corners, are two, each on one side.
  std::array<float, 3> side{0.0f, 0.0f, 0.0f};  // per axis: the side some corner lies beyond, or 0
  for (const Vec3& c : q) {
    bool outside = false;
    for (Eigen::Index m = 0; m < 3; ++m) {
      if (!(std::abs(c[m]) > h[m])) continue;
      const float sign = c[m] < 0.0f ? -1.0f : 1.0f;
      if (side[static_cast<std::size_t>(m)] == -sign) return std::nullopt;  // beyond both faces of an axis
      side[static_cast<std::size_t>(m)] = sign;
      outside = true;
    }
    if (!outside) return std::nullopt;  // a corner inside the box
  }
  std::array<Eigen::Index, 2> axes{};
  std::size_t count = 0;
  for (Eigen::Index m = 0; m < 3; ++m) {
    if (side[static_cast<std::size_t>(m)] == 0.0f) continue;
    if (count == 2) return std::nullopt;  // beyond three faces: beside a corner of the box
    axes[count++] = m;
  }
  if (count != 2) return std::nullopt;
  const auto [a, b] = axes;
  const float s_a = side[static_cast<std::size_t>(a)], s_b = side[static_cast<std::size_t>(b)];
  std::array<Vec3, K> flat;  // the corners in the (u, w) plane
  for (std::size_t k = 0; k < q.size(); ++k) flat[k] = Vec3(s_a * q[k][a] - h[a], s_b * q[k][b] - h[b], 0.0f);
  // Reaching into the quadrant: a side of the element crosses one of its two boundary rays (the
  // apex inside the element is caught below, its nearest point then being the apex itself).
  for (int k = 0; k < K; ++k) {
    const Vec3& p = flat[static_cast<std::size_t>(k)];
    const Vec3& r = flat[static_cast<std::size_t>((k + 1) % K)];
    for (int axis = 0; axis < 2; ++axis) {
      const int other = 1 - axis;
      if ((p[axis] > 0.0f) == (r[axis] > 0.0f)) continue;
      const float t = p[axis] / (p[axis] - r[axis]);
      if (p[other] + t * (r[other] - p[other]) <= 0.0f) return std::nullopt;
    }
    if constexpr (K == 2) break;  // a segment has one side
  }
  E in_plane = element;
  for (int k = 0; k < K; ++k) in_plane.corner(k) = flat[static_cast<std::size_t>(k)];
  Vec3 bary;
  const Vec3 nearest = in_plane.project(Vec3::Zero(), bary);
  if (nearest.x() <= 0.0f && nearest.y() <= 0.0f) return std::nullopt;  // the apex within the element
  const SurfacePoint corner = lowest_corner(element, corner_sample);
  Vec3 point = Vec3::Zero();
  for (int k = 0; k < K; ++k) point += bary[k] * element.corner(k);
  const SdfSample at = shape.sample(point);
  if (!(at.phi < corner.sdf.phi)) return corner;
  return SurfacePoint{point, bary, at, 0};
}

/// The deepest point of an element against a cylinder where its corners all lie in one cap's
/// region, nothing elsewhere. With local y its axis, radius R, half height h, dr = hypot(x, z) -
/// R: of the cap on side s the field is s y - h over s y >= 0, dr <= 0, s y - h >= dr, inside the
/// cylinder and over the cap alike. The region is convex (dr - s y is a convex function), so
/// the deepest point is the lowest corner: a cloth lying on a round table or a turntable.
template <class E, class CornerSample>
std::optional<SurfacePoint> cap_closed_form(const TypedShape<Cylinder>& shape, const E& element,
                                            CornerSample&& corner_sample) {
  float s = 1.0f;  // the side of the first corner
  for (int k = 0; k < E::corners; ++k) {
    const Vec3 q = shape.to_local(element.corner(k));
    if (k == 0 && q.y() < 0.0f) s = -1.0f;
    const float dr = std::hypot(q.x(), q.z()) - shape.geometry.radius, beyond_cap = s * q.y() - shape.geometry.half_height;
    if (s * q.y() < 0.0f || dr > 0.0f || beyond_cap < dr) return std::nullopt;
  }
  return lowest_corner(element, corner_sample);
}

/// Deepest point in closed form: a plane is linear, so its minimum over an element is at the lowest
/// corner (by the corners' samples, corner_sample(k)); a sphere's phi grows with the distance to
/// its centre, so it is the closest point to it; a capsule's with the distance to its axis, so it
/// is the point nearest the axis.
template <class S, class E, class CornerSample>
[[gnu::always_inline]] inline SurfacePoint closed_form(const S& shape, const E& element, CornerSample&& corner_sample) {
  if constexpr (std::is_same_v<S, TypedShape<Plane>>) {
    return lowest_corner(element, corner_sample);
  } else if constexpr (std::is_same_v<S, TypedShape<Capsule>>) {
    const Vec3 half_axis = (shape.transform.scale * shape.geometry.half_length) * shape.axes[1];
    Vec3 bary;
    const Vec3 p = nearest_to_segment(element, shape.transform.translation - half_axis,
                                      shape.transform.translation + half_axis, bary);
    return {p, bary, shape.sample(p), 0};
  } else {
    Vec3 bary;
    const Vec3 p = element.project(shape.transform.translation, bary);
    return {p, bary, shape.sample(p), 0};
  }
}

/// The deepest point of an element, and whether the descent found it (rather than a closed form).
struct Deepest {
  SurfacePoint point;
  bool descended = false;
};

/// Where the descent runs, it starts from `start`, as descend().
template <class S, class E, class CornerSample>
Deepest deepest(const S& shape, const E& element, const ContactSettings& settings, CornerSample&& corner_sample,
                DescentStart start = {}) {
  if constexpr (has_closed_form<S>) {
    if (settings.closed_form) return {closed_form(shape, element, corner_sample)};
  }
  if constexpr (has_partial_closed_form<S>) {
    if (settings.closed_form) {
      std::optional<SurfacePoint> p;
      if constexpr (std::is_same_v<S, TypedShape<Cylinder>>) p = cap_closed_form(shape, element, corner_sample);
      else p = box_closed_form(shape, element, corner_sample);
      if (p) return {*p};
    }
  }
  return {descend(shape, element, settings, corner_sample, start), true};
}

/// What the search did with one element: returned by value, so a chunk's counters stay in
/// registers (counted through a reference, they were a store and a load per element).
struct ElementResult {
  SlotState state;
  bool in_contact = false;
  int iterations = 0;
  bool descended = false;
};

/// An element whose deepest point lies `depth` = thickness - phi there into the contact band: in
/// contact where depth > 0, its contact (contact_at(depth)) then written to `out`. Forced inline
/// (both): with the boxes' closed forms in the face loop GCC called them, the table's search 1.1
/// times as long.
template <class ContactAt>
[[gnu::always_inline]] inline ElementResult settle(float depth, int iterations, ContactAt&& contact_at, Contact& out) {
  if (depth <= 0.0f) return {SlotState::Searched, false, iterations};
  out = contact_at(depth);
  return {SlotState::Found, true, iterations};
}

/// settle for the deepest point p of an element whose corners have inverse masses inv_mass.
template <std::size_t K>
[[gnu::always_inline]] inline ElementResult settle(const SurfacePoint& p, float thickness,
                                                   const std::array<float, K>& inv_mass, Contact& out) {
  return settle(thickness - p.sdf.phi, p.iterations, [&](float depth) {
    return Contact{corner_pushes(depth, p.bary, inv_mass), p.sdf.grad, depth, p.point};
  }, out);
}

/// Searches one element (unless `culled`: its bounding spheres are beyond the contact band); when
/// it is found, its contact is written to `out`. Its descent starts also from `warm` (as
/// DescentStart::warm), and where one ran, where it ended is written to `ends` (if given).
template <class S, class E, class CornerSample, std::size_t K>
ElementResult search_element(const S& shape, const E& element, bool culled, const ContactSettings& settings,
                             CornerSample&& corner_sample, const std::array<float, K>& inv_mass, Contact& out,
                             const Vec3* warm, Vec3* ends) {
  if (culled) return {SlotState::Culled};
  const Deepest d = deepest(shape, element, settings, corner_sample, {.warm = warm});
  if (d.descended && ends) *ends = d.point.bary;
  ElementResult r = settle(d.point, settings.thickness, inv_mass, out);
  r.descended = d.descended;
  return r;
}

/// The inverse masses of an element's corners.
template <std::size_t K>
std::array<float, K> corner_masses(std::span<const float> inv_mass, const std::array<Index, K>& corners) {
  std::array<float, K> m;
  for (std::size_t k = 0; k < K; ++k) m[k] = inv_mass[corners[k]];
  return m;
}

struct AtomicStats {
  std::atomic<std::size_t> culled{0}, searched{0}, in_contact{0}, iterations{0}, descended{0};
};

/// Runs per_element(e) -> ElementResult over [0, count) in parallel chunks of at least `grain`,
/// counting once per chunk.
template <class F>
void parallel_elements(std::size_t count, std::size_t grain, F&& per_element, AtomicStats& totals) {
  parallel_chunks(0, count, grain, [&](const ChunkRange& range) {
    std::size_t culled = 0, in_contact = 0, iterations = 0, descended = 0;
    for (std::size_t e = range.begin(); e != range.end(); ++e) {
      const ElementResult r = per_element(e);
      culled += r.state == SlotState::Culled;
      in_contact += r.in_contact;
      iterations += static_cast<std::size_t>(r.iterations);
      descended += r.descended;
    }
    totals.culled += culled;
    totals.searched += range.size() - culled;
    totals.in_contact += in_contact;
    totals.iterations += iterations;
    totals.descended += descended;
  });
}

/// phi and grad phi at every vertex: four at a time on a sphere (bit for bit shape.sample).
template <class S>
void sample_vertices(const S& shape, std::span<const Vec3> x, std::span<float> phi, std::span<Vec3> grad,
                     std::span<float> clearance, bool first_solid) {
  parallel_chunks(0, x.size(), 512, [&](const ChunkRange& range) {
    for_each_sample(shape, x, range.begin(), range.end(), [&](std::size_t i, const SdfSample& sdf) {
      phi[i] = sdf.phi;
      grad[i] = sdf.grad;
      clearance[i] = first_solid ? sdf.phi : std::min(clearance[i], sdf.phi);
    });
  });
}

/// corner_pushes of four elements at once, lane by lane its operations in its order.
template <std::size_t K>
lanes::V3 corner_pushes(lanes::F4 depth, const lanes::V3& w, const std::array<lanes::F4, K>& inv_mass) {
  using namespace lanes;
  const F4 weights[3] = {w.x, w.y, w.z}, zero = splat(0.0f);
  F4 denom = zero;
  for (std::size_t j = 0; j < K; ++j) denom += weights[j] * weights[j] * inv_mass[j];
  F4 push[3] = {splat(kNoPush), splat(kNoPush), splat(kNoPush)};
  for (std::size_t k = 0; k < K; ++k) {
    const F4 own = weights[k] * inv_mass[k];
    push[k] = select(~((denom <= zero) | (own <= zero)), depth * own / denom, push[k]);
  }
  return {push[0], push[1], push[2]};
}

/// The sphere's closed form over faces or edges (K corners): each element culled as
/// search_element culls it, then the deepest points of those left four at a time (SphereLanes),
/// and their pushes. beyond(e) is the culling test of element e, touch(element) marks a found
/// element's corners.
template <std::size_t K, class Beyond, class Touch>
void search_on_sphere(const SphereLanes& sphere, std::span<const std::array<Index, K>> elements,
                      std::span<const Vec3> x, std::span<const float> inv_mass, float thickness, Beyond&& beyond,
                      Touch&& touch, SlotState* state, Contact* contacts, AtomicStats& totals) {
  parallel_chunks(0, elements.size(), 512, [&](const ChunkRange& range) {
    std::size_t culled = 0, in_contact = 0;
    std::array<Index, 256> left;  // the elements culling leaves, a block of the chunk at a time
    for (std::size_t begin = range.begin(); begin < range.end(); begin += left.size()) {
      const std::size_t end = std::min(range.end(), begin + left.size());
      std::size_t n = 0;
      for (std::size_t e = begin; e != end; ++e) {  // no branch: the culled ones are overwritten
        const bool is_culled = beyond(e);
        state[e] = SlotState::Culled;
        left[n] = static_cast<Index>(e);
        n += !is_culled;
        culled += is_culled;
      }
      for (std::size_t first = 0; first < n; first += 4) {
        Index element[4];  // a short last group repeats its last element in the spare lanes
        for (std::size_t j = 0; j < 4; ++j) element[j] = left[std::min(first + j, n - 1)];
        std::array<lanes::V3, K> corners;
        std::array<lanes::F4, K> masses;
        for (std::size_t k = 0; k < K; ++k) {
          const Index corner[4] = {elements[element[0]][k], elements[element[1]][k], elements[element[2]][k],
                                   elements[element[3]][k]};
          corners[k] = lanes::V3::gather(x.data(), corner);
          masses[k] = lanes::F4{inv_mass[corner[0]], inv_mass[corner[1]], inv_mass[corner[2]], inv_mass[corner[3]]};
        }
        SphereLanes::Deepest deepest;
        if constexpr (K == 3) deepest = sphere.deepest(corners[0], corners[1], corners[2]);
        else deepest = sphere.deepest(corners[0], corners[1]);
        const lanes::F4 depth = lanes::splat(thickness) - deepest.field.phi;  // settle's, lane by lane
        const lanes::V3 push = corner_pushes(depth, deepest.bary, masses);
        for (std::size_t j = 0; j < std::min<std::size_t>(4, n - first); ++j) {
          const int lane = static_cast<int>(j);
          const ElementResult r = settle(depth[lane], 0, [&](float d) {
            return Contact{push.lane(lane), deepest.field.grad.lane(lane), d, deepest.point.lane(lane)};
          }, contacts[element[j]]);
          state[element[j]] = r.state;
          if (r.state == SlotState::Found) touch(elements[element[j]]);
          in_contact += r.in_contact;
        }
      }
    }
    totals.culled += culled;
    totals.searched += range.size() - culled;
    totals.in_contact += in_contact;
  });
}

}  // namespace

SurfacePoint deepest_point_on_triangle(const Shape& shape, const Vec3& a, const Vec3& b, const Vec3& c,
                                       const ContactSettings& settings) {
  return shape.visit([&](const auto& typed) {
    const TriangleElement element{a, b, c};
    return deepest(typed, element, settings, sampled_corners(typed, element)).point;
  });
}

SurfacePoint deepest_point_on_segment(const Shape& shape, const Vec3& a, const Vec3& b,
                                      const ContactSettings& settings) {
  return shape.visit([&](const auto& typed) {
    const SegmentElement element{a, b};
    return deepest(typed, element, settings, sampled_corners(typed, element)).point;
  });
}

SurfacePoint descend_on_triangle(const Shape& shape, const Vec3& a, const Vec3& b, const Vec3& c,
                                 const ContactSettings& settings) {
  return shape.visit([&](const auto& typed) {
    const TriangleElement element{a, b, c};
    return descend(typed, element, settings, sampled_corners(typed, element));
  });
}

SurfacePoint deepest_point_on_triangle_from(const Shape& shape, const Vec3& a, const Vec3& b, const Vec3& c,
                                            const Vec3& start, const ContactSettings& settings) {
  return shape.visit([&](const auto& typed) {
    const TriangleElement element{a, b, c};
    return deepest(typed, element, settings, sampled_corners(typed, element), {.only = &start}).point;
  });
}

void find_contacts(const ClothTopology& topology, std::span<const Vec3> x, std::span<const float> inv_mass,
                   const std::vector<Solid>& solids, const ContactSettings& settings, ContactSet& out,
                   SearchStats& stats, const DescentStarts* warm) {
  const std::size_t nf = settings.faces ? topology.triangles.size() : 0;
  const std::size_t ne = settings.edges ? topology.edges.size() : 0;
  const std::size_t nv = settings.vertices ? topology.vertex_count : 0;
  const std::size_t ns = solids.size();
  out.solid_count = ns;
  out.faces.resize(nf * ns);
  out.edges.resize(ne * ns);
  out.vertices.resize(nv * ns);
  out.tips.resize(settings.tip_depth > 0.0f ? nf * ns : 0);
  std::fill(out.tips.state.begin(), out.tips.state.end(), SlotState::Culled);
  // The starts are kept only where a descent may run and take them: on a sphere (or a plane, or a
  // capsule) alone they would be megabytes of kNoStart in memory and in every checkpoint.
  const bool keeps_starts = settings.warm_start && std::any_of(solids.begin(), solids.end(), [&](const Solid& solid) {
    return solid.shape.visit([&](const auto& shape) { return may_descend<std::decay_t<decltype(shape)>>(settings); });
  });
  out.starts.faces.resize(keeps_starts ? nf * ns : 0, kNoStart);
  out.starts.edges.resize(keeps_starts ? ne * ns : 0, kNoStart);
  const bool warm_faces = settings.warm_start && warm && warm->faces.size() == nf * ns;
  const bool warm_edges = settings.warm_start && warm && warm->edges.size() == ne * ns;

  out.vertex_phi.resize(topology.vertex_count);
  out.vertex_grad.resize(topology.vertex_count);
  out.clearance.resize(topology.vertex_count);
  if (ns == 0) std::fill(out.clearance.begin(), out.clearance.end(), std::numeric_limits<float>::infinity());
  out.touched.assign(topology.vertex_count, 0);
  // Corners of neighbouring elements are marked by several threads: all store the same 1.
  auto touch = [&](auto&&... corners) {
    (std::atomic_ref<std::uint8_t>(out.touched[corners]).store(1, std::memory_order_relaxed), ...);
  };
  const std::span<float> phi(out.vertex_phi);
  const std::span<Vec3> grad(out.vertex_grad);
  AtomicStats totals;
  for (std::size_t s = 0; s < ns; ++s) {
    // One dispatch per solid: the loops below are compiled for the concrete primitive type.
    solids[s].shape.visit([&](const auto& shape) {
      using S = std::decay_t<decltype(shape)>;
      // Every vertex is sampled once: its own contact, the bound that culls the elements around it,
      // and the corners' field where the elements are searched by descent.
      sample_vertices(shape, x, phi, grad, out.clearance, s == 0);
      SlotState* vertex_state = out.vertices.state.data() + s * nv;
      Contact* vertices = out.vertices.contacts.data() + s * nv;
      parallel_elements(nv, 512, [&](std::size_t i) -> ElementResult {
        const float depth = settings.thickness - phi[i];
        const bool found = depth > -settings.vertex_margin;
        vertex_state[i] = found ? SlotState::Found : SlotState::Searched;
        if (found)
          vertices[i] = {corner_pushes(depth, Vec3::UnitX(), std::array<float, 1>{inv_mass[i]}), grad[i], depth, x[i]};
        if (depth > 0.0f) touch(i);
        return {vertex_state[i], depth > 0.0f};
      }, totals);
      // The field at an element's corner k, from the vertex pass.
      auto corner_of = [&](const auto& corners) {
        return [&](int k) { return SdfSample{phi[corners[k]], grad[corners[k]]}; };
      };
      SlotState* face_state = out.faces.state.data() + s * nf;
      Contact* faces = out.faces.contacts.data() + s * nf;
      SlotState* edge_state = out.edges.state.data() + s * ne;
      Contact* edges = out.edges.contacts.data() + s * ne;
      auto face_of = [&](const Triangle& t) { return TriangleElement{x[t[0]], x[t[1]], x[t[2]]}; };
      auto edge_of = [&](const Edge& e) { return SegmentElement{x[e[0]], x[e[1]]}; };
      auto face_beyond_band = [&](std::size_t f, float band) {
        const Triangle& t = topology.triangles[f];
        return face_of(t).beyond(band, phi[t[0]], phi[t[1]], phi[t[2]]);
      };
      auto face_beyond = [&](std::size_t f) { return face_beyond_band(f, settings.thickness); };
      const bool by_descent = may_descend<S>(settings);
      // An edge is part of each of its triangles, so it lies no deeper than the shallowest: where
      // the deepest points are exact (a closed form), an edge whose triangle is not in contact is
      // not either, and is culled without a search. A descent finds a local minimum only, so
      // there the edge is searched as its bounding spheres decide.
      const bool faces_bound_edges = nf > 0 && !by_descent;
      auto edge_beyond = [&](std::size_t e) {
        const Edge& ed = topology.edges[e];
        if (faces_bound_edges) {
          const auto& [first, second] = topology.edge_faces[e];
          if (face_state[first] != SlotState::Found ||
              (second != ClothTopology::kNoFace && face_state[second] != SlotState::Found))
            return true;
        }
        return edge_of(ed).beyond(settings.thickness, phi[ed[0]], phi[ed[1]]);
      };
      auto touch_face = [&](const Triangle& t) { touch(t[0], t[1], t[2]); };
      auto touch_edge = [&](const Edge& e) { touch(e[0], e[1]); };
      if constexpr (std::is_same_v<S, TypedShape<Sphere>>) {
        if (settings.closed_form) {
          const SphereLanes sphere{shape};
          search_on_sphere(sphere, std::span(topology.triangles).first(nf), x, inv_mass, settings.thickness,
                           face_beyond, touch_face, face_state, faces, totals);
          search_on_sphere(sphere, std::span(topology.edges).first(ne), x, inv_mass, settings.thickness,
                           edge_beyond, touch_edge, edge_state, edges, totals);
          return;
        }
      }
      // Elements searched by descent take a microsecond or so each, unevenly (those near the
      // solid): shorter chunks, so that the threads finish together on a small cloth too.
      const std::size_t grain = by_descent ? 64 : 512;
      // With tips, the faces are searched out to the tip band, and listed in contact within the
      // thickness as without. Every solid lists them but where the plane's and the sphere's closed
      // forms run: a plane has no part sharper than the triangles, and the sphere's four-lane
      // search lists none (docs/contact.md). A capsule's closed form is exact, but a capsule
      // thinner than the triangles (a rod, a limb under a coarse garment) pokes between a face's
      // corners as a mesh's ear does.
      constexpr bool plane_or_sphere = std::is_same_v<S, TypedShape<Plane>> || std::is_same_v<S, TypedShape<Sphere>>;
      const bool with_tips = settings.tip_depth > 0.0f && !(settings.closed_form && plane_or_sphere);
      const float face_band = with_tips ? settings.tip_band() : settings.thickness;
      SlotState* tip_state = out.tips.state.data() + s * nf;
      Contact* tips = out.tips.contacts.data() + s * nf;
      Vec3* face_ends = keeps_starts ? out.starts.faces.data() + s * nf : nullptr;
      Vec3* edge_ends = keeps_starts ? out.starts.edges.data() + s * ne : nullptr;
      const Vec3* face_starts = warm_faces ? warm->faces.data() + s * nf : nullptr;
      const Vec3* edge_starts = warm_edges ? warm->edges.data() + s * ne : nullptr;
      parallel_elements(nf, grain, [&](std::size_t f) {
        const Triangle& t = topology.triangles[f];
        if (face_beyond_band(f, face_band)) {
          face_state[f] = SlotState::Culled;
          return ElementResult{SlotState::Culled};
        }
        const auto [point, descended] =
            deepest(shape, face_of(t), settings, corner_of(t), {.warm = face_starts ? face_starts + f : nullptr});
        if (descended && face_ends) face_ends[f] = point.bary;
        ElementResult r = settle(point, settings.thickness, corner_masses(inv_mass, t), faces[f]);
        r.descended = descended;
        face_state[f] = r.state;
        if (r.state == SlotState::Found) touch_face(t);
        if (with_tips) {
          const Vec3& w = point.bary;
          const float interpolated = w[0] * phi[t[0]] + w[1] * phi[t[1]] + w[2] * phi[t[2]];
          if (point.sdf.phi < face_band && point.sdf.phi + settings.tip_depth < interpolated) {
            tip_state[f] = SlotState::Found;
            tips[f] = Contact{Vec3::Constant(kNoPush), point.sdf.grad, settings.thickness - point.sdf.phi, point.point};
          }
        }
        return r;
      }, totals);
      parallel_elements(ne, grain, [&](std::size_t e) {
        const Edge& ed = topology.edges[e];
        const ElementResult r =
            search_element(shape, edge_of(ed), edge_beyond(e), settings, corner_of(ed), corner_masses(inv_mass, ed),
                           edges[e], edge_starts ? edge_starts + e : nullptr, edge_ends ? edge_ends + e : nullptr);
        edge_state[e] = r.state;
        if (r.state == SlotState::Found) touch_edge(ed);
        return r;
      }, totals);
    });
  }
  out.tip_slots.clear();  // keeps its capacity
  for (std::size_t slot = 0; slot < out.tips.size(); ++slot) {
    if (!out.tips.found(slot)) continue;
    out.tip_slots.push_back(slot);
    const float phi_tip = settings.thickness - out.tips.contacts[slot].depth;
    for (const Index corner : topology.triangles[slot % nf]) out.clearance[corner] = std::min(out.clearance[corner], phi_tip);
  }
  stats.elements = (nf + ne + nv) * ns;
  stats.culled = totals.culled;
  stats.searched = totals.searched;
  stats.in_contact = totals.in_contact;
  stats.descent_iterations = totals.iterations;
  stats.descended = totals.descended;
  stats.tips = out.tip_slots.size();
}

}  // namespace drape
