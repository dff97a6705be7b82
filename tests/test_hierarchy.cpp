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
  for (const auto& [columns, rows] : {std::pair(33, 17), std::pair(129, 97)}) {  // solved alone, then shared
    const ClothMesh mesh = grid(columns, rows);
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
        ASSERT_LT((p[i] - before[i]).norm(), 1e-6f) << columns << " x " << rows << ", radius " << radius << ", vertex " << i;
    }
  }
}

// A uniformly stretched sheet is mostly pulled back by the coarse levels alone, and a pinned vertex
// stays where it is. (Not every edge: the coarse Gauss-Seidel lets the sheet contract about its
// centre of mass, which stretches the edges at the pinned corner. The fine pass that follows a
// solve in the stepper handles those; errors of one substep are far smaller than this.)
TEST(Hierarchy, PullsAStretchedSheetBackAndKeepsThePins) {
  for (const int n : {65, 129}) {  // solved alone, then shared
    const ClothMesh mesh = grid(n, n);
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
    EXPECT_LT(mean_strain(), 0.03) << n << " x " << n << ": measured 0.019 at both sizes";
  }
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

// A shared hierarchy runs by strips of rows and the seams between them (plan() in hierarchy.cpp).
// Its plan must do every loop of the solve once, each constraint once per pass, and the pieces of
// a phase, which threads run side by side, must share no particle: none writes a position that
// another piece reads or writes.
TEST(Hierarchy, SharedPlanDoesEachLoopOnceAndItsPiecesShareNoParticle) {
  using Kind = HierarchySolver::Task::Kind;
  struct Case {
    int columns, rows, levels;
    std::size_t phases;
  };
  // 128 x 128: strips 16 rows apart, the two finest levels by strips (2 phases a pass, 2 passes), the
  // others in one phase, and one for the fine vertices; 256 x 256: 32 rows, three levels by strips;
  // one level only: no coarser ones.
  constexpr int all = StepSettings::kHierarchyAll;
  for (const Case& c : {Case{128, 128, all, 10}, Case{121, 117, all, 10}, Case{256, 256, all, 14}, Case{401, 30, all, 1},
                        Case{128, 128, 1, 5}}) {
    const ClothTopology topo = build_topology(grid(c.columns, c.rows));
    const int iterations = 2;
    const HierarchySolver solver(topo, c.levels, iterations);
    const auto& levels = solver.hierarchy().levels;
    const std::string at = std::to_string(c.columns) + " x " + std::to_string(c.rows) + ", " +
                           std::to_string(levels.size()) + " levels";
    ASSERT_GE(levels.front().vertices.size(), 2800u) << at << ": a shared hierarchy";
    EXPECT_EQ(solver.phase_count(), c.phases) << at;
    std::vector<std::vector<int>> done(5 * levels.size());  // by kind and level: each entry's count
    for (std::size_t l = 0; l < levels.size(); ++l) {
      done[5 * l + static_cast<int>(Kind::Weights)].assign(levels[l].vertices.size(), 0);
      done[5 * l + static_cast<int>(Kind::Sides)].assign(levels[l].sides.constraints.size(), 0);
      done[5 * l + static_cast<int>(Kind::Cells)].assign(levels[l].cells.size(), 0);
      done[5 * l + static_cast<int>(Kind::Prolong)].assign(levels[l].children.size(), 0);
    }
    std::vector<int> started(topo.vertex_count, 0);
    for (std::size_t k = 0; k < solver.phase_count(); ++k) {
      const auto pieces = solver.pieces(k);
      std::vector<int> writer(topo.vertex_count, -1);  // the piece that writes p there; -2 for two
      std::vector<std::vector<Index>> reads(pieces.size());
      for (std::size_t q = 0; q < pieces.size(); ++q) {
        auto write = [&](Index v) { writer[v] = writer[v] == -1 || writer[v] == static_cast<int>(q) ? static_cast<int>(q) : -2; };
        for (const HierarchySolver::Task& t : pieces[q]) {
          const HierarchyLevel& L = levels[t.level];
          for (std::size_t j = t.begin; j != t.end; ++j) {
            if (t.kind == Kind::Start) {
              ++started[solver.starts()[j]];
              reads[q].push_back(solver.starts()[j]);
              continue;
            }
            ++done[5 * t.level + static_cast<int>(t.kind)][j];
            if (t.kind == Kind::Sides) {
              write(L.sides.constraints[j].a);
              write(L.sides.constraints[j].b);
            } else if (t.kind == Kind::Cells) {
              for (const Index v : L.cells[j].corners) write(v);
            } else if (t.kind == Kind::Prolong) {
              write(L.children[j].vertex);
              for (std::size_t i = 0; i < 4; ++i)
                if (L.children[j].weights[i] > 0.0f) reads[q].push_back(L.children[j].parents[i]);
            }
          }
        }
      }
      for (std::size_t q = 0; q < pieces.size(); ++q)
        for (const Index v : reads[q]) {
          ASSERT_NE(writer[v], -2) << at << ", phase " << k << ": vertex " << v << " written by two pieces";
          ASSERT_TRUE(writer[v] == -1 || writer[v] == static_cast<int>(q))
              << at << ", phase " << k << ": vertex " << v << " read by piece " << q << ", written by " << writer[v];
        }
      for (Index v = 0; v < topo.vertex_count; ++v) ASSERT_NE(writer[v], -2) << at << ", phase " << k << ": vertex " << v;
    }
    for (std::size_t l = 0; l < levels.size(); ++l)
      for (const Kind kind : {Kind::Weights, Kind::Sides, Kind::Cells, Kind::Prolong}) {
        const int expected = kind == Kind::Sides || kind == Kind::Cells ? iterations : 1;
        const auto& counts = done[5 * l + static_cast<int>(kind)];
        for (std::size_t j = 0; j < counts.size(); ++j)
          ASSERT_EQ(counts[j], expected) << at << ", level " << l << ", kind " << static_cast<int>(kind) << ", entry " << j;
      }
    for (const Index v : levels.front().vertices) ASSERT_EQ(started[v], 1) << at << ": the start of particle " << v;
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
