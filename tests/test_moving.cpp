// Moving solids and mesh solids in whole runs: keyframes, contacts relative to a moving surface
// (turntable, rising plane), and sheets draped over scanned and modelled meshes.
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>
#include <drape/level_set.hpp>
#include <drape/stepper.hpp>

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdlib>

using namespace drape;
namespace fs = std::filesystem;

namespace {

const fs::path kScenes = fs::path(DRAPE_SOURCE_DIR) / "scenes";
const fs::path kMeshes = fs::path(DRAPE_SHARED_DIR) / "meshes";
constexpr float kPi = 3.14159265358979f;

io::Scene scene(const std::string& name, std::vector<std::string> overrides = {}) {
  // Level sets built by one test process are read by the next from the build tree's cache.
  setenv("DRAPE_CACHE_DIR", DRAPE_BINARY_DIR "/test-cache", 1);
  return io::load_scene(kScenes / (name + ".json"), overrides);
}

/// The sheet's angular velocity about the vertical axis through `axis_point`: the rigid rotation
/// rate that best fits its velocities, sum (r x v).y / sum |r_xz|^2.
float spin_rate(const ClothState& s, const Vec3& axis_point) {
  double moment = 0.0, inertia = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3 r = s.x[i] - axis_point;
    moment += r.z() * s.v[i].x() - r.x() * s.v[i].z();
    inertia += r.x() * r.x() + r.z() * r.z();
  }
  return static_cast<float>(moment / inertia);
}

}  // namespace

TEST(Motion, KeyframesInterpolateAndHold) {
  Motion m;
  m.keyframes = {{1.0, Vec3(0, 0, 0), Quat::Identity()},
                 {3.0, Vec3(2, 0, 0), axis_angle_degrees(Vec3::UnitY(), 90.0f)}};
  const RigidOffset before = m.at(0.5), middle = m.at(2.0), after = m.at(4.0);
  EXPECT_TRUE(before.translation.isZero());
  EXPECT_TRUE(before.velocity.linear.isZero());
  EXPECT_TRUE(middle.translation.isApprox(Vec3(1, 0, 0)));
  EXPECT_TRUE(middle.rotation.isApprox(axis_angle_degrees(Vec3::UnitY(), 45.0f), 1e-5f));
  EXPECT_TRUE(middle.velocity.linear.isApprox(Vec3(1, 0, 0)));
  EXPECT_TRUE(middle.velocity.angular.isApprox(Vec3(0, 0.25f * kPi, 0), 1e-5f));
  EXPECT_TRUE(after.translation.isApprox(Vec3(2, 0, 0)));
  EXPECT_TRUE(after.velocity.angular.isZero());

  Motion spin;
  spin.velocity = Vec3(0, 1, 0);
  spin.angular_velocity = Vec3(0, kPi, 0);
  Solid solid{"s", {Sphere{0.1f}, {}}, 0.0f, spin};
  Transform rest;
  rest.translation = Vec3(1, 0, 0);
  place_at(solid, rest, 0.5);
  EXPECT_TRUE(solid.shape.transform.translation.isApprox(Vec3(1, 0.5f, 0)));
  EXPECT_TRUE(solid.shape.transform.rotation.isApprox(axis_angle_degrees(Vec3::UnitY(), 90.0f), 1e-5f));
  // A point 1 m from the axis in +x moves at (0, 1, -pi): linear plus omega x r.
  EXPECT_TRUE(solid.surface_velocity(Vec3(2, 0.5f, 0)).isApprox(Vec3(0, 1, -kPi), 1e-5f));
}

TEST(Motion, ResponseIsRelativeToTheSurface) {
  // A vertex resting on a surface that moves at u keeps u: no normal velocity relative to it, and
  // friction acts on the tangential velocity relative to it.
  VertexCorrection c;
  c.dp = Vec3(0, 0.002f, 0);
  c.normal = Vec3::UnitY();
  c.contributions = 1;
  c.friction = 10.0f;  // sticks
  c.surface_velocity = Vec3(0.5f, 0.3f, 0);
  std::vector<Vec3> v{Vec3(0, -1, 0)};
  apply_response(ResponseMethod::Proposed, 0.002f, std::span<const VertexCorrection>(&c, 1), v);
  EXPECT_TRUE(v[0].isApprox(Vec3(0.5f, 0.3f + 1.0f, 0))) << v[0].transpose();
}

TEST(Turntable, SheetTurnsWithTheTurntable) {
  const io::Scene s = scene("turntable");
  const ClothTopology topology = build_topology(s.cloth);
  ClothState state = make_state(s.cloth, s.mass, s.pins);
  release(state, s.initial_velocity, s.step);
  Stepper stepper(topology, s.solids, s.step);
  const float table = s.solids[0].motion.angular_velocity.y();
  ASSERT_NEAR(table, 60.0f * kPi / 180.0f, 1e-6f);
  for (int frame = 0; frame < 100; ++frame) stepper.frame(state);  // lands at once, spins up by 1 s
  const float sheet = spin_rate(state, Vec3::Zero());
  EXPECT_NEAR(sheet, table, 0.05f * table) << "sheet " << sheet << " rad/s, turntable " << table << " rad/s";
  for (std::size_t i = 0; i < state.size(); ++i) ASSERT_GT(state.x[i].y(), -1e-3f) << "vertex " << i;
}

TEST(RisingPlane, CarriesTheSheetWithoutSinkingIn) {
  const io::RunResult r = io::run_scene(scene("rising_plane"), {});
  EXPECT_LT(r.metrics.max_penetration, 1e-3f) << "max_penetration " << r.metrics.max_penetration << " m";
  // At 3 s the plane is at y = 0.6 and the sheet rests on it.
  EXPECT_NEAR(r.substeps.back().centre_y, 0.6f, 0.005f);
  EXPECT_GT(r.substeps.back().contacts, 1000u);
}

namespace {

/// The library's side of a checkpoint: a new stepper given the cloth's state and the old one's
/// carry() after frame `at` goes on exactly as the old one does. `found`: how many vertex contacts
/// the old one had found at `at`.
void expect_resumes_to_the_same_bits(const io::Scene& s, int at, std::ptrdiff_t& found, std::size_t* tips = nullptr) {
  const ClothTopology topology = build_topology(s.cloth);
  ClothState state = make_state(s.cloth, s.mass, s.pins);
  release(state, s.initial_velocity, s.step);
  Stepper first(topology, s.solids, s.step);
  for (int frame = 0; frame < at; ++frame) first.frame(state);
  const auto& found_state = first.contacts().vertices.state;
  found = std::count(found_state.begin(), found_state.end(), SlotState::Found);
  if (tips) *tips = first.contacts().tip_slots.size();
  ClothState copy = state;
  Stepper resumed(topology, s.solids, s.step);
  resumed.resume(copy, first.carry());
  EXPECT_EQ(resumed.time(), first.time());
  for (int frame = 0; frame < 5; ++frame) {
    first.frame(state);
    resumed.frame(copy);
  }
  for (std::size_t i = 0; i < state.size(); ++i) {
    ASSERT_EQ(state.x[i], copy.x[i]) << "resumed after frame " << at << ", vertex " << i;
    ASSERT_EQ(state.v[i], copy.v[i]) << "resumed after frame " << at << ", vertex " << i;
  }
}

}  // namespace

// A rising plane, placed by the clock, under `stable`, whose solve projects the previous search's
// contacts: resumed once the plane has caught the sheet.
TEST(RisingPlane, AResumedStepperGoesOnToTheSameBits) {
  const io::Scene s = scene("rising_plane", {"cloth.resolution=16", "cloth.translation=[0,-0.27,0]", "method=stable"});
  std::ptrdiff_t found = 0;
  expect_resumes_to_the_same_bits(s, 10, found);
  EXPECT_GT(found, 100) << "the plane has caught the sheet";
}

// `stable`'s hierarchy weighs the support that the last two searches found: resumed at frames of the
// landing on the sphere, where the skirt's vertices bounce off and the two searches differ.
TEST(Stable, AResumedStepperWeighsTheSameSupport) {
  const io::Scene s = scene("sphere", {"cloth.resolution=16", "method=stable"});
  std::ptrdiff_t found = 0;
  for (int at = 8; at <= 40; at += 4) expect_resumes_to_the_same_bits(s, at, found);
}

// The tips `stable` holds inside the solve come from the last search, which a resume runs again:
// resumed at frames of the bunny's landing, where its ears are tips under the sheet.
TEST(Stable, AResumedStepperHoldsTheSameTips) {
  const io::Scene s = scene("mesh", {"solids.0.file=" + (kMeshes / "stanford-bunny.obj").string(),
                                     "solids.0.holes=fill", "method=stable", "cloth.resolution=16"});
  std::ptrdiff_t found = 0;
  for (int at : {26, 30, 40}) {
    std::size_t tips = 0;
    expect_resumes_to_the_same_bits(s, at, found, &tips);
    EXPECT_GT(tips, 0u) << "frame " << at << ": the ears under the sheet";
  }
}

TEST(DraggedSolid, LiftsTheSheetAtTheDragsVelocityAndStopsWithIt) {
  // A viewer's drag: the ground is pulled up 1 cm over one frame under a resting sheet.
  const io::Scene s = scene("plane", {"cloth.resolution=16"});
  const ClothTopology topology = build_topology(s.cloth);
  ClothState state = make_state(s.cloth, s.mass, s.pins);
  release(state, s.initial_velocity, s.step);
  Stepper stepper(topology, s.solids, s.step);
  for (int frame = 0; frame < 80; ++frame) stepper.frame(state);  // landed by 0.3 s, at rest by 0.8 s
  const float thickness = s.step.contact.thickness;
  const Vec3 lift(0, 0.01f, 0);
  stepper.drag_solid(0, lift);
  stepper.substep(state);
  // The plane is placed 2 mm up and moves at 1 cm per frame, 1 m/s; the contacts see that.
  const float h = s.step.substep_dt();
  EXPECT_TRUE(stepper.solid_drag(0).isApprox(lift / 5.0f, 1e-5f)) << stepper.solid_drag(0).transpose();
  EXPECT_TRUE(stepper.solids()[0].velocity.linear.isApprox(lift / (5.0f * h), 1e-4f));
  for (int k = 1; k < s.step.substeps; ++k) stepper.substep(state);
  EXPECT_TRUE(stepper.solid_drag(0).isApprox(lift, 1e-5f));
  for (std::size_t i = 0; i < state.size(); ++i) {
    ASSERT_GT(state.x[i].y(), lift.y()) << "vertex " << i << " left behind in the plane";
    ASSERT_NEAR(state.v[i].y(), lift.y() / (5.0f * h), 0.05f * lift.y() / h) << "vertex " << i << " moves with it";
  }
  // The drag is over: the plane stands still at its new height; the sheet, thrown up at 1 m/s,
  // comes back down onto it and rests there.
  stepper.substep(state);
  EXPECT_TRUE(stepper.solids()[0].velocity.linear.isZero());
  for (int frame = 0; frame < 100; ++frame) stepper.frame(state);
  for (std::size_t i = 0; i < state.size(); ++i) {
    ASSERT_GT(state.x[i].y(), lift.y() - 1e-4f) << "vertex " << i;
    ASSERT_LT(state.x[i].y(), lift.y() + thickness + 1e-3f) << "vertex " << i << " thrown off";
  }
}

namespace {

/// A sheet dropped over a mesh of ../shared/meshes in the `mesh` scene (0.3 m above its top),
/// coarsened and cut to the landing (it lands at about 0.25 s) to keep the suite quick. Not issue
/// 4's whole target: on the full scene (32 x 32, 3 s) `proposed` ends 18 mm inside the bunny, over four
/// voxels, as the stretch pulls the wrapped sheet in (docs/contact.md); `stable` holds it out (the
/// test below). The landing is chaotic (over twelve drops 0.7 mm apart on the bunny the last
/// substep's penetration spans 0 to 6-7 mm, two of them over a voxel), so the median of three.
void expect_drapes(const std::string& mesh) {
  const float voxel = 0.5f / 128.0f;  // the default: 1/128 of the fitted 0.5 m
  std::vector<float> penetration;
  for (const char* gap : {"0.3", "0.3007", "0.3014"}) {
    const io::Scene s = scene("mesh", {"solids.0.file=" + (kMeshes / mesh).string(), "solids.0.holes=fill",
                                       "cloth.resolution=20", "duration=1.0", std::string("cloth.above.gap=") + gap});
    const io::RunResult r = io::run_scene(s, {});
    EXPECT_GT(r.substeps.back().contacts, 5u) << "the sheet rests on the " << mesh << ", gap " << gap;
    penetration.push_back(r.substeps.back().penetration);
  }
  std::sort(penetration.begin(), penetration.end());
  EXPECT_LT(penetration[1], voxel) << "no vertex ends inside by more than a voxel (the median of three drops: "
                                   << penetration[0] << ", " << penetration[1] << ", " << penetration[2] << " m)";
}

}  // namespace

// A cloth too small to share its substep still shares its search where the last one descended on
// many elements (Stepper::kSharedDescents): the same bits on one thread and two, and the shared
// search does happen (the sheet landed on the bunny descends on over a thousand elements).
TEST(MeshScene, SmallClothsSharedSearchSameForAnyThreadCount) {
  const io::Scene s = scene("mesh", {"solids.0.file=" + (kMeshes / "stanford-bunny.obj").string(),
                                     "solids.0.holes=fill", "cloth.resolution=32"});
  static_assert(32 * 32 < Stepper::kParallelVertices);
  const ClothTopology topo = build_topology(s.cloth);
  auto drop = [&](int threads, std::size_t& most_descended) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
    ClothState state = make_state(s.cloth, s.mass, s.pins);
    release(state, Vec3::Zero(), s.step);
    Stepper stepper(topo, s.solids, s.step);
    most_descended = 0;
    for (int frame = 0; frame < 40; ++frame) {
      stepper.frame(state);
      most_descended = std::max(most_descended, stepper.last_substep().search.descended);
    }
    return state.x;
  };
  std::size_t descended_one = 0, descended_two = 0;
  const std::vector<Vec3> one = drop(1, descended_one), two = drop(2, descended_two);
  EXPECT_GE(descended_two, Stepper::kSharedDescents) << "the search must have descended enough to be shared";
  EXPECT_EQ(descended_one, descended_two);
  for (std::size_t i = 0; i < one.size(); ++i) ASSERT_EQ(one[i], two[i]) << "vertex " << i;
}

TEST(MeshScene, SheetDrapesOverTheBunny) { expect_drapes("stanford-bunny.obj"); }
TEST(MeshScene, SheetDrapesOverSpot) { expect_drapes("spot.obj"); }

// Issue 8 on mesh solids: where the paper's response lets the sheet sink into the bunny's ears and
// spot's head (the stretch pulls the wrapped vertices back in every substep), `stable` holds it
// outside: its contacts inside the solve keep the search's plane where the field's normal turns
// (docs/contact.md). The full 32 x 32 scene to t = 1.5 s (penetration counts from 0.5 s). The
// strain guard is raised: where a bunny's ear tip pokes through the sheet between its vertices
// (docs/contact.md, "the tips pierce the sheet"), the edge across it stretches past 100% in some
// drops (0.298 m above the bunny before the grid colouring, 0.3 m after), which the guard stops.
TEST(MeshScene, StableHoldsTheSheetOutsideTheBunnyAndSpotWhereProposedSinksIn) {
  for (const char* mesh : {"stanford-bunny.obj", "spot.obj"}) {
    auto penetration = [&](const char* method) {
      const io::Scene s = scene("mesh", {"solids.0.file=" + (kMeshes / mesh).string(), "solids.0.holes=fill",
                                         "duration=1.5", "guards.max_strain=4", std::string("method=") + method});
      return io::run_scene(s, {}).metrics.max_penetration;
    };
    const float stable = penetration("stable"), proposed = penetration("proposed");
    EXPECT_LE(stable, 1e-4f) << mesh << ": stable " << stable << " m, proposed " << proposed << " m";
    EXPECT_GT(proposed, 1e-3f) << mesh << ": proposed " << proposed << " m (the contrast docs/contact.md states)";
  }
}

// Issue 8 on mesh solids: where the bunny's ear tip holds a vertex of the sheet by its friction, the
// rest of the sheet hangs from it as it falls on. Weighed by the cloth's own masses the hierarchy's
// coarse levels dragged that vertex with the free cloth, the contact put it back, and the edges
// round it stretched until the strain guard stopped the run at 0.36 s (an edge at 2.13 times its
// rest length). With the solid's support in the coarse masses (StepSettings::hierarchy_support)
// the full 32 x 32 scene passes the default guard; three drops 2 mm apart, to the end of the
// landing. Without the support the first of them fails: the test fails with hierarchy_support=1.
TEST(MeshScene, StableSheetHeldByTheBunnysEarStaysWithinTheStrainGuard) {
  for (const std::string gap : {"0.3", "0.302", "0.304"}) {
    const io::Scene s = scene("mesh", {"solids.0.file=" + (kMeshes / "stanford-bunny.obj").string(),
                                       "solids.0.holes=fill", "method=stable", "duration=1.0", "cloth.above.gap=" + gap});
    io::RunResult r;
    EXPECT_NO_THROW(r = io::run_scene(s, {})) << "gap " << gap;
    ASSERT_FALSE(r.substeps.empty()) << "gap " << gap;
    EXPECT_GT(r.substeps.back().contacts, 20u) << "gap " << gap << ": the sheet rests on the bunny";
  }
}

// Issue 8 at N = 64 on the bunny: its ears, sharper than the sheet's 16 mm triangles, poke between
// the vertices, where only the faces see them, and the faces' contacts answered once per collision
// step let them through at the landing (the sheet falls 4.9 mm per substep, the thickness is 2 mm):
// the edges across an ear stretched past twice their length and the strain guard stopped the run
// at 0.38 s. `stable` holds such faces (tips) off the solid inside the solve: the landing passes
// the default guard, and with tips off (tip_depth 0) the same scene still trips it.
TEST(MeshScene, StableTipsKeepTheBunnysEarsUnderTheFinerSheet) {
  auto landing = [](const char* tip_depth) {
    return scene("mesh", {"solids.0.file=" + (kMeshes / "stanford-bunny.obj").string(), "solids.0.holes=fill",
                          "method=stable", "cloth.resolution=64", "duration=0.5", std::string("tip_depth=") + tip_depth});
  };
  io::RunResult r;
  EXPECT_NO_THROW(r = io::run_scene(landing("auto"), {}));
  ASSERT_EQ(r.frames, 50);
  EXPECT_GT(r.substeps.back().contacts, 100u) << "the sheet rests on the bunny";
  EXPECT_NEAR(r.summary["tip_depth"].get<double>(), 0.001, 1e-9) << "half the 2 mm thickness, recorded";
  try {
    io::run_scene(landing("0"), {});
    ADD_FAILURE() << "without tips the strain guard should stop the landing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("stretch error keeps growing"), std::string::npos) << e.what();
  }
}

TEST(MeshScene, ShippedTorusKnotScene) {
  const io::Scene s = scene("mesh", {drape_test::kThisBuildsKnot, "duration=0.6"});
  ASSERT_TRUE(std::holds_alternative<LevelSet>(s.solids[0].shape.geometry));
  EXPECT_NE(s.notes.at(0).find("12288 triangles, closed"), std::string::npos) << s.notes[0];
  const io::RunResult r = io::run_scene(s, {});
  EXPECT_GT(r.substeps.back().contacts, 20u);
  EXPECT_LT(r.substeps.back().penetration, 0.5f / 128.0f);
}
