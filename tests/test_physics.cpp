// Physics: the stepper and the contact responses against analytic answers and the METRICS.md
// targets, on the shipped reference scenes.
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>
#include <drape/stepper.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

using namespace drape;

namespace {

const std::string kScenes = std::string(DRAPE_SOURCE_DIR) + "/scenes/";

io::Scene scene(const std::string& name, std::vector<std::string> overrides = {}) {
  return io::load_scene(kScenes + name + ".json", overrides);
}

/// Runs a scene without writing anything; results are cached, since several tests read one run.
const io::RunResult& run(const std::string& name, const std::string& method) {
  static std::map<std::string, io::RunResult> cache;
  const std::string key = name + "/" + method;
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, io::run_scene(scene(name, {"method=" + method}), {})).first;
  return it->second;
}

}  // namespace

TEST(FreeFall, MatchesTheAnalyticTrajectory) {
  io::Scene s = scene("plane", {"solids=[]", "cloth.velocity=[0.3,2.0,0]"});
  const ClothTopology topo = build_topology(s.cloth);
  ClothState state = make_state(s.cloth, s.mass, {});
  release(state, s.initial_velocity, s.step);
  Stepper stepper(topo, {}, s.step);
  const int frames = 100;  // 1 s
  for (int f = 0; f < frames; ++f) stepper.frame(state);
  const float t = 1.0f;
  for (std::size_t i = 0; i < state.size(); ++i) {
    const Vec3 expected = s.cloth.positions[i] + s.initial_velocity * t + 0.5f * s.step.gravity * t * t;
    ASSERT_LT((state.x[i] - expected).norm(), 1e-4f) << "vertex " << i << " at " << state.x[i].transpose()
                                                     << ", expected " << expected.transpose();
  }
  // The sheet keeps its shape in free fall: no constraint is violated.
  for (const DistanceConstraint& c : topo.stretch.constraints)
    ASSERT_NEAR((state.x[c.a] - state.x[c.b]).norm(), c.rest, 1e-5f);
}

TEST(Plane, ProposedRestsWithoutTrembling) {
  const io::RunResult& r = run("plane", "proposed");
  ASSERT_TRUE(r.metrics.jitter_rms.has_value()) << "the sheet must be in contact during the window";
  EXPECT_GT(r.metrics.jitter_samples, 100000u);
  EXPECT_LT(r.metrics.max_penetration, 1e-4f) << "max_penetration " << r.metrics.max_penetration << " m";
  EXPECT_LT(*r.metrics.jitter_rms, 1e-6f) << "jitter_rms " << *r.metrics.jitter_rms << " m";
  EXPECT_LT(r.metrics.max_strain, 0.01f) << "stretch after landing: max_strain " << r.metrics.max_strain;
}

TEST(Plane, BaselineTremblesAtLeastHundredTimesMore) {
  const io::RunResult& base = run("plane", "baseline");
  const io::RunResult& prop = run("plane", "proposed");
  ASSERT_TRUE(base.metrics.jitter_rms && prop.metrics.jitter_rms);
  const float ratio = *base.metrics.jitter_rms / std::max(*prop.metrics.jitter_rms, 1e-12f);
  EXPECT_GE(ratio, 100.0f) << "baseline jitter_rms " << *base.metrics.jitter_rms << " m, proposed "
                           << *prop.metrics.jitter_rms << " m, ratio " << ratio;
}

TEST(Incline, FrictionlessSlideMatchesGSinTheta) {
  const io::RunResult& r = run("incline", "proposed");
  ASSERT_TRUE(r.metrics.slide_accel_ratio.has_value());
  EXPECT_NEAR(*r.metrics.slide_accel_expected, 9.81f * 0.5f, 1e-3f);
  EXPECT_NEAR(*r.metrics.slide_accel_ratio, 1.0f, 0.03f)
      << "slide_accel " << *r.metrics.slide_accel << " m/s^2 against " << *r.metrics.slide_accel_expected;
}

TEST(Incline, CoulombFrictionSlideMatches) {
  const io::RunResult& r = run("incline_friction", "proposed");
  ASSERT_TRUE(r.metrics.slide_accel_ratio.has_value());
  const float expected = 9.81f * (0.5f - 0.3f * std::sqrt(3.0f) / 2.0f);
  EXPECT_NEAR(*r.metrics.slide_accel_expected, expected, 1e-3f);
  EXPECT_NEAR(*r.metrics.slide_accel_ratio, 1.0f, 0.1f)
      << "slide_accel " << *r.metrics.slide_accel << " m/s^2 against " << expected;
}

TEST(Incline, StaticFrictionHoldsTheSheet) {
  // tan 30 deg = 0.577 < mu = 0.7: the sheet must stay where it lands.
  io::Scene s = scene("incline_friction", {"solids.0.friction=0.7", "duration=1.5"});
  const io::RunResult r = io::run_scene(s, {});
  EXPECT_FALSE(r.metrics.slide_accel_ratio.has_value()) << "no slide is expected when mu > tan(theta)";
  ASSERT_TRUE(r.metrics.slide_accel.has_value());
  EXPECT_LT(std::abs(*r.metrics.slide_accel), 0.05f) << "slide_accel " << *r.metrics.slide_accel;
}

// SCENES.md: a vertex shared by several contacting triangles gets one correction, not their sum.
// A flat sheet sunk 1 mm into a plane is pushed out by exactly its depth (plus thickness) at every
// vertex, although each vertex touches up to six faces, six edges and itself.
TEST(Response, OneCorrectionPerVertex) {
  io::Scene s = scene("plane", {"cloth.translation=[0,-0.001,0]"});
  const ClothTopology topo = build_topology(s.cloth);
  ClothState state = make_state(s.cloth, s.mass, {});
  std::vector<Solid> solids = s.solids;
  ContactSet contacts;
  SearchStats stats;
  find_contacts(topo, state.x, state.inv_mass, solids, s.step.contact, contacts, stats);
  std::vector<VertexCorrection> corrections(state.size());
  gather_corrections(topo, contacts, solids, corrections);
  const float expected = 0.001f + s.step.contact.thickness;
  std::size_t shared = 0;
  for (std::size_t i = 0; i < state.size(); ++i) {
    ASSERT_GE(corrections[i].contributions, 1) << "vertex " << i;
    shared += corrections[i].contributions > 1;
    ASSERT_NEAR(corrections[i].dp.y(), expected, 1e-6f) << "vertex " << i << " got " << corrections[i].contributions
                                                        << " contributions";
    ASSERT_NEAR(corrections[i].dp.head<1>().norm() + std::abs(corrections[i].dp.z()), 0.0f, 1e-7f);
  }
  EXPECT_GT(shared, state.size() / 2) << "most vertices are touched by several contacts";
}

TEST(Response, ProposedKeepsTangentialAndRemovesNormalVelocity) {
  VertexCorrection c;
  c.dp = Vec3(0, 0.002f, 0);
  c.normal = Vec3::UnitY();
  c.contributions = 1;
  const float h = 0.002f;
  std::vector<Vec3> v{Vec3(1.0f, -2.0f, 0.5f)};
  apply_response(ResponseMethod::Proposed, h, std::span<const VertexCorrection>(&c, 1), v);
  EXPECT_TRUE(v[0].isApprox(Vec3(1.0f, 1.0f, 0.5f))) << v[0].transpose();
  std::vector<Vec3> w{Vec3(1.0f, -2.0f, 0.5f)};
  apply_response(ResponseMethod::Baseline, h, std::span<const VertexCorrection>(&c, 1), w);
  EXPECT_TRUE(w[0].isApprox(Vec3(1.0f, -1.0f, 0.5f))) << w[0].transpose();
  // Friction mu = 0.5 with |v_c| = 1 m/s takes 0.5 m/s off the tangential speed.
  c.friction = 0.5f;
  std::vector<Vec3> f{Vec3(1.0f, 0.0f, 0.0f)};
  apply_response(ResponseMethod::Proposed, h, std::span<const VertexCorrection>(&c, 1), f);
  EXPECT_TRUE(f[0].isApprox(Vec3(0.5f, 1.0f, 0.0f))) << f[0].transpose();
}

TEST(Pins, PinnedVerticesStayPut) {
  io::Scene s = scene("sphere", {"cloth.pins=[\"corners\"]", "duration=0.5"});
  const ClothTopology topo = build_topology(s.cloth);
  ClothState state = make_state(s.cloth, s.mass, s.pins);
  release(state, Vec3::Zero(), s.step);
  Stepper stepper(topo, s.solids, s.step);
  for (int f = 0; f < 50; ++f) stepper.frame(state);
  ASSERT_EQ(s.pins.size(), 4u);
  for (Index i : s.pins) EXPECT_EQ(state.x[i], s.cloth.positions[i]);
  EXPECT_LT(state.x[topo.center_vertex].y(), s.cloth.positions[topo.center_vertex].y() - 0.05f);
}

TEST(Determinism, SameResultForAnyThreadCount) {
  // Big enough that two threads share the substep (a smaller cloth runs it on one whatever the limit).
  static_assert(64 * 64 >= Stepper::kParallelVertices);
  io::Scene s = scene("sphere", {"duration=0.4", "cloth.resolution=64"});
  io::RunOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const io::RunResult a = io::run_scene(s, one), b = io::run_scene(s, two);
  ASSERT_EQ(a.substeps.size(), b.substeps.size());
  for (std::size_t k = 0; k < a.substeps.size(); ++k) {
    ASSERT_EQ(a.substeps[k].centre_y, b.substeps[k].centre_y) << "substep " << k;
    ASSERT_EQ(a.substeps[k].mean_displacement, b.substeps[k].mean_displacement) << "substep " << k;
  }
}

TEST(Scenes, ClothEndsOnTheSolidsWithBothResponses) {
  for (const char* name : {"sphere", "table"}) {
    for (const char* method : {"baseline", "proposed"}) {
      const io::RunResult& r = run(name, method);
      ASSERT_EQ(r.frames, 300) << name << " " << method;
      // Nothing fell through: at the end no vertex is more than a millimetre inside a solid.
      EXPECT_LT(r.substeps.back().penetration, 1e-3f) << name << " " << method;
      EXPECT_GT(r.substeps.back().contacts, 100u) << name << " " << method << ": the sheet rests on the solids";
    }
  }
}

// ---- the stable response (docs/contact.md) ----

// The position-level contacts end every substep outside the solid: on the sphere, where the
// paper's responses let tension pull the wrapped cloth millimetres in, nothing penetrates.
TEST(Stable, HoldsTheWrappedSheetOutsideTheSphere) {
  const io::RunResult& stable = run("sphere", "stable");
  const io::RunResult& proposed = run("sphere", "proposed");
  EXPECT_LE(stable.metrics.max_penetration, 1e-4f)
      << "stable " << stable.metrics.max_penetration << " m, proposed " << proposed.metrics.max_penetration << " m";
  EXPECT_GT(proposed.metrics.max_penetration, 1e-4f) << "the sphere scene must exercise the difference";
  const io::RunResult& table = run("table", "stable");
  EXPECT_LE(table.metrics.max_penetration, 1e-4f) << "table: " << table.metrics.max_penetration << " m";
}

// Where the sheet wraps the sphere the paper's response still trembles (issue 8: only a few times
// less than the baseline); `stable` holds the vertices in the solve and damps the swinging skirt,
// and the wrapped sheet comes to rest (docs/contact.md: 6.3e-5 m proposed, 1.2e-6 m stable).
// Over five drops 1 mm apart, by the median: the settling of the skirt beside the sphere is chaotic,
// and one drop's jitter_rms lies anywhere in 0.5e-6 to 1.1e-5 (docs/contact.md: twelve drops).
TEST(Stable, WrappedSheetComesToRestWhereProposedTrembles) {
  const io::RunResult& proposed = run("sphere", "proposed");
  ASSERT_TRUE(proposed.metrics.jitter_rms);
  std::vector<float> jitter;
  std::string all;
  for (const char* at : {"cloth.translation=[0,0.35,0]", "cloth.translation=[0,0.351,0]", "cloth.translation=[0,0.352,0]",
                         "cloth.translation=[0,0.353,0]", "cloth.translation=[0,0.354,0]"}) {
    const io::RunResult r = io::run_scene(scene("sphere", {"method=stable", at}), {});
    ASSERT_TRUE(r.metrics.jitter_rms) << at;
    EXPECT_GT(r.metrics.jitter_samples, 100000u) << at << ": the sheet is in contact through the window";
    jitter.push_back(*r.metrics.jitter_rms);
    char shown[24];
    std::snprintf(shown, sizeof shown, " %.3g", *r.metrics.jitter_rms);
    all += shown;
  }
  std::nth_element(jitter.begin(), jitter.begin() + 2, jitter.end());
  const float median = jitter[2];
  EXPECT_LT(median, 1e-5f) << "stable, median of" << all << " m";
  EXPECT_LT(median, 0.1f * *proposed.metrics.jitter_rms)
      << "stable, median of" << all << " m; proposed " << *proposed.metrics.jitter_rms << " m";
}

// The same at a coarse resolution and for one second: quick enough for the sanitizer suite, which
// leaves the full runs above out.
TEST(Stable, CoarseSheetEndsOutsideTheSphereAndTheTable) {
  for (const char* name : {"sphere", "table"}) {
    const io::RunResult r =
        io::run_scene(scene(name, {"method=stable", "cloth.resolution=16", "duration=1.0"}), {});
    EXPECT_LE(r.metrics.max_penetration, 1e-4f) << name << ": " << r.metrics.max_penetration << " m";
    EXPECT_GT(r.substeps.back().contacts, 10u) << name << ": the sheet rests on the solid";
  }
}

TEST(Stable, NoWorseThanProposedWhereProposedRests) {
  for (const char* name : {"plane", "incline", "incline_friction"}) {
    const io::RunResult& s = run(name, "stable");
    const io::RunResult& p = run(name, "proposed");
    ASSERT_TRUE(s.metrics.jitter_rms && p.metrics.jitter_rms) << name;
    EXPECT_LE(*s.metrics.jitter_rms, std::max(1.01f * *p.metrics.jitter_rms, 1e-9f))
        << name << ": stable " << *s.metrics.jitter_rms << " m, proposed " << *p.metrics.jitter_rms << " m";
    EXPECT_LE(s.metrics.max_penetration, std::max(1.01f * p.metrics.max_penetration, 1e-9f)) << name;
    if (p.metrics.slide_accel_ratio) {
      ASSERT_TRUE(s.metrics.slide_accel_ratio.has_value()) << name;
      EXPECT_NEAR(*s.metrics.slide_accel_ratio, 1.0f, 0.01f) << name;
    }
  }
}

// Work on the stable response must not change the paper's two: their sphere metrics are pinned
// (relative 1e-5, for compilers that round differently). The values were taken before `stable`
// existed and re-taken twice since: when the Speed work changed the rounding of the distance
// projection, the SDF normals and the velocity split (one division where there were several), and
// when the search stopped searching the edges of faces out of contact (the rare edge that rounds
// a nanometre inside where its face rounds outside is gone, and with it one contribution to its
// corners' averages): the run is chaotic, so a last-bit change moves these maxima and means by a
// few per cent. And when a grid's constraints were coloured by step classes for the four-lane
// pass (another order of Gauss-Seidel; docs/performance.md): baseline's jitter 1.15e-4 -> 1.58e-4
// and penetration 1.10e-3 -> 1.59e-3, proposed's penetration 2.0e-4 -> 5.4e-4: the penetrations
// within the old colouring's spread over drops 2 mm apart, baseline's jitter 14% above its largest.
TEST(Stable, BaselineAndProposedUnchanged) {
  struct Expected {
    const char* method;
    float jitter_rms, max_penetration, max_strain, normal_std;
  };
  for (const Expected& e : {Expected{"baseline", 0.00015810896f, 0.0015903264f, 0.17447627f, 0.00066394178f},
                            Expected{"proposed", 6.4228552e-05f, 0.00053995848f, 0.17221212f, 0.00055849703f}}) {
    const MetricsSummary& m = run("sphere", e.method).metrics;
    EXPECT_NEAR(*m.jitter_rms, e.jitter_rms, 1e-5f * e.jitter_rms) << e.method;
    EXPECT_NEAR(m.max_penetration, e.max_penetration, 1e-5f * e.max_penetration) << e.method;
    EXPECT_NEAR(m.max_strain, e.max_strain, 1e-5f * e.max_strain) << e.method;
    EXPECT_NEAR(*m.normal_std, e.normal_std, 1e-5f * e.normal_std) << e.method;
  }
}
