// Mesh solids: level sets built with OpenVDB against brute-force distances to the triangles, the
// field beyond the narrow band, open meshes, the cache, .vdb files, and the drape sdf command.
#include <drape/io/level_set.hpp>
#include <drape/io/scene.hpp>
#include <drape/contact_search.hpp>

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <random>

using namespace drape;
namespace fs = std::filesystem;

namespace {

const fs::path kMeshes = fs::path(DRAPE_SHARED_DIR) / "meshes";

/// A fresh folder for this test, removed at the end.
class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("drape_test_level_set_" + std::to_string(::getpid()) + "_" +
                                                 ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

/// spot.obj's vertices where the `mesh` scene's fit (0.5 m across, centred) and `placed` put them:
/// the reference, computed apart from the scene loader, that the placement tests compare with.
std::vector<Vec3> fitted_spot(const Transform& placed) {
  const io::SolidMesh spot = io::read_solid_mesh(kMeshes / "spot.obj");
  const io::Bounds b = io::bounds_of(spot.positions);
  const float scale = 0.5f / b.size().maxCoeff();
  std::vector<Vec3> world;
  for (const Vec3& p : spot.positions) world.push_back(placed.to_world(scale * (p - b.center())));
  return world;
}

float brute_force_distance(const io::SolidMesh& mesh, const Vec3& q) {
  float best = std::numeric_limits<float>::max();
  Vec3 bary;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 p = closest_point_on_triangle(q, mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]], bary);
    best = std::min(best, (p - q).squaredNorm());
  }
  return std::sqrt(best);
}

struct Built {
  io::SolidMesh mesh;
  io::LevelSetResult level_set;
};

Built build(const std::string& name, float voxels_across, bool fill = false) {
  Built b{io::read_solid_mesh(kMeshes / name), {}};
  io::check_closed(b.mesh, kMeshes / name, io::SignMode::Signed, fill);
  io::LevelSetSpec spec;
  spec.voxel = io::bounds_of(b.mesh.positions).size().maxCoeff() / voxels_across;
  b.level_set = io::build_level_set(b.mesh, spec);
  return b;
}

/// Random points within `reach` of the surface: a point of a random triangle, moved along its normal.
void expect_matches_brute_force(const Built& b, float reach) {
  const LevelSetGrid& grid = *b.level_set.level_set.grid;
  const float voxel = grid.voxel();
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::size_t> pick(0, b.mesh.triangles.size() - 1);
  std::uniform_real_distribution<float> u(0.0f, 1.0f), offset(-reach, reach);
  int signed_checks = 0;
  for (int k = 0; k < 300; ++k) {
    const Triangle& t = b.mesh.triangles[pick(rng)];
    const Vec3 &a = b.mesh.positions[t[0]], &p1 = b.mesh.positions[t[1]], &p2 = b.mesh.positions[t[2]];
    float s = u(rng), r = u(rng);
    if (s + r > 1.0f) s = 1.0f - s, r = 1.0f - r;
    const Vec3 normal = (p1 - a).cross(p2 - a).normalized();
    const float o = offset(rng);
    const Vec3 x = a + s * (p1 - a) + r * (p2 - a) + o * normal;
    const float exact = brute_force_distance(b.mesh, x);
    const SdfSample sample = grid.sample(x);
    ASSERT_NEAR(std::abs(sample.phi), exact, voxel) << "x = " << x.transpose() << ", offset " << o;
    ASSERT_NEAR(sample.grad.norm(), 1.0f, 1e-4f);
    // Off the surface by more than a voxel, the sign is the side of the triangle the point left
    // by, unless another part of the surface is nearer than that side's.
    if (exact > 1.5f * voxel && exact > 0.9f * std::abs(o)) {
      ++signed_checks;
      ASSERT_EQ(sample.phi < 0.0f, o < 0.0f) << "x = " << x.transpose() << ", offset " << o << ", phi " << sample.phi;
    }
  }
  EXPECT_GT(signed_checks, 50);
}

}  // namespace

TEST(LevelSet, SpotMatchesTheDistanceToItsTriangles) {
  const Built spot = build("spot.obj", 96.0f);
  expect_matches_brute_force(spot, 4.0f * spot.level_set.level_set.grid->voxel());
}

TEST(LevelSet, BunnyWithCappedHolesMatchesTheDistanceToItsTriangles) {
  const Built bunny = build("stanford-bunny.obj", 64.0f, true);
  expect_matches_brute_force(bunny, 4.0f * bunny.level_set.level_set.grid->voxel());
}

// Beyond the band the field is a lower bound of the distance with a unit gradient pointing away
// from the solid: a clamped value with a zero gradient would let cloth sink through unnoticed.
TEST(LevelSet, BeyondTheBandPhiBoundsTheDistanceAndPointsOutwards) {
  const Built spot = build("spot.obj", 48.0f);
  const LevelSetGrid& grid = *spot.level_set.level_set.grid;
  const io::Bounds bounds = io::bounds_of(spot.mesh.positions);
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (int k = 0; k < 200; ++k) {
    const Vec3 direction = Vec3(n(rng), n(rng), n(rng)).normalized();
    const float distance = (0.6f + 0.1f * static_cast<float>(k % 20)) * bounds.size().maxCoeff();
    const Vec3 x = bounds.center() + distance * direction;
    const SdfSample s = grid.sample(x);
    const float exact = brute_force_distance(spot.mesh, x);
    ASSERT_GT(s.phi, 0.0f);
    ASSERT_LE(s.phi, exact + grid.voxel()) << "x = " << x.transpose();
    ASSERT_NEAR(s.grad.norm(), 1.0f, 1e-5f);
    ASSERT_GT(s.grad.dot(x - bounds.center()), 0.0f) << "x = " << x.transpose();
  }
  // Deep inside, the whole interior has distances: the centre of the body is well inside.
  const SdfSample centre = grid.sample(bounds.center());
  EXPECT_LT(centre.phi, -5.0f * grid.voxel());
  EXPECT_NEAR(centre.grad.norm(), 1.0f, 1e-4f);
}

TEST(LevelSet, OpenTeapotIsRefusedNamingTheFileAndItsOpenEdges) {
  const fs::path teapot = kMeshes / "teapot.obj";
  try {
    io::load_scene(fs::path(DRAPE_SOURCE_DIR) / "scenes/mesh.json", {"solids.0.file=" + teapot.string()});
    FAIL() << "the open teapot was accepted";
  } catch (const io::SceneError& e) {
    EXPECT_EQ(e.path(), "solids.0.file");
    const std::string what = e.what();
    EXPECT_NE(what.find(teapot.string() + " is not closed: 160 open edges"), std::string::npos) << what;
    EXPECT_NE(what.find("\"holes\": \"fill\""), std::string::npos) << what;
  }
  io::SolidMesh mesh = io::read_solid_mesh(teapot);
  EXPECT_THROW(io::check_closed(mesh, teapot, io::SignMode::Signed, false), io::OpenMeshError);
  EXPECT_EQ(io::open_edges(mesh).edges, 160u);
}

TEST(LevelSet, UnsignedShellOfAnOpenMesh) {
  io::SolidMesh teapot = io::read_solid_mesh(kMeshes / "teapot.obj");
  io::LevelSetSpec spec;
  spec.voxel = 0.05f;
  spec.sign = io::SignMode::Unsigned;
  spec.thickness = 0.2f;
  const io::LevelSetResult r = io::build_level_set(teapot, spec);
  for (std::size_t k = 0; k < teapot.positions.size(); k += 97) {
    const Vec3& p = teapot.positions[k];
    EXPECT_NEAR(r.level_set.grid->sample(p).phi, -0.1f, 0.5f * spec.voxel) << "on the surface, at " << p.transpose();
  }
}

TEST(LevelSet, CacheAndVdbFilesGiveTheSameField) {
  const TempDir dir;
  io::SolidMesh spot = io::read_solid_mesh(kMeshes / "spot.obj");
  io::LevelSetSpec spec;
  spec.voxel = 0.04f;
  const io::LevelSetResult first = io::cached_level_set(spot, spec, dir.path());
  EXPECT_FALSE(first.from_cache);
  ASSERT_TRUE(fs::exists(first.cache_file));
  const io::LevelSetResult second = io::cached_level_set(spot, spec, dir.path());
  EXPECT_TRUE(second.from_cache);
  EXPECT_EQ(second.cache_file, first.cache_file);
  spec.voxel = 0.05f;  // another voxel size is another entry
  EXPECT_FALSE(io::cached_level_set(spot, spec, dir.path()).from_cache);

  const fs::path vdb = dir.path() / "spot.vdb";
  spec.voxel = 0.04f;
  io::build_level_set(spot, spec, vdb);
  const io::LevelSetResult read = io::read_level_set(vdb);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.2f, 1.2f);
  for (int k = 0; k < 500; ++k) {
    const Vec3 x(u(rng), u(rng), u(rng));
    const SdfSample a = first.level_set.grid->sample(x), b = second.level_set.grid->sample(x),
                    c = read.level_set.grid->sample(x);
    ASSERT_EQ(a.phi, b.phi);
    ASSERT_EQ(a.phi, c.phi);
    ASSERT_EQ(a.grad, c.grad);
  }
  EXPECT_THROW(io::read_level_set(kMeshes / "spot.obj"), io::MeshError);
}

// SCENES.md's `mesh` scene starts the sheet 0.3 m above the mesh's top, whichever mesh is named:
// `cloth.above` measures from the highest vertex of the fitted, rotated mesh.
TEST(LevelSet, SheetStartsAboveTheTopOfWhicheverMeshIsNamed) {
  setenv("DRAPE_CACHE_DIR", "", 1);
  const io::Scene s = io::load_scene(fs::path(DRAPE_SOURCE_DIR) / "scenes/mesh.json",
                                     {"solids.0.file=" + (kMeshes / "spot.obj").string(), "solids.0.voxel=0.01",
                                      "solids.0.rotation={\"axis\": [0, 0, 1], \"degrees\": 90}"});
  const float top = io::bounds_of(fitted_spot(s.solids.at(0).shape.transform)).upper.y();
  // Lying on its side spot stands 0.27 m tall, not the 0.5 m of its longest side.
  EXPECT_NEAR(top, 0.2745f, 1e-3f);
  for (const Vec3& x : s.cloth.positions) ASSERT_NEAR(x.y(), top + 0.3f, 1e-5f) << "a flat sheet 0.3 m above the top";
}

TEST(LevelSet, MeshSolidFitsAndRestsOnTheGround) {
  setenv("DRAPE_CACHE_DIR", "", 1);  // no cache: this test must not depend on one
  const io::Scene s = io::load_scene(fs::path(DRAPE_SOURCE_DIR) / "scenes/mesh.json",
                                     {"solids.0.file=" + (kMeshes / "spot.obj").string(), "solids.0.voxel=0.01",
                                      "solids.0.rotation={\"axis\": [0, 1, 0], \"degrees\": 90}"});
  ASSERT_EQ(s.solids.size(), 1u);
  ASSERT_FALSE(s.notes.empty());
  EXPECT_NE(s.notes[0].find("5856 triangles, closed"), std::string::npos) << s.notes[0];
  const Shape& shape = s.solids[0].shape;
  // Resting on y = 0: just above the ground is outside, just below the lowest point is not inside.
  const std::vector<Vec3> spot = fitted_spot(shape.transform);
  EXPECT_NEAR(io::bounds_of(spot).lower.y(), 0.0f, 1e-5f);
  for (const Vec3& world : spot) ASSERT_NEAR(shape.phi(world), 0.0f, 0.01f);
}
