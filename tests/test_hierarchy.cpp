// The hierarchical stretch solve (include/drape/hierarchy.hpp): its levels, the invariants of one
// solve, and the hanging curtain that the plain one-pass solver stretches by a fifth.
#include <drape/hierarchy.hpp>
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>
#include <drape/stepper.hpp>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <random>

using namespace drape;

namespace {

const std::string kScenes = std::string(DRAPE_SOURCE_DIR) + "/scenes/";

ClothMesh grid(int columns, int rows) {
  GridSpec spec;
  spec.columns = columns;
  spec.rows = rows;
  spec.size = Vec2(1.0f, 0.5f);
  return make_grid(spec);
}

/// A 64 x 64 sheet, 1 m x 1 m, hanging in the xy plane from its pinned top row: nothing to touch.
io::Scene curtain(std::vector<std::string> overrides) {
  std::vector<std::string> all = {"cloth.resolution=64", "cloth.translation=[0,0.5,0]",
                                  "cloth.rotation={\"axis\":[1,0,0],\"degrees\":90}",
                                  "cloth.pins=[\"row:first\"]", "solids=[]"};
  all.insert(all.end(), overrides.begin(), overrides.end());
  return io::load_scene(kScenes + "plane.json", all);
}

}  // namespace

TEST(Hierarchy, LevelsHalveTheGridAndKeepTheLastRowAndColumn) {
  const ClothTopology topo = build_topology(grid(64, 33));
  const Hierarchy h = build_hierarchy(topo, StepSettings::kHierarchyAll);
  // Rows 0..32: stride 2 keeps 17, 4 keeps 9, 8 keeps 5 and 16 would keep 3 (< 4): three levels.
  ASSERT_EQ(h.levels.size(), 3u);
  for (std::size_t l = 0; l < h.levels.size(); ++l) {
    const HierarchyLevel& L = h.levels[l];
    const int stride = 2 << l;
    EXPECT_EQ(L.stride, stride);
    const std::size_t rows = 32 / stride + 1, cols = 63 / stride + 2;  // 63 is no multiple: the last is added
    EXPECT_EQ(L.vertices.size(), rows * cols) << "level " << l;
    EXPECT_EQ(L.vertices.back(), static_cast<Index>(64 * 33 - 1)) << "the last vertex is in every level";
    // Each child's weights are a partition of unity over its parents.
    for (const HierarchyLevel::Child& c : L.children) {
      float sum = 0.0f;
      for (float w : c.weights) sum += w;
      ASSERT_NEAR(sum, 1.0f, 1e-6f) << "level " << l << " child " << c.vertex;
    }
  }
  // The finest level's children are every fine vertex it lacks.
  EXPECT_EQ(h.levels[0].children.size() + h.levels[0].vertices.size(), topo.vertex_count);
  EXPECT_EQ(build_hierarchy(topo, 2).levels.size(), 2u) << "max_levels caps the count";
  EXPECT_TRUE(build_hierarchy(topo, 0).empty());
}

TEST(Hierarchy, NoneForAMeshThatIsNotAGrid) {
  ClothMesh mesh = grid(8, 8);
  mesh.grid_columns = mesh.grid_rows = 0;  // the same triangles, read as a general mesh
  EXPECT_TRUE(build_hierarchy(build_topology(mesh), StepSettings::kHierarchyAll).empty());
  // A grid of vertices with other diagonals is not make_grid's sheet either.
  ClothMesh flipped = grid(8, 8);
  for (Triangle& t : flipped.triangles) std::swap(t[1], t[2]);  // same edges: still a grid
  EXPECT_FALSE(build_hierarchy(build_topology(flipped), StepSettings::kHierarchyAll).empty());
  ClothMesh other = grid(8, 8);
  other.triangles.clear();
  for (int r = 0; r + 1 < 8; ++r)
    for (int c = 0; c + 1 < 8; ++c) {
      const Index a = static_cast<Index>(r * 8 + c), b = a + 1, d = a + 8, e = a + 9;
      other.triangles.push_back({a, d, b});  // every cell split along the same diagonal
      other.triangles.push_back({b, d, e});
    }
  EXPECT_TRUE(build_hierarchy(build_topology(other), StepSettings::kHierarchyAll).empty());
}

// Coarse constraints bound the distance of points of an inextensible sheet by their rest distance:
// at rest and after an isometric bend they are all satisfied, so a solve moves nothing.
TEST(Hierarchy, LeavesAnInextensibleSheetAlone) {
  const ClothMesh mesh = grid(33, 17);
  const ClothTopology topo = build_topology(mesh);
  HierarchySolver solver(topo, StepSettings::kHierarchyAll, 2);
  ASSERT_FALSE(solver.empty());
  const std::vector<float> inv_mass(topo.vertex_count, 1.0f);
  for (const float radius : {0.0f, 0.3f}) {  // flat, then rolled around the z axis: lengths kept
    std::vector<Vec3> p = mesh.positions;
    for (std::size_t i = 0; radius > 0.0f && i < p.size(); ++i) {
      const Vec3& x = mesh.positions[i];
      const float angle = x.x() / radius;
      p[i] = Vec3(radius * std::sin(angle), radius * (1.0f - std::cos(angle)), x.z());
    }
    const std::vector<Vec3> before = p;
    solver.solve(p, inv_mass);
    for (std::size_t i = 0; i < p.size(); ++i)
      ASSERT_LT((p[i] - before[i]).norm(), 1e-6f) << "radius " << radius << ", vertex " << i;
  }
}

// A uniformly stretched sheet is mostly pulled back by the coarse levels alone, and a pinned vertex
// stays where it is. (Not every edge: the coarse Gauss-Seidel lets the sheet contract about its
// centre of mass, which stretches the edges at the pinned corner. The fine pass that follows a
// solve in the stepper handles those; errors of one substep are far smaller than this.)
TEST(Hierarchy, PullsAStretchedSheetBackAndKeepsThePins) {
  const ClothMesh mesh = grid(65, 65);
  const ClothTopology topo = build_topology(mesh);
  HierarchySolver solver(topo, StepSettings::kHierarchyAll, 4);
  std::vector<float> inv_mass(topo.vertex_count, 1.0f);
  inv_mass[0] = 0.0f;
  std::vector<Vec3> p = mesh.positions;
  for (Vec3& x : p) x = mesh.positions[0] + 1.1f * (x - mesh.positions[0]);  // 10% longer, about vertex 0
  auto mean_strain = [&] {
    double sum = 0.0;
    for (const DistanceConstraint& c : topo.stretch.constraints) sum += std::abs((p[c.a] - p[c.b]).norm() / c.rest - 1.0f);
    return sum / static_cast<double>(topo.stretch.constraints.size());
  };
  ASSERT_NEAR(mean_strain(), 0.1, 1e-4);
  solver.solve(p, inv_mass);
  EXPECT_EQ(p[0], mesh.positions[0]);
  EXPECT_LT(mean_strain(), 0.03) << "measured 0.019";
}

// The problem the hierarchy is for: with one Gauss-Seidel pass per substep, a hanging 64 x 64
// curtain stretches by about 22% (the support of the pinned row reaches its lower rows only over
// many substeps); with the hierarchy, by 0.03% (measured 0.217 and 3.1e-4, release build).
TEST(Hierarchy, HangingCurtainStaysInextensible) {
  const io::RunResult plain = io::run_scene(curtain({"hierarchy_levels=0"}), {});
  const io::RunResult hierarchy = io::run_scene(curtain({"hierarchy_levels=auto", "method=stable"}), {});
  EXPECT_GT(plain.metrics.max_strain, 0.1f) << "the scene must exercise the difference";
  EXPECT_LT(hierarchy.metrics.max_strain, 0.005f) << "plain " << plain.metrics.max_strain;
  EXPECT_EQ(hierarchy.summary["hierarchy_levels"], 4);
}

TEST(Hierarchy, SameResultForAnyThreadCount) {
  const io::Scene s = curtain({"hierarchy_levels=auto", "method=stable", "duration=0.5"});
  io::RunOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const io::RunResult a = io::run_scene(s, one), b = io::run_scene(s, two);
  ASSERT_EQ(a.summary["hierarchy_levels"], 4);
  ASSERT_EQ(a.substeps.size(), b.substeps.size());
  for (std::size_t k = 0; k < a.substeps.size(); ++k) {
    ASSERT_EQ(a.substeps[k].centre_y, b.substeps[k].centre_y) << "substep " << k;
    ASSERT_EQ(a.substeps[k].mean_displacement, b.substeps[k].mean_displacement) << "substep " << k;
  }
  EXPECT_EQ(a.metrics.max_strain, b.metrics.max_strain);
}

// A hierarchy as small as the curtain's is solved on the calling thread whatever the thread
// count; one whose finest level holds thousands of particles shares its loops among the threads
// (parallel_phases). That one too must end where one thread leaves it, to the bit.
TEST(Hierarchy, LargeSolveSameForAnyThreadCount) {
  const ClothMesh mesh = grid(121, 117);  // finest level 61 x 59 particles
  const ClothTopology topo = build_topology(mesh);
  HierarchySolver solver(topo, StepSettings::kHierarchyAll, 2);
  std::vector<float> inv_mass(topo.vertex_count, 1.0f);
  inv_mass[0] = inv_mass[500] = 0.0f;
  std::mt19937 rng(7);
  std::normal_distribution<float> jitter(0.0f, 0.01f);
  std::vector<Vec3> start = mesh.positions;
  for (Vec3& x : start) x = 1.05f * x + Vec3(jitter(rng), jitter(rng), jitter(rng));
  std::vector<Vec3> expected;
  for (const int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
    std::vector<Vec3> p = start;
    for (int solve = 0; solve < 3; ++solve) solver.solve(p, inv_mass);
    if (expected.empty()) {
      expected = p;
      EXPECT_NE(std::memcmp(p.data(), start.data(), p.size() * sizeof(Vec3)), 0) << "the solve must move the sheet";
    } else {
      EXPECT_EQ(std::memcmp(p.data(), expected.data(), p.size() * sizeof(Vec3)), 0) << threads << " threads";
    }
  }
}

TEST(Hierarchy, AutoIsOnForStableOnly) {
  StepSettings s;
  ASSERT_EQ(s.hierarchy_levels, StepSettings::kHierarchyAuto);
  for (const ResponseMethod m : all_response_methods()) {
    s.method = m;
    EXPECT_EQ(s.hierarchy_levels_in_use(), m == ResponseMethod::Stable ? StepSettings::kHierarchyAll : 0)
        << to_string(m);
  }
  s.hierarchy_levels = 0;
  EXPECT_EQ(s.hierarchy_levels_in_use(), 0);
}
