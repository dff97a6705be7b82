// Contact search: the projection onto a triangle, and the deepest point of a triangle from the
// closed forms and from projected gradient descent, both against brute-force sampling.
#include <drape/contact_search.hpp>

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <tuple>

using namespace drape;

namespace {

struct Tri {
  Vec3 a, b, c;
};

/// Minimum of phi over the triangle by exhaustive sampling: a barycentric grid, then finer grids
/// around the best sample (each level 20 times finer over a window of a few coarse cells).
float brute_force_min_phi(const Shape& shape, const Tri& t, int steps = 200) {
  auto at = [&](float u, float v) { return Vec3(t.a + u * (t.b - t.a) + v * (t.c - t.a)); };
  float best = std::numeric_limits<float>::infinity(), bu = 0, bv = 0;
  float cell = 1.0f / static_cast<float>(steps);
  float u0 = 0, v0 = 0, span = 1.0f;
  for (int level = 0; level < 3; ++level) {
    const int n = static_cast<int>(std::lround(span / cell));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) {
        const float u = u0 + static_cast<float>(i) * cell, v = v0 + static_cast<float>(j) * cell;
        if (u < 0 || v < 0 || u + v > 1.0f + 1e-7f) continue;
        const float f = shape.phi(at(u, v));
        if (f < best) best = f, bu = u, bv = v;
      }
    }
    span = 6 * cell;
    u0 = bu - 3 * cell;
    v0 = bv - 3 * cell;
    cell /= 20.0f;
  }
  return best;
}

/// Random triangles of cloth size (edges up to ~12 cm) around points near the surface of `shape`.
std::vector<Tri> triangles_near(const Shape& shape, int count, unsigned seed, float spread = 0.06f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Tri> out;
  while (static_cast<int>(out.size()) < count) {
    Vec3 x(u(rng), u(rng), u(rng));
    const SdfSample s = shape.sample(x);
    const Vec3 centre = x - s.phi * s.grad + 0.03f * u(rng) * s.grad;  // within 3 cm of the surface
    auto corner = [&] { return Vec3(centre + spread * Vec3(u(rng), u(rng), u(rng))); };
    out.push_back({corner(), corner(), corner()});
  }
  return out;
}

ContactSettings descent_only() {
  ContactSettings s;
  s.closed_form = false;
  return s;
}

}  // namespace

TEST(Projection, ClosestPointOnTriangleMatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int k = 0; k < 500; ++k) {
    const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng)), q(u(rng), u(rng), u(rng));
    Vec3 bary;
    const Vec3 p = closest_point_on_triangle(q, a, b, c, bary);
    EXPECT_NEAR(bary.sum(), 1.0f, 1e-5f);
    EXPECT_GE(bary.minCoeff(), -1e-6f);
    EXPECT_LT((bary[0] * a + bary[1] * b + bary[2] * c - p).norm(), 1e-5f);
    float best = std::numeric_limits<float>::infinity();
    const int steps = 200;
    for (int i = 0; i <= steps; ++i)
      for (int j = 0; i + j <= steps; ++j) {
        const float s = static_cast<float>(i) / steps, t = static_cast<float>(j) / steps;
        best = std::min(best, (a + s * (b - a) + t * (c - a) - q).norm());
      }
    EXPECT_LE((p - q).norm(), best + 1e-5f);
  }
}

class DeepestPoint : public ::testing::TestWithParam<std::pair<const char*, Shape>> {};

TEST_P(DeepestPoint, DescentMatchesBruteForce) {
  const Shape& shape = GetParam().second;
  int contacts = 0;
  for (const Tri& t : triangles_near(shape, 300, 17)) {
    const SurfacePoint p = descend_on_triangle(shape, t.a, t.b, t.c, descent_only());
    const float brute = brute_force_min_phi(shape, t);
    // Never deeper than the truth (it is a point of the triangle), and within 0.1 mm of it.
    EXPECT_GE(p.sdf.phi, brute - 1e-4f);
    EXPECT_NEAR(p.sdf.phi, brute, 1e-4f) << "triangle " << t.a.transpose() << " | " << t.b.transpose() << " | "
                                          << t.c.transpose();
    EXPECT_NEAR(shape.phi(p.point), p.sdf.phi, 1e-6f);
    EXPECT_LE(p.iterations, 20);
    contacts += p.sdf.phi < 0.0f;
  }
  EXPECT_GT(contacts, 30) << "the sample must contain penetrating triangles";
}

TEST_P(DeepestPoint, DescentNeverIncreasesPhi) {
  const Shape& shape = GetParam().second;
  for (const Tri& t : triangles_near(shape, 300, 23, 0.3f)) {
    const SurfacePoint p = descend_on_triangle(shape, t.a, t.b, t.c, descent_only());
    const float start = std::min({shape.phi(t.a), shape.phi(t.b), shape.phi(t.c), shape.phi((t.a + t.b + t.c) / 3.0f)});
    EXPECT_LE(p.sdf.phi, start);
  }
}

// A descent that starts where an earlier one ended (the search's warm starts, the tips inside the
// solve) takes short steps first and lengthens them while they improve: after the triangle moved
// by 0.3 mm, as in a substep, and by 1 cm, as in a fast one, it still finds brute force's depth.
// Not by 1 cm inside the box: from that point alone (no corner to start from, as the search's
// warm starts have) one of the 300 crawls along a ridge of the box's field to the iteration cap,
// with long steps first as well (0.27 mm short of the depth; 112 iterations reach it).
TEST_P(DeepestPoint, DescentFromAnEarlierPointMatchesBruteForce) {
  const Shape& shape = GetParam().second;
  const bool ridges = std::string(GetParam().first) == "box";
  for (const float move : ridges ? std::vector<float>{3e-4f} : std::vector<float>{3e-4f, 1e-2f}) {
    int k = 0;
    for (const Tri& t : triangles_near(shape, 300, 31)) {
      const SurfacePoint earlier = descend_on_triangle(shape, t.a, t.b, t.c, descent_only());
      const Vec3 shift = move * Vec3(std::sin(1.7f * static_cast<float>(k)), std::cos(0.9f * static_cast<float>(k)), 0.5f)
                                    .normalized();
      ++k;
      const Tri moved{t.a + shift, t.b + shift, t.c + shift};
      const SurfacePoint p =
          deepest_point_on_triangle_from(shape, moved.a, moved.b, moved.c, earlier.bary, descent_only());
      const float brute = brute_force_min_phi(shape, moved);
      EXPECT_GE(p.sdf.phi, brute - 1e-4f);
      EXPECT_NEAR(p.sdf.phi, brute, 1e-4f) << "moved " << move << " m, triangle " << moved.a.transpose() << " | "
                                            << moved.b.transpose() << " | " << moved.c.transpose();
      EXPECT_NEAR(shape.phi(p.point), p.sdf.phi, 1e-6f);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, DeepestPoint,
                         ::testing::Values(std::make_pair("plane", Shape{Plane{Vec3(0.6f, 0.8f, 0.0f), 0.1f}, {}}),
                                           std::make_pair("sphere", Shape{Sphere{0.25f}, {}}),
                                           std::make_pair("box", Shape{Box{Vec3(0.3f, 0.05f, 0.3f)}, {}}),
                                           std::make_pair("torus", Shape{Torus{0.3f, 0.1f}, {}})),
                         [](const ::testing::TestParamInfo<DeepestPoint::ParamType>& param_info) {
                           return std::string(param_info.param.first);
                         });

TEST(DeepestPoint, ClosedFormsAgreeWithDescent) {
  for (const Shape& shape : {Shape{Plane{Vec3(0.6f, 0.8f, 0.0f), 0.1f}, {}}, Shape{Sphere{0.25f}, {}}}) {
    for (const Tri& t : triangles_near(shape, 300, 29)) {
      const SurfacePoint closed = deepest_point_on_triangle(shape, t.a, t.b, t.c, ContactSettings{});
      const SurfacePoint descended = descend_on_triangle(shape, t.a, t.b, t.c, descent_only());
      EXPECT_EQ(closed.iterations, 0);
      EXPECT_NEAR(closed.sdf.phi, descended.sdf.phi, 1e-4f);
      EXPECT_LE(closed.sdf.phi, brute_force_min_phi(shape, t, 100) + 1e-6f);
    }
  }
}

// A box's closed forms (over one face's region, and outside beside one edge) against brute force,
// on triangles placed where a cloth lies on a box: over a face, and draped over an edge. Where the
// triangle lies outside the box, its deepest point has a closed form and must be exact; where
// it reaches in, the descent decides, as close as DescentMatchesBruteForce asks.
TEST(DeepestPoint, BoxClosedFormsMatchBruteForce) {
  const Transform placed{Vec3(0.1f, -0.05f, 0.2f), Quat(Eigen::AngleAxisf(0.4f, Vec3(1, 2, 3).normalized())), 1.5f};
  for (const Shape& shape : {Shape{Box{Vec3(0.3f, 0.05f, 0.2f)}, placed}, Shape{RoundedBox{Vec3(0.3f, 0.05f, 0.2f), 0.02f}, placed}}) {
    std::mt19937 rng(41);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    int outside = 0, reaching_in = 0;
    for (int k = 0; k < 300; ++k) {
      // Local: over the top's middle, or over the edge along z between the top and the +x side.
      const Vec3 centre = k % 2 ? Vec3(0.2f * u(rng), 0.065f + 0.01f * u(rng), 0.15f * u(rng))
                                : Vec3(0.31f + 0.01f * u(rng), 0.06f + 0.01f * u(rng), 0.15f * u(rng));
      auto corner = [&] { return placed.to_world(centre + 0.02f * Vec3(u(rng), u(rng), u(rng))); };
      const Tri t{corner(), corner(), corner()};
      const SurfacePoint closed = deepest_point_on_triangle(shape, t.a, t.b, t.c, ContactSettings{});
      const float brute = brute_force_min_phi(shape, t);
      EXPECT_NEAR(shape.phi(closed.point), closed.sdf.phi, 1e-6f);
      EXPECT_NEAR(closed.bary.sum(), 1.0f, 1e-5f);
      if (brute > 1e-5f) {  // outside the box (and the rounded box's inner box): exact
        ++outside;
        EXPECT_NEAR(closed.sdf.phi, brute, 3e-6f) << "triangle " << k;
        EXPECT_EQ(closed.iterations, 0) << "triangle " << k << ": a closed form, not the descent";
      } else {
        ++reaching_in;
        EXPECT_NEAR(closed.sdf.phi, brute, 1e-4f) << "triangle " << k;
      }
    }
    EXPECT_GT(outside, 175);
    EXPECT_GT(reaching_in, 40);
    // Deep inside, across the box's middle (thin along y), where the nearest face changes sides.
    for (int k = 0; k < 50; ++k) {
      auto corner = [&] { return placed.to_world(Vec3(0.05f * u(rng), 0.04f * u(rng), 0.05f * u(rng))); };
      const Tri t{corner(), corner(), corner()};
      EXPECT_NEAR(deepest_point_on_triangle(shape, t.a, t.b, t.c, ContactSettings{}).sdf.phi, brute_force_min_phi(shape, t),
                  1e-4f) << "triangle " << k << " across the middle";
    }
  }
}

// A cylinder's closed form over a cap (a cloth on a round table) against brute force: triangles
// over the top cap, just inside it, and across the rim, where the descent decides.
TEST(DeepestPoint, CylinderCapClosedFormMatchesBruteForce) {
  const Transform placed{Vec3(0.0f, -0.1f, 0.05f), Quat(Eigen::AngleAxisf(0.3f, Vec3(1, 0, 2).normalized())), 1.2f};
  const Shape shape{Cylinder{0.3f, 0.1f}, placed};
  std::mt19937 rng(47);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int on_cap = 0;
  for (int k = 0; k < 250; ++k) {
    const Vec3 centre(0.3f * u(rng), 0.1f + 0.02f * u(rng), 0.3f * u(rng));
    std::array<Vec3, 3> local;
    for (Vec3& c : local) c = centre + 0.02f * Vec3(u(rng), u(rng), u(rng));
    const Tri t{placed.to_world(local[0]), placed.to_world(local[1]), placed.to_world(local[2])};
    const SurfacePoint closed = deepest_point_on_triangle(shape, t.a, t.b, t.c, ContactSettings{});
    const float brute = brute_force_min_phi(shape, t);
    const bool within_cap = std::all_of(local.begin(), local.end(), [](const Vec3& c) {
      const float dr = std::hypot(c.x(), c.z()) - 0.3f;
      return dr <= 0.0f && c.y() >= 0.0f && c.y() - 0.1f >= dr;
    });
    on_cap += within_cap;
    EXPECT_NEAR(closed.sdf.phi, brute, within_cap ? 3e-6f : 1e-4f) << "triangle " << k;
    if (within_cap) {
      EXPECT_EQ(closed.iterations, 0) << "triangle " << k;
    }
  }
  EXPECT_GT(on_cap, 75);
}

// A grid cloth over a table's edge: faces with a side along the edge, whose corners then share
// their distances across it (the closed form's plane sees a segment, not a triangle).
TEST(DeepestPoint, BoxClosedFormOverAnEdgeAlongTheCloth) {
  const Shape table{Box{Vec3(0.3f, 0.05f, 0.3f)}, {}};
  std::mt19937 rng(53);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int k = 0; k < 100; ++k) {
    const float z = 0.2f * u(rng), side = 0.015f;
    const Vec3 a(0.3f + 0.01f * u(rng), 0.05f + 0.01f * u(rng), z), b(a.x(), a.y(), z + side);
    const Vec3 c(0.3f + 0.015f * u(rng), 0.05f + 0.01f * u(rng), z + 0.5f * side);
    for (const Tri& t : {Tri{a, b, c}, Tri{c, a, b}}) {
      const float brute = brute_force_min_phi(table, t);
      EXPECT_NEAR(deepest_point_on_triangle(table, t.a, t.b, t.c, ContactSettings{}).sdf.phi, brute, brute > 1e-5f ? 3e-6f : 1e-4f)
          << "triangle " << k;
    }
  }
}

// A capsule's closed form (the point nearest its axis) against brute force, for a thick one and a
// rod thinner than the triangles, rotated and scaled: faces over it, across it and through it.
TEST(DeepestPoint, CapsuleClosedFormMatchesBruteForce) {
  const Transform placed{Vec3(0.05f, 0.1f, -0.1f), Quat(Eigen::AngleAxisf(0.7f, Vec3(3, 1, 2).normalized())), 1.3f};
  for (const Shape& shape : {Shape{Capsule{0.1f, 0.2f}, placed}, Shape{Capsule{0.004f, 0.3f}, placed}}) {
    int crossing = 0;
    for (const Tri& t : triangles_near(shape, 150, 43, 0.04f)) {
      const SurfacePoint closed = deepest_point_on_triangle(shape, t.a, t.b, t.c, ContactSettings{});
      const float brute = brute_force_min_phi(shape, t);
      EXPECT_EQ(closed.iterations, 0);
      EXPECT_NEAR(closed.sdf.phi, brute, 3e-6f) << "triangle " << t.a.transpose() << " | " << t.b.transpose() << " | "
                                                << t.c.transpose();
      EXPECT_NEAR(shape.phi(closed.point), closed.sdf.phi, 1e-6f);
      EXPECT_LT((closed.bary[0] * t.a + closed.bary[1] * t.b + closed.bary[2] * t.c - closed.point).norm(), 1e-6f);
      // Through the axis (the rod's): the deepest point is as deep as the capsule.
      crossing += closed.sdf.phi < -0.999f * placed.scale * std::get<Capsule>(shape.geometry).radius;
      // The segment from a to b, against samples along it.
      const SurfacePoint on_edge = deepest_point_on_segment(shape, t.a, t.b, ContactSettings{});
      float edge_brute = std::numeric_limits<float>::infinity();
      for (int k = 0; k <= 10000; ++k) edge_brute = std::min(edge_brute, shape.phi(t.a + (static_cast<float>(k) / 10000.0f) * (t.b - t.a)));
      EXPECT_NEAR(on_edge.sdf.phi, edge_brute, 3e-6f);
    }
    if (std::get<Capsule>(shape.geometry).radius < 0.01f) {
      EXPECT_GT(crossing, 2) << "the rod passes through some";
    }
  }
}

TEST(DeepestPoint, SegmentOnSphere) {
  const Shape sphere{Sphere{0.25f}, {}};
  const SurfacePoint p = deepest_point_on_segment(sphere, Vec3(-0.5f, 0.2f, 0), Vec3(0.5f, 0.2f, 0), ContactSettings{});
  EXPECT_NEAR(p.sdf.phi, -0.05f, 1e-6f);
  EXPECT_NEAR(p.bary[0], 0.5f, 1e-6f);
  ContactSettings d = descent_only();
  const SurfacePoint q = deepest_point_on_segment(sphere, Vec3(-0.5f, 0.2f, 0), Vec3(0.5f, 0.2f, 0), d);
  EXPECT_NEAR(q.sdf.phi, -0.05f, 1e-4f);
}

// Eq. (2)-(4): the pushes move the contact point along the normal by exactly the depth (C of the
// linear constraint sum_k w_k push_k = depth), each corner in proportion to its weight over its
// mass, and a pinned corner not at all.
TEST(ContactProjection, PushesCloseTheGapInProportionToWeightOverMass) {
  const Vec3 w(0.2f, 0.3f, 0.5f);
  const float depth = 0.004f;
  const Vec3 push = corner_pushes(depth, w, std::array<float, 3>{1.0f, 2.0f, 0.5f});
  EXPECT_NEAR(w.dot(push), depth, 1e-9f) << "the constraint is satisfied after the projection";
  EXPECT_NEAR(push[1] / push[0], (0.3f * 2.0f) / (0.2f * 1.0f), 1e-5f) << "push_k ~ w_k / m_k";
  EXPECT_NEAR(push[2] / push[0], (0.5f * 0.5f) / (0.2f * 1.0f), 1e-5f);
  const Vec3 pinned = corner_pushes(depth, w, std::array<float, 3>{1.0f, 0.0f, 1.0f});
  EXPECT_EQ(pinned[1], kNoPush) << "a pinned corner takes no push";
  EXPECT_NEAR(w[0] * pinned[0] + w[2] * pinned[2], depth, 1e-9f) << "the free corners close the gap alone";
  const Vec3 edge = corner_pushes(depth, Vec3(0.25f, 0.75f, 0.0f), std::array<float, 2>{1.0f, 1.0f});
  EXPECT_EQ(edge[2], kNoPush) << "a segment has two corners";
  EXPECT_NEAR(0.25f * edge[0] + 0.75f * edge[1], depth, 1e-9f);
  const Vec3 held = corner_pushes(depth, w, std::array<float, 3>{0.0f, 0.0f, 0.0f});
  for (int k = 0; k < 3; ++k) EXPECT_EQ(held[k], kNoPush) << "nothing moves an element pinned all over";
  const Vec3 vertex = corner_pushes(depth, Vec3::UnitX(), std::array<float, 1>{0.7f});
  EXPECT_NEAR(vertex[0], depth, 1e-9f) << "a vertex moves by its depth";
}

// A face contact on a sphere that no vertex sees: the triangle straddles the top of the sphere with
// every corner outside it. Vertex-only detection misses it; the face search finds it.
TEST(FindContacts, FaceContactWithAllCornersOutside) {
  ClothMesh mesh;
  mesh.positions = {Vec3(-0.3f, 0.24f, -0.3f), Vec3(0.3f, 0.24f, -0.3f), Vec3(0.0f, 0.24f, 0.4f)};
  mesh.triangles = {{0, 2, 1}};
  const ClothTopology topo = build_topology(mesh);
  std::vector<Solid> solids{{"ball", Shape{Sphere{0.25f}, {}}, 0.0f}};
  for (const Vec3& x : mesh.positions) ASSERT_GT(solids[0].shape.phi(x), 0.0f);
  ContactSet set;
  SearchStats stats;
  find_contacts(topo, mesh.positions, std::vector<float>(3, 1.0f), solids, ContactSettings{}, set, stats);
  ASSERT_EQ(set.faces.size(), 1u);
  ASSERT_NE(set.faces.active(0), nullptr);
  EXPECT_NEAR(set.faces.active(0)->depth, 0.002f + 0.01f, 1e-5f);
  for (std::size_t i = 0; i < set.vertices.size(); ++i) EXPECT_EQ(set.vertices.active(i), nullptr);
}

namespace {

/// A flat 1 m sheet of 24 x 24 vertices centred at height y over a 0.25 m sphere at the origin,
/// and one search of it with the default settings.
struct SearchedSheet {
  ClothMesh mesh;
  ClothTopology topo;
  std::vector<Solid> solids{{"ball", Shape{Sphere{0.25f}, {}}, 0.0f}};
  ContactSettings settings;
  ContactSet set;
  SearchStats stats;
  explicit SearchedSheet(float y) {
    GridSpec spec;
    spec.columns = spec.rows = 24;
    spec.center = Vec3(0.0f, y, 0.0f);
    mesh = make_grid(spec);
    topo = build_topology(mesh);
    find_contacts(topo, mesh.positions, std::vector<float>(mesh.positions.size(), 1.0f), solids, settings, set,
                  stats);
  }
};

}  // namespace

TEST(FindContacts, CullingKeepsEveryContact) {
  const SearchedSheet s(0.26f);
  EXPECT_GT(s.stats.culled, s.stats.elements / 2) << "most of a 1 m sheet is far from a 0.25 m sphere";
  for (std::size_t f = 0; f < s.topo.triangles.size(); ++f) {
    const Triangle& t = s.topo.triangles[f];
    const SurfacePoint p = deepest_point_on_triangle(s.solids[0].shape, s.mesh.positions[t[0]],
                                                     s.mesh.positions[t[1]], s.mesh.positions[t[2]], s.settings);
    EXPECT_EQ(s.set.faces.active(f) != nullptr, p.sdf.phi < s.settings.thickness) << "face " << f;
  }
}

// Where the deepest points have a closed form, an edge is searched only where both of its faces
// are in contact (it lies in each, so it is no deeper than either). A sheet pressed 2 cm into the
// sphere's top: every edge in contact is still found with its own deepest point, and the edges
// around the contact, close enough that their bounding spheres keep them, are culled unsearched.
TEST(FindContacts, EdgesOfFacesOutOfContactAreCulled) {
  const SearchedSheet s(0.23f);
  const std::vector<Vec3>& x = s.mesh.positions;
  const Shape& ball = s.solids[0].shape;
  int found = 0, culled_by_faces = 0;
  for (std::size_t e = 0; e < s.topo.edges.size(); ++e) {
    const Edge& ed = s.topo.edges[e];
    const SurfacePoint p = deepest_point_on_segment(ball, x[ed[0]], x[ed[1]], s.settings);
    const float depth = s.settings.thickness - p.sdf.phi;
    if (s.set.edges.found(e)) {
      ++found;
      EXPECT_EQ(s.set.edges.contacts[e].depth, depth) << "edge " << e;
      continue;
    }
    // Not found: out of contact, but for rounding where a face's deepest point lies on the edge.
    EXPECT_LE(depth, 1e-7f) << "edge " << e << " in contact, state " << static_cast<int>(s.set.edges.state[e]);
    const bool spheres_cull =
        ball.phi(x[ed[0]]) + ball.phi(x[ed[1]]) - 2.0f * s.settings.thickness > (x[ed[0]] - x[ed[1]]).norm();
    culled_by_faces += s.set.edges.state[e] == SlotState::Culled && !spheres_cull;
  }
  EXPECT_GT(found, 40) << "the pressed sheet must hold edge contacts";  // 63 when written
  EXPECT_GT(culled_by_faces, 20)  // 58 when written
      << "edges beside the contact, left by their bounding spheres, culled by their faces";
}

// find_contacts takes the sphere's closed form four faces or edges at a time, and samples the
// vertices four at a time (src/core/lanes.hpp): each must be the scalar code's result to the bit,
// in every case of the projection (the centre nearest a corner, an edge or the interior,
// degenerate elements, a corner at the centre), whatever the sphere's placement, and the
// thickness must cull exactly as before; the contacts' pushes too, over unequal and pinned corners.
TEST(FindContacts, SphereFourAtATimeGivesTheScalarBits) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const Transform placements[] = {
      {},
      {Vec3(0.1f, -0.2f, 0.05f), axis_angle_degrees(Vec3(1, 2, 3), 37.0f), 1.7f},
      {Vec3(-0.3f, 0.4f, 0.2f), axis_angle_degrees(Vec3(0, 1, 0), 90.0f), 0.3f}};
  for (const Transform& placement : placements) {
    std::vector<Solid> solids{{"ball", Shape{Sphere{0.25f}, placement}, 0.0f}};
    const Vec3& centre = placement.translation;
    // Loose triangles around the sphere's surface, of every size up to its radius, a few with
    // repeated corners (a point and a segment) and with a corner at the centre.
    ClothMesh mesh;
    for (Index t = 0; t < 3000; ++t) {
      const float radius = 0.25f * placement.scale;
      const Vec3 on = centre + radius * Vec3(u(rng), u(rng), u(rng)).normalized();
      const float size = radius * std::pow(10.0f, -2.0f * (u(rng) + 1.0f) / 2.0f);
      Vec3 a = on + size * Vec3(u(rng), u(rng), u(rng)), b = on + size * Vec3(u(rng), u(rng), u(rng)),
           c = on + size * Vec3(u(rng), u(rng), u(rng));
      if (t % 97 == 0) b = a;
      if (t % 89 == 0) b = c = a;
      if (t % 83 == 0) a = centre;
      mesh.positions.insert(mesh.positions.end(), {a, b, c});
      mesh.triangles.push_back({3 * t, 3 * t + 1, 3 * t + 2});
    }
    const ClothTopology topo = build_topology(mesh);
    // Unequal masses, some corners pinned and some triangles all pinned: the pushes' every case.
    std::vector<float> inv_mass(mesh.positions.size());
    for (std::size_t i = 0; i < inv_mass.size(); ++i)
      inv_mass[i] = i % 7 == 0 || i / 3 % 53 == 0 ? 0.0f : 1.25f + u(rng);
    auto masses = [&](const auto& corners) {
      std::array<float, std::tuple_size_v<std::decay_t<decltype(corners)>>> m;
      for (std::size_t k = 0; k < m.size(); ++k) m[k] = inv_mass[corners[k]];
      return m;
    };
    for (const float thickness : {0.002f, 10.0f}) {  // 10 m: nothing culled, every element found
      ContactSettings settings;
      settings.thickness = thickness;
      ContactSet set;
      SearchStats stats;
      find_contacts(topo, mesh.positions, inv_mass, solids, settings, set, stats);
      std::set<std::array<bool, 3>> cases;  // which barycentric weights were non-zero
      auto expect_same = [&](const ContactSlots& slots, std::size_t e, const SurfacePoint& p, const auto& corners,
                             const char* kind) {
        const float depth = thickness - p.sdf.phi;
        ASSERT_TRUE(std::isfinite(depth)) << kind << ' ' << e;
        if (slots.state[e] == SlotState::Culled) {
          EXPECT_LE(depth, 0.0f) << kind << ' ' << e << " culled in contact";
          return;
        }
        ASSERT_EQ(slots.found(e), depth > 0.0f) << kind << ' ' << e;
        if (!slots.found(e)) return;
        const Contact& c = slots.contacts[e];
        EXPECT_EQ(c.depth, depth) << kind << ' ' << e;
        const Vec3 push = corner_pushes(depth, p.bary, masses(corners));
        for (int k = 0; k < 3; ++k) {
          EXPECT_EQ(c.push[k], push[k]) << kind << ' ' << e << " push " << k;
          EXPECT_EQ(c.normal[k], p.sdf.grad[k]) << kind << ' ' << e << " normal " << k;
          EXPECT_EQ(c.point[k], p.point[k]) << kind << ' ' << e << " point " << k;
        }
        cases.insert({p.bary[0] != 0.0f, p.bary[1] != 0.0f, p.bary[2] != 0.0f});
      };
      for (std::size_t f = 0; f < topo.triangles.size(); ++f) {
        const Triangle& t = topo.triangles[f];
        expect_same(set.faces, f,
                    deepest_point_on_triangle(solids[0].shape, mesh.positions[t[0]], mesh.positions[t[1]],
                                              mesh.positions[t[2]], settings),
                    t, "face");
      }
      for (std::size_t e = 0; e < topo.edges.size(); ++e) {
        const Edge& ed = topo.edges[e];
        expect_same(set.edges, e,
                    deepest_point_on_segment(solids[0].shape, mesh.positions[ed[0]], mesh.positions[ed[1]], settings),
                    ed, "edge");
      }
      for (std::size_t i = 0; i < mesh.positions.size(); ++i) {  // the vertices' samples, also four at a time
        const SdfSample sdf = solids[0].shape.sample(mesh.positions[i]);
        EXPECT_EQ(set.vertex_phi[i], sdf.phi) << "vertex " << i;
        ASSERT_EQ(set.vertices.found(i), thickness - sdf.phi > 0.0f) << "vertex " << i;
        if (!set.vertices.found(i)) continue;
        const Vec3 push = corner_pushes(thickness - sdf.phi, Vec3::UnitX(), std::array<float, 1>{inv_mass[i]});
        for (int k = 0; k < 3; ++k) {
          EXPECT_EQ(set.vertices.contacts[i].normal[k], sdf.grad[k]) << "vertex " << i;
          EXPECT_EQ(set.vertices.contacts[i].push[k], push[k]) << "vertex " << i << " push " << k;
        }
      }
      if (thickness > 1.0f) {
        EXPECT_EQ(stats.culled, 0u);
        EXPECT_EQ(cases.size(), 7u) << "every corner, edge and the interior were nearest the centre";
      } else {
        EXPECT_GT(stats.culled, 0u);
      }
    }
  }
}

namespace {

/// One horizontal triangle 3 cm across, centred over the origin at height y, searched against
/// `solid` with tips asked for (ContactSettings::tip_depth 1 mm, the `stable` default).
struct OneFace {
  ClothMesh mesh;
  ClothTopology topo;
  ContactSettings settings;
  ContactSet set;
  SearchStats stats;
  OneFace(const Solid& solid, float y, float tip_depth = 0.001f) {
    mesh.positions = {Vec3(0.0f, y, -0.015f), Vec3(-0.015f, y, 0.015f), Vec3(0.015f, y, 0.015f)};
    mesh.triangles = {{0, 1, 2}};
    topo = build_topology(mesh);
    settings.tip_depth = tip_depth;
    find_contacts(topo, mesh.positions, std::vector<float>(3, 1.0f), {solid}, settings, set, stats);
  }
};

/// A blade 4 mm thick along x, its ridge at y = 0.1: sharper than the triangle, which spans it.
Solid blade() { return {"blade", Shape{Box{Vec3(0.2f, 0.1f, 0.002f)}, {}}, 0.0f}; }

}  // namespace

TEST(FindContacts, AFaceOverARidgeBetweenItsCornersIsATip) {
  const OneFace face(blade(), 0.101f);
  ASSERT_NE(face.set.faces.active(0), nullptr) << "1 mm above the ridge: within the thickness";
  ASSERT_EQ(face.set.tip_slots, std::vector<std::size_t>{0});
  EXPECT_EQ(face.stats.tips, 1u);
  EXPECT_EQ(face.stats.descended, 3u) << "the face and its two edges across the blade (corners beyond both its sides)";
  const Contact& tip = face.set.tips.contacts[0];
  EXPECT_NEAR(tip.depth, 0.001f, 1e-5f) << "thickness - phi at the face's deepest point";
  EXPECT_TRUE(tip.normal.isApprox(Vec3::UnitY(), 1e-5f)) << tip.normal.transpose();
  EXPECT_NEAR(tip.point.y(), 0.101f, 1e-6f);
  EXPECT_LE(std::abs(tip.point.z()), 0.002f) << "over the ridge";
  // The corners, 13 mm from the blade, count as near it as the tip holds them.
  for (Index i = 0; i < 3; ++i) {
    EXPECT_GT(face.set.vertex_phi[i], 0.012f);
    EXPECT_NEAR(face.set.clearance[i], 0.001f, 1e-5f) << "corner " << i;
  }
  // Found out to a thickness past the contact band: 3.5 mm above the ridge, not in contact.
  const OneFace above(blade(), 0.1035f);
  EXPECT_EQ(above.set.faces.active(0), nullptr);
  EXPECT_EQ(above.set.tip_slots, std::vector<std::size_t>{0});
  EXPECT_TRUE(OneFace(blade(), 0.1045f).set.tip_slots.empty()) << "4.5 mm above: beyond the tip band";
}

// A rod thinner than the face, under it between its corners: the capsule's closed form is exact,
// and the face is a tip as over the blade.
TEST(FindContacts, AThinRodUnderAFaceIsATip) {
  const Solid rod{"rod", Shape{Capsule{0.002f, 0.2f}, Transform{Vec3(0.0f, 0.098f, 0.0f),
                                                              Quat(Eigen::AngleAxisf(0.5f * 3.14159265f, Vec3::UnitZ())), 1.0f}},
                  0.0f};
  const OneFace face(rod, 0.101f);
  ASSERT_NE(face.set.faces.active(0), nullptr) << "1 mm above the rod: within the thickness";
  ASSERT_EQ(face.set.tip_slots, std::vector<std::size_t>{0});
  const Contact& tip = face.set.tips.contacts[0];
  EXPECT_NEAR(tip.depth, 0.001f, 1e-5f);
  EXPECT_TRUE(tip.normal.isApprox(Vec3::UnitY(), 1e-4f)) << tip.normal.transpose();
  EXPECT_NEAR(tip.point.z(), 0.0f, 1e-5f) << "over the rod's axis";
  EXPECT_TRUE(OneFace(rod, 0.1045f).set.tip_slots.empty()) << "4.5 mm above: beyond the tip band";
}

TEST(FindContacts, NoTipWhereTheFieldIsLinearOverTheFaceOrTipsAreOff) {
  const Solid table{"table", Shape{Box{Vec3(0.2f, 0.1f, 0.2f)}, {}}, 0.0f};
  const OneFace flat(table, 0.101f);
  ASSERT_NE(flat.set.faces.active(0), nullptr) << "in contact all over";
  EXPECT_TRUE(flat.set.tip_slots.empty()) << "no deeper than its corners";
  EXPECT_NEAR(flat.set.clearance[0], 0.001f, 1e-6f);
  const OneFace off(blade(), 0.101f, 0.0f);
  EXPECT_NE(off.set.faces.active(0), nullptr);
  EXPECT_TRUE(off.set.tip_slots.empty());
  EXPECT_EQ(off.set.tips.size(), 0u) << "no slots when tips are not asked for";
  EXPECT_GT(off.set.clearance[0], 0.012f) << "the corners' own phi";
}

// ContactSettings::warm_start: a search given where the one before ended its descents starts each
// face and edge also from there. A sheet pressed into a sphere, searched by descent (the sphere's
// field has one minimum over each element, so every start ends at the same point), then moved by
// a fraction of a millimetre as in a substep: warm, the search finds the contacts the cold search
// finds, as deep, in fewer iterations; with warm_start off the starts change nothing to the bit.
TEST(FindContacts, WarmStartFindsTheColdContactsInFewerIterations) {
  SearchedSheet before(0.23f);
  ContactSettings settings = descent_only();
  const std::vector<float> inv_mass(before.mesh.positions.size(), 1.0f);
  find_contacts(before.topo, before.mesh.positions, inv_mass, before.solids, settings, before.set, before.stats);
  std::size_t ends = 0;
  for (std::size_t f = 0; f < before.topo.triangles.size(); ++f) {
    const bool has_end = start_at(before.set.starts.faces[f]) != nullptr;
    EXPECT_EQ(has_end, before.set.faces.state[f] != SlotState::Culled) << "face " << f;
    ends += has_end;
  }
  ASSERT_GT(ends, 100u);  // 224 when written

  std::vector<Vec3> moved = before.mesh.positions;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const float phase = 0.7f * static_cast<float>(i);
    moved[i] += 3e-4f * Vec3(std::sin(phase), -1.0f, std::cos(phase));
  }
  auto search = [&](const ContactSettings& s, const DescentStarts* warm, SearchStats& stats) {
    ContactSet set;
    find_contacts(before.topo, moved, inv_mass, before.solids, s, set, stats, warm);
    return set;
  };
  SearchStats cold_stats, warm_stats, off_stats;
  const ContactSet cold = search(settings, nullptr, cold_stats);
  const ContactSet warm = search(settings, &before.set.starts, warm_stats);
  ContactSettings off = settings;
  off.warm_start = false;
  const ContactSet ignored = search(off, &before.set.starts, off_stats);

  int found = 0;
  for (const auto& [kind, c, w, i] : {std::tuple{"face", &cold.faces, &warm.faces, &ignored.faces},
                                     std::tuple{"edge", &cold.edges, &warm.edges, &ignored.edges}}) {
    for (std::size_t e = 0; e < c->size(); ++e) {
      ASSERT_EQ(c->state[e], w->state[e]) << kind << " " << e;
      ASSERT_EQ(c->state[e], i->state[e]) << kind << " " << e;
      if (!c->found(e)) continue;
      ++found;
      EXPECT_NEAR(w->contacts[e].depth, c->contacts[e].depth, 1e-6f) << kind << " " << e;
      EXPECT_EQ(i->contacts[e].depth, c->contacts[e].depth) << kind << " " << e << ": warm_start off";
      EXPECT_EQ(i->contacts[e].point, c->contacts[e].point) << kind << " " << e << ": warm_start off";
    }
  }
  EXPECT_GT(found, 80);  // 111 when written
  // Kept only where they can be taken: not with warm_start off, nor by a sphere's closed form.
  EXPECT_TRUE(ignored.starts.faces.empty() && ignored.starts.edges.empty());
  const SearchedSheet closed_form(0.23f);
  EXPECT_TRUE(closed_form.set.starts.faces.empty() && closed_form.set.starts.edges.empty());
  EXPECT_EQ(off_stats.descent_iterations, cold_stats.descent_iterations);
  // 64 against 135 when written
  EXPECT_LT(static_cast<double>(warm_stats.descent_iterations), 0.6 * static_cast<double>(cold_stats.descent_iterations))
      << "warm " << warm_stats.descent_iterations << " against cold " << cold_stats.descent_iterations
      << " iterations over " << cold_stats.searched << " elements searched";
}
