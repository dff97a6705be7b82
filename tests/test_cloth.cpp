// Cloth model: grid generation, shared topology (edges, bending pairs, colouring), masses, pins.
#include <drape/cloth.hpp>
#include <drape/constraints.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <set>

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
