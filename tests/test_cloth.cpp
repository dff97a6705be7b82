// Cloth model: grid generation, shared topology (edges, bending pairs, colouring), masses, pins.
#include <drape/cloth.hpp>
#include <drape/constraints.hpp>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <set>
#include <string>
#include <tuple>

using namespace drape;

TEST(Grid, CountsAndExtent) {
  GridSpec spec;
  spec.columns = 5;
  spec.rows = 4;
  spec.size = Vec2(2.0f, 1.5f);
  spec.center = Vec3(0, 0.3f, 0);
  const ClothMesh m = make_grid(spec);
  ASSERT_EQ(m.positions.size(), 20u);
  ASSERT_EQ(m.triangles.size(), 2u * 4 * 3);
  EXPECT_TRUE(m.positions.front().isApprox(Vec3(-1.0f, 0.3f, -0.75f)));
  EXPECT_TRUE(m.positions.back().isApprox(Vec3(1.0f, 0.3f, 0.75f)));
  for (const Triangle& t : m.triangles) {
    const Vec3 n = (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
    EXPECT_GT(n.y(), 0.0f) << "every triangle faces the grid's +y";
  }
}

TEST(Grid, RotationTurnsTheSheet) {
  GridSpec spec;
  spec.columns = spec.rows = 3;
  spec.rotation = axis_angle_degrees(Vec3::UnitZ(), -30.0f);
  const ClothMesh m = make_grid(spec);
  const Vec3 along = (m.positions[2] - m.positions[0]).normalized();
  EXPECT_TRUE(along.isApprox(Vec3(std::cos(0.5236f), -std::sin(0.5236f), 0.0f), 1e-4f));
}

TEST(Topology, EdgesBendingAndColours) {
  GridSpec spec;
  spec.columns = spec.rows = 6;
  const ClothMesh m = make_grid(spec);
  const ClothTopology t = build_topology(m);
  const std::size_t n = 6;
  EXPECT_EQ(t.edges.size(), 2 * n * (n - 1) + (n - 1) * (n - 1));
  EXPECT_EQ(t.stretch.constraints.size(), t.edges.size());
  // Interior edges (shared by two triangles) each give one bending pair.
  EXPECT_EQ(t.bending.constraints.size(), t.edges.size() - 4 * (n - 1));
  for (const ConstraintGroup* g : {&t.stretch, &t.bending}) {
    ASSERT_EQ(g->colour_offsets.back(), g->constraints.size());
    for (std::size_t c = 0; c < g->colour_count(); ++c) {
      std::set<Index> seen;
      for (std::size_t k = g->colour_offsets[c]; k < g->colour_offsets[c + 1]; ++k) {
        EXPECT_TRUE(seen.insert(g->constraints[k].a).second) << "colour " << c << " shares a vertex";
        EXPECT_TRUE(seen.insert(g->constraints[k].b).second) << "colour " << c << " shares a vertex";
      }
    }
  }
  for (const DistanceConstraint& c : t.stretch.constraints)
    EXPECT_NEAR(c.rest, (m.positions[c.a] - m.positions[c.b]).norm(), 1e-6f);
  EXPECT_EQ(t.vertex_faces.entries.size(), 3 * t.triangles.size());
  EXPECT_EQ(t.vertex_edges.entries.size(), 2 * t.edges.size());
  // Each edge's triangles hold both its ends; only the 4 (n - 1) border edges have one.
  ASSERT_EQ(t.edge_faces.size(), t.edges.size());
  std::size_t border = 0;
  for (std::size_t e = 0; e < t.edges.size(); ++e) {
    for (const Index f : t.edge_faces[e]) {
      if (f == ClothTopology::kNoFace) {
        ++border;
        continue;
      }
      const Triangle& tri = t.triangles.at(f);
      for (const Index end : t.edges[e]) EXPECT_NE(std::find(tri.begin(), tri.end(), end), tri.end()) << "edge " << e;
    }
    EXPECT_NE(t.edge_faces[e][0], t.edge_faces[e][1]) << "edge " << e;
  }
  EXPECT_EQ(border, 4 * (n - 1));
  const float centre_distance = (m.positions[t.center_vertex] - t.rest_center).norm();
  for (const Vec3& x : m.positions) EXPECT_GE((x - t.rest_center).norm(), centre_distance);
}

TEST(Mass, TotalMassAndDensity) {
  GridSpec spec;
  spec.columns = spec.rows = 8;
  spec.size = Vec2(2.0f, 1.0f);
  const ClothMesh m = make_grid(spec);
  auto sum = [](const std::vector<float>& v) { return std::accumulate(v.begin(), v.end(), 0.0); };
  EXPECT_NEAR(sum(lumped_masses(m, {MassSpec::Kind::TotalMass, 0.1f})), 0.1, 1e-6);
  EXPECT_NEAR(sum(lumped_masses(m, {MassSpec::Kind::AreaDensity, 0.3f})), 0.6, 1e-5);
}

TEST(Pins, RegionsAndIndices) {
  GridSpec spec;
  spec.columns = 4;
  spec.rows = 3;
  const ClothMesh m = make_grid(spec);
  EXPECT_EQ(grid_region(m, "corners"), (std::vector<Index>{0, 3, 8, 11}));
  EXPECT_EQ(grid_region(m, "corner:3"), (std::vector<Index>{11}));
  EXPECT_EQ(grid_region(m, "row:last"), (std::vector<Index>{8, 9, 10, 11}));
  EXPECT_EQ(grid_region(m, "column:1"), (std::vector<Index>{1, 5, 9}));
  EXPECT_THROW(grid_region(m, "row:3"), std::invalid_argument);
  EXPECT_THROW(grid_region(m, "middle"), std::invalid_argument);
  const ClothState s = make_state(m, {}, {0, 3});
  EXPECT_EQ(s.inv_mass[0], 0.0f);
  EXPECT_GT(s.inv_mass[1], 0.0f);
  EXPECT_THROW(make_state(m, {}, {12}), std::out_of_range);
}

TEST(Constraints, DistanceProjectionRestoresLength) {
  std::vector<Vec3> p{Vec3(0, 0, 0), Vec3(2, 0, 0)};
  std::vector<float> w{1.0f, 3.0f};
  float lambda = 0.0f;
  project_distance({0, 1, 1.0f}, p, w, 0.0f, lambda);
  EXPECT_NEAR((p[1] - p[0]).norm(), 1.0f, 1e-6f);
  // Corrections are split by inverse mass: the lighter end moves three times as far.
  EXPECT_NEAR(p[0].x(), 0.25f, 1e-6f);
  EXPECT_NEAR(p[1].x(), 1.25f, 1e-6f);
  // A compliant constraint moves less: alpha_tilde equal to w_a + w_b halves the correction.
  std::vector<Vec3> q{Vec3(0, 0, 0), Vec3(2, 0, 0)};
  lambda = 0.0f;
  project_distance({0, 1, 1.0f}, q, w, 4.0f, lambda);
  EXPECT_NEAR((q[1] - q[0]).norm(), 1.5f, 1e-6f);
}

namespace {

/// The constraints of a colour that touch vertex v.
std::size_t uses_in_colour(const ConstraintGroup& g, std::size_t colour, Index v) {
  std::size_t n = 0;
  for (std::size_t k = g.colour_offsets[colour]; k < g.colour_offsets[colour + 1]; ++k)
    n += (g.constraints[k].a == v) + (g.constraints[k].b == v);
  return n;
}

/// Every quad's lanes are the four constraints at its place in its colour, and each of its blocks
/// holds nothing else the colour touches: what makes the whole-block stores safe on any thread.
void expect_quads_hold(const ConstraintGroup& g, std::size_t vertex_count, const char* name) {
  ASSERT_EQ(g.quad_offsets.size(), g.colour_offsets.size()) << name;
  for (std::size_t c = 0; c < g.colour_count(); ++c) {
    for (std::size_t q = g.quad_offsets[c]; q < g.quad_offsets[c + 1]; ++q) {
      const LaneQuad& quad = g.quads[q];
      const Index s = quad.stride;
      ASSERT_TRUE(s == 1 || s == 2 || s == 4) << name << " quad " << q;
      ASSERT_LE(quad.second + 4 * s, vertex_count) << name << " quad " << q;
      const std::size_t at = quad.at;
      ASSERT_GE(at, g.colour_offsets[c]) << name << " quad " << q;
      ASSERT_LE(at + 4, g.colour_offsets[c + 1]) << name << " quad " << q;
      if (q > g.quad_offsets[c]) {
        ASSERT_GE(at, g.quads[q - 1].at + 4) << name << " quad " << q << " overlaps the one before";
      }
      for (Index k = 0; k < 4; ++k) {
        const DistanceConstraint& con = g.constraints[at + k];
        EXPECT_EQ(std::min(con.a, con.b), quad.first + s * k) << name << " quad " << q << " lane " << k;
        EXPECT_EQ(std::max(con.a, con.b), quad.second + s * k) << name << " quad " << q << " lane " << k;
      }
      // The lanes' own places: every s-th of each block (and of a paired block the places s / 2 on).
      std::set<Index> own;
      for (Index k = 0; k < 4; ++k) own.insert({quad.first + s * k, quad.second + s * k});
      std::set<Index> blocks;  // a paired quad has one block, from its first end
      for (Index k = 0; k < 4 * s; ++k) {
        blocks.insert(quad.first + k);
        if (!quad.paired) blocks.insert(quad.second + k);
      }
      if (quad.paired) EXPECT_EQ(quad.second, quad.first + s / 2) << name << " quad " << q;
      else EXPECT_GE(quad.second, quad.first + 4 * s) << name << " quad " << q << ": its blocks overlap";
      for (Index v : blocks) {
        if (own.count(v)) continue;
        EXPECT_EQ(uses_in_colour(g, c, v), 0u) << name << " quad " << q << " block place " << v;
      }
    }
  }
}

}  // namespace

// A grid's constraints are coloured by classes of one step (docs/performance.md): nearly all of
// them fall into quads, and every quad's blocks are its own.
TEST(Topology, GridColoursFallIntoQuads) {
  for (const int n : {8, 33, 64}) {
    GridSpec spec;
    spec.columns = n;
    spec.rows = n + 3;  // not square: rows and columns step differently
    const ClothTopology t = build_topology(make_grid(spec));
    for (const auto& [g, name, least] : {std::tuple{&t.stretch, "stretch", 0.8}, std::tuple{&t.bending, "bending", 0.7}}) {
      expect_quads_hold(*g, t.vertex_count, name);
      const double in_quads = 4.0 * static_cast<double>(g->quads.size()) / static_cast<double>(g->constraints.size());
      if (n >= 33) {
        EXPECT_GT(in_quads, least) << name << " at N = " << n << ": " << in_quads << " of the constraints in quads";
      }
    }
  }
}

namespace {

/// project_distance over the group's constraints in their order: the sequential Gauss-Seidel pass.
void scalar_pass(const ConstraintGroup& g, std::vector<Vec3>& p, const std::vector<float>& w, float alpha_tilde,
                 std::vector<float>& lambda) {
  for (std::size_t k = 0; k < g.constraints.size(); ++k) project_distance(g.constraints[k], p, w, alpha_tilde, lambda[k]);
}

}  // namespace

// project_groups projects quads in four lanes and the rest one at a time, on copies of the
// positions in three arrays, on any number of threads: the result is the sequential pass's to the
// bit, pinned vertices, coincident ends and compliance included (without compliance the
// multipliers stay as they were).
TEST(Constraints, LanePassIsTheSequentialPassToTheBit) {
  GridSpec spec;
  spec.columns = 37;
  spec.rows = 30;
  ClothMesh mesh = make_grid(spec);
  // A mesh cloth too: the same sheet with its vertices numbered at random, which no class colouring fits.
  ClothMesh shuffled = mesh;
  std::vector<Index> renumber(mesh.positions.size());
  std::iota(renumber.begin(), renumber.end(), Index{0});
  std::mt19937 rng(11);
  std::shuffle(renumber.begin(), renumber.end(), rng);
  for (std::size_t i = 0; i < renumber.size(); ++i) shuffled.positions[renumber[i]] = mesh.positions[i];
  for (Triangle& t : shuffled.triangles)
    for (Index& v : t) v = renumber[v];
  shuffled.grid_columns = shuffled.grid_rows = 0;
  for (const ClothMesh* m : {&mesh, &shuffled}) {
    const ClothTopology topo = build_topology(*m);
    std::vector<Vec3> start = m->positions;
    std::normal_distribution<float> jitter(0.0f, 0.01f);
    for (Vec3& x : start) x += Vec3(jitter(rng), jitter(rng), jitter(rng));
    start[topo.stretch.constraints[5].b] = start[topo.stretch.constraints[5].a];  // coincident ends
    std::vector<float> w(start.size(), 40.0f);
    for (Index pinned : {0u, 1u, 2u, 3u, 36u, 100u}) w[pinned] = 0.0f;  // a pinned run (a lane with no mass)
    for (const float compliance : {0.0f, 1e-6f}) {
      const float h = 0.002f, alpha_tilde = compliance / (h * h);
      for (const ConstraintGroup* g : {&topo.stretch, &topo.bending}) {
        std::vector<float> lambda0(g->constraints.size());
        std::uniform_real_distribution<float> start_lambda(-1e-3f, 1e-3f);
        for (float& l : lambda0) l = start_lambda(rng);
        std::vector<Vec3> expected = start;
        std::vector<float> expected_lambda = lambda0;
        scalar_pass(*g, expected, w, alpha_tilde, expected_lambda);
        if (compliance == 0.0f) expected_lambda = lambda0;  // PBD: the multipliers play no part and stay
        for (const int threads : {1, 2}) {
          tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
          std::vector<Vec3> p = start;
          std::vector<float> lambda = lambda0;
          PassScratch scratch;
          project_group(*g, p, w, compliance, h, lambda, scratch);
          const std::string where = std::string(m == &mesh ? "grid" : "mesh") + (g == &topo.stretch ? " stretch" : " bending") +
                                    ", compliance " + std::to_string(compliance) + ", threads " + std::to_string(threads);
          EXPECT_EQ(std::memcmp(p.data(), expected.data(), p.size() * sizeof(Vec3)), 0) << where;
          EXPECT_EQ(std::memcmp(lambda.data(), expected_lambda.data(), lambda.size() * sizeof(float)), 0) << where;
        }
      }
    }
  }
}

// max_strain runs in parallel chunks, four constraints at a time: it must find what one loop over
// the constraints finds, the first largest |length / rest - 1| and its first vertex, on any number
// of threads, with ties, constraints of no rest length and a vertex that is not finite.
TEST(Constraints, MaxStrainIsTheFirstLargestOfOneLoop) {
  GridSpec spec;  // 30,000-odd constraints: several chunks
  spec.columns = 101;
  spec.rows = 97;
  const ClothMesh mesh = make_grid(spec);
  ClothTopology topo = build_topology(mesh);
  ConstraintGroup& group = topo.stretch;
  group.constraints[3].rest = 0.0f;  // skipped
  // A tie: an interior constraint along a row, again at the end with its ends swapped (the same
  // strain, another vertex). Stretched to four times its rest length below, it is the largest
  // whatever the jitter (which stretches none past about 1.2), and its end's other constraints
  // stretch less.
  const auto along_row = std::find_if(group.constraints.begin() + 1000, group.constraints.end(),
                                      [](const DistanceConstraint& c) { return c.b == c.a + 1; });
  ASSERT_NE(along_row, group.constraints.end());
  const DistanceConstraint tied = *along_row;
  group.constraints.push_back({tied.b, tied.a, tied.rest});
  std::mt19937 rng(5);
  std::normal_distribution<float> jitter(0.0f, 0.002f);
  auto one_loop = [&](std::span<const Vec3> x) {
    StrainPeak peak;
    for (const DistanceConstraint& c : group.constraints) {
      if (c.rest <= 0.0f) continue;
      const float strain = std::abs((x[c.a] - x[c.b]).norm() / c.rest - 1.0f);
      if (strain > peak.strain) peak = {strain, c.a};
    }
    return peak;
  };
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<Vec3> x = mesh.positions;
    for (Vec3& p : x) p += Vec3(jitter(rng), jitter(rng), jitter(rng));
    if (trial == 1) x[tied.b] = x[tied.a] + (4.0f * tied.rest) * (x[tied.b] - x[tied.a]).normalized();  // the largest, twice
    if (trial == 2) x[17] = Vec3(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    const StrainPeak expected = one_loop(x);
    for (const int threads : {1, 2}) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
      const StrainPeak peak = max_strain(group, x);
      EXPECT_EQ(std::memcmp(&peak.strain, &expected.strain, sizeof(float)), 0)
          << "trial " << trial << ", threads " << threads << ": " << peak.strain << " vs " << expected.strain;
      EXPECT_EQ(peak.vertex, expected.vertex) << "trial " << trial << ", threads " << threads;
    }
    if (trial == 1) {
      EXPECT_EQ(expected.vertex, tied.a) << "the tie goes to the first";
    }
  }
}
