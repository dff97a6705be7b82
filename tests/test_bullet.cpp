// The Bullet comparison (drape/bullet/bullet_cloth.hpp): the cloth Bullet is given is drape's, its
// solids are the scene's, and the figures it reports are the METRICS.md ones, checked against
// analytic answers on small sheets.
#include <drape/bullet/bullet_cloth.hpp>
#include <drape/io/scene.hpp>

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

using namespace drape;

namespace {

io::Scene scene(const std::string& name, std::vector<std::string> overrides) {
  return io::load_scene(drape_test::kScenes + name + ".json", overrides);
}

void run_for(bullet::BulletCloth& cloth, const io::Scene& s, double seconds) {
  const long substeps = std::lround(seconds / static_cast<double>(s.step.substep_dt()));
  for (long k = 0; k < substeps; ++k) cloth.substep();
}

Vec3 centroid(std::span<const Vec3> x) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : x) c += p;
  return c / static_cast<float>(x.size());
}

}  // namespace

TEST(BulletCloth, FreeFallMatchesTheAnalyticTrajectoryVertexByVertex) {
  const io::Scene s = scene("plane", {"solids=[]", "cloth.resolution=16", "cloth.velocity=[0.3,2.0,0]"});
  bullet::BulletCloth cloth(s);
  ASSERT_EQ(cloth.positions().size(), s.cloth.positions.size());
  run_for(cloth, s, 0.5);
  ASSERT_NEAR(cloth.time(), 0.5, 1e-6);
  // Released as drape releases (the leapfrog start), Bullet's symplectic Euler is exact too:
  // x0 + v0 t + g t^2 / 2 for each vertex, in drape's order.
  const float t = 0.5f;
  for (std::size_t i = 0; i < s.cloth.positions.size(); ++i) {
    const Vec3 expected = s.cloth.positions[i] + s.initial_velocity * t + 0.5f * s.step.gravity * t * t;
    // Bullet keeps no velocity of its own between substeps (v = (x - q) / h), so the float
    // rounding of each displacement carries on into the next: a fraction of a millimetre.
    ASSERT_LT((cloth.positions()[i] - expected).norm(), 5e-4f) << "vertex " << i;
    ASSERT_LT((cloth.velocities()[i] - (s.initial_velocity + s.step.gravity * (t - 0.5f * s.step.substep_dt()))).norm(),
              1e-3f)
        << "vertex " << i;
  }
  EXPECT_EQ(cloth.contacts(), 0u);
}

TEST(BulletCloth, PinnedVerticesStay) {
  const io::Scene s = scene("plane", {"solids=[]", "cloth.resolution=16", R"(cloth.pins=["corners"])"});
  ASSERT_EQ(s.pins.size(), 4u);
  bullet::BulletCloth cloth(s);
  run_for(cloth, s, 0.2);
  for (const Index pin : s.pins) EXPECT_EQ(cloth.positions()[pin], s.cloth.positions[pin]) << "pin " << pin;
  EXPECT_LT(centroid(cloth.positions()).y(), 0.25f) << "the rest of the sheet falls";
}

TEST(BulletCloth, SheetLandsOnThePlaneAndRestsAtTheContactThickness) {
  const io::Scene s = scene("plane", {"cloth.resolution=16", "duration=1.0"});
  bullet::BulletCloth cloth(s);
  run_for(cloth, s, 1.0);
  const float thickness = s.step.contact.thickness;
  for (std::size_t i = 0; i < s.cloth.positions.size(); ++i) {
    const Vec3& x = cloth.positions()[i];
    ASSERT_NEAR(x.y(), thickness, 0.5f * thickness) << "vertex " << i;
    // Frictionless and symmetric: it lands where it fell, in the same order.
    ASSERT_LT(Vec2(x.x() - s.cloth.positions[i].x(), x.z() - s.cloth.positions[i].z()).norm(), 2e-3f)
        << "vertex " << i;
  }
  EXPECT_GT(cloth.contacts(), s.cloth.positions.size() * 9 / 10) << "the sheet rests on the plane";

  const bullet::BulletRun run = bullet::run_bullet(s);
  ASSERT_EQ(run.frame_ms.size(), 100u);
  EXPECT_GT(run.ms_per_frame, 0.0);
  EXPECT_TRUE(std::isfinite(run.metrics.max_penetration));
  EXPECT_LT(run.metrics.max_penetration, 1e-3f);
  EXPECT_LT(run.metrics.max_strain, 0.05f);
}

TEST(BulletCloth, FrictionlessInclineSlidesAtGSinTheta) {
  const io::Scene s = scene("incline", {"cloth.resolution=16", "duration=1.5"});
  const bullet::BulletRun run = bullet::run_bullet(s);
  ASSERT_TRUE(run.metrics.slide_accel_ratio.has_value());
  EXPECT_NEAR(*run.metrics.slide_accel_ratio, 1.0f, 0.05f) << "slide_accel " << *run.metrics.slide_accel;
}

TEST(BulletCloth, CoulombFrictionAboveTanThetaHoldsTheSheetOnTheIncline) {
  // mu = 0.7 > tan 30 deg = 0.577: static friction holds; Bullet's default kDF of 0.2 would not.
  const io::Scene s = scene("incline", {"cloth.resolution=16", "solids.0.friction=0.7"});
  bullet::BulletCloth cloth(s);
  run_for(cloth, s, 0.2);
  const Vec3 settled = centroid(cloth.positions());
  run_for(cloth, s, 1.0);
  const Vec3 downhill(0.8660254f, -0.5f, 0.0f);
  EXPECT_LT(std::abs((centroid(cloth.positions()) - settled).dot(downhill)), 0.01f);
}

TEST(BulletCloth, SheetDrapesOverTheSphereAndItsPenetrationIsReported) {
  const io::Scene s = scene("sphere", {"cloth.resolution=16", "duration=2.0"});
  bullet::BulletCloth cloth(s);
  run_for(cloth, s, 2.0);
  // mu = 0.5 holds the middle of the sheet on the cap of the sphere while the rest hangs down.
  const Vec3 centre = cloth.positions()[build_topology(s.cloth).center_vertex];
  EXPECT_LT(Vec2(centre.x(), centre.z()).norm(), 0.08f) << centre.transpose();
  EXPECT_NEAR(centre.norm(), 0.25f, 0.015f) << centre.transpose();
  for (const Index corner : grid_region(s.cloth, "corners")) EXPECT_LT(cloth.positions()[corner].y(), 0.1f);
  // The hanging sheet's links pull the cap into the sphere after the contacts are solved (Bullet
  // solves contacts first), which only recovers 10% a substep: a penetration of millimetres that
  // the METRICS.md figure reports.
  const bullet::BulletRun run = bullet::run_bullet(s);
  EXPECT_GT(run.metrics.max_penetration, 1e-3f);
  EXPECT_LT(run.metrics.max_penetration, 0.03f);
  EXPECT_GT(run.metrics.jitter_samples, 0u);
}

// Bullet's convex shapes carry a collision margin around a smaller core (4 cm by default), which
// rounds edges and corners: each solid must come out the scene's shape, its edges included.
namespace {
struct SolidCase {
  std::string name, json;
};
void PrintTo(const SolidCase& c, std::ostream* out) { *out << c.json; }
}  // namespace

class BulletSolid : public ::testing::TestWithParam<SolidCase> {};

TEST_P(BulletSolid, BulletsDistanceIsTheScenesSignedDistance) {
  const io::Scene s = scene("plane", {"cloth.resolution=2", "solids=[" + GetParam().json + "]"});
  const bullet::BulletCloth cloth(s);
  // Points within 5 cm of the surface, from a box around the solid that holds its edges and corners.
  std::uint32_t seed = 12345;
  auto uniform = [&] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<float>(seed >> 8) / static_cast<float>(1u << 24) * 0.8f - 0.4f;
  };
  int outside = 0, inside = 0, epa_failed = 0;
  for (int k = 0; k < 40000 && outside + inside + epa_failed < 4000; ++k) {
    const Vec3 x(uniform(), uniform(), uniform());
    const float phi = sample_solids(s.solids, x).phi;
    if (std::abs(phi) > 0.05f) continue;
    const float bullet = cloth.solid_distance(0, x);
    // Outside, GJK is exact to its tolerance, tenths of a millimetre on a curved solid; inside,
    // Bullet's EPA converges to a millimetre or so on curved and large solids. A margin left at
    // its default would be a centimetre and more off at the edges.
    if (phi >= 0.0f) {
      ++outside;
      ASSERT_NEAR(bullet, phi, 5e-4f) << "at " << x.transpose();
    } else if (bullet == std::numeric_limits<float>::max()) {
      ++epa_failed;  // EPA gave up, as it now and then does right under the surface
    } else {
      ++inside;
      ASSERT_NEAR(bullet, phi, 5e-3f) << "at " << x.transpose();
    }
  }
  EXPECT_GT(outside, 200);
  EXPECT_GT(inside, 200);
  EXPECT_LE(epa_failed, inside / 100);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, BulletSolid,
    ::testing::Values(
        SolidCase{"TiltedBox", R"({"type":"box","size":[0.6,0.1,0.4],"rotation":{"axis":[1,1,0],"degrees":30},"translation":[0.02,-0.05,0]})"},
        SolidCase{"RoundedBox", R"({"type":"rounded_box","size":[0.6,0.2,0.4],"radius":0.05,"rotation":{"axis":[0,0,1],"degrees":45}})"},
        SolidCase{"Cylinder", R"({"type":"cylinder","radius":0.2,"height":0.3,"rotation":{"axis":[1,0,0],"degrees":45}})"},
        SolidCase{"Capsule", R"({"type":"capsule","radius":0.1,"length":0.4,"rotation":{"axis":[0,0,1],"degrees":60}})"},
        SolidCase{"Sphere", R"({"type":"sphere","radius":0.2,"translation":[0.05,0,-0.05]})"},
        SolidCase{"ScaledBox", R"({"type":"box","size":[0.2,0.1,0.3],"translation":[0,-0.05,0],"scale":2})"},
        SolidCase{"TiltedPlane", R"({"type":"plane","normal":[0.5,0.8660254,0],"offset":-0.1,"translation":[0,0.1,0]})"}),
    [](const ::testing::TestParamInfo<SolidCase>& param) { return param.param.name; });

TEST(BulletCloth, RefusesWhatBulletCannotBeGivenNamingTheSolid) {
  auto refusal = [](const io::Scene& s) {
    try {
      bullet::BulletCloth cloth(s);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const std::string torus = refusal(scene(
      "plane", {R"(solids=[{"type":"torus","name":"ring","major_radius":0.3,"minor_radius":0.1}])"}));
  EXPECT_NE(torus.find("'ring'"), std::string::npos) << torus;
  EXPECT_NE(torus.find("torus"), std::string::npos) << torus;
  std::vector<std::string> knot = drape_test::overrides_for_this_build("mesh");  // the torus knot the build writes
  knot.push_back("cloth.resolution=4");
  const std::string mesh = refusal(scene("mesh", knot));
  EXPECT_NE(mesh.find("'mesh'"), std::string::npos) << mesh;
  EXPECT_NE(mesh.find("triangle meshes"), std::string::npos) << mesh;
  const std::string moving = refusal(scene("turntable", {}));
  EXPECT_NE(moving.find("'turntable'"), std::string::npos) << moving;
  EXPECT_NE(moving.find("moves"), std::string::npos) << moving;
}
