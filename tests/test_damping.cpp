// Damping of the deformation (damping.hpp): the cloth's rigid motion is kept exactly, the rest
// decays; linear and angular momentum are conserved; the same bits for any thread count.
#include <drape/cloth.hpp>
#include <drape/damping.hpp>
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>
#include <drape/stepper.hpp>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>

using namespace drape;

namespace {

/// A 1 m sheet of n x n vertices, tilted and shifted off the origin by `offset`, with masses that vary.
struct Sheet {
  std::vector<Vec3> x, v;
  std::vector<float> inv_mass;
  explicit Sheet(int n, const Vec3& offset = Vec3(0.4f, 1.2f, -0.7f)) {
    const Quat tilt = axis_angle_degrees(Vec3(1.0f, 0.3f, 0.0f), 35.0f);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        const float side = static_cast<float>(n - 1);
        x.push_back(tilt * Vec3(static_cast<float>(c) / side - 0.5f, 0.0f, static_cast<float>(r) / side - 0.5f) +
                    offset);
        inv_mass.push_back(1.0f / (0.001f * (1.0f + 0.5f * std::sin(0.37f * static_cast<float>(r * n + c)))));
      }
    v.assign(x.size(), Vec3::Zero());
  }
  void move_rigidly(const RigidMotion& m) {
    for (std::size_t i = 0; i < x.size(); ++i) v[i] = m.velocity_at(x[i]);
  }
  Vec3 momentum() const {
    Vec3 p = Vec3::Zero();
    for (std::size_t i = 0; i < x.size(); ++i) p += v[i] / inv_mass[i];
    return p;
  }
  Vec3 angular_momentum() const {  // about the origin
    Vec3 l = Vec3::Zero();
    for (std::size_t i = 0; i < x.size(); ++i) l += x[i].cross(v[i]) / inv_mass[i];
    return l;
  }
};

RigidMotion spin() {
  RigidMotion m;
  m.linear = Vec3(0.3f, -1.2f, 0.5f);
  m.angular = Vec3(0.8f, 2.0f, -1.1f);
  return m;
}

}  // namespace

TEST(Damping, KeepsTheRigidMotionExactly) {
  // The sums run in float, each piece about its first vertex: the motion comes out as exact for
  // a sheet of many pieces 25 m from the origin as for a small one near it.
  for (const auto& [n, offset] : {std::pair(24, Vec3(0.4f, 1.2f, -0.7f)), std::pair(150, Vec3(20.0f, 3.0f, -15.0f))}) {
    SCOPED_TRACE(testing::Message() << n << " x " << n << " at " << offset.transpose());
    Sheet s(n, offset);
    VertexMasses masses;
    RigidMotion given = spin();
    given.centre = rigid_motion(s.x, s.v, masses.of(s.inv_mass)).centre;  // about the centre of mass
    s.move_rigidly(given);
    const RigidMotion found = rigid_motion(s.x, s.v, masses.of(s.inv_mass));
    EXPECT_TRUE(found.linear.isApprox(given.linear, 1e-5f)) << found.linear.transpose();
    EXPECT_TRUE(found.angular.isApprox(given.angular, 1e-5f)) << found.angular.transpose();
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const Vec3 after = damped(s.v[i], s.x[i], found, kept_fraction(10.0f, 0.002f));
      ASSERT_LT((after - s.v[i]).norm(), 1e-5f) << "vertex " << i << ": a rigid motion is not damped";
    }
  }
}

TEST(Damping, FourAtATimeGivesTheScalarBits) {
  Sheet s(23);  // 529 vertices: ranges that end between groups of four
  VertexMasses masses;
  s.move_rigidly(spin());
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    s.v[i] += Vec3(0.0f, 0.4f * std::sin(9.0f * s.x[i].x()), 0.2f * std::cos(7.0f * s.x[i].z()));
    if (i % 11 == 3) s.inv_mass[i] = 0.0f;  // pinned: not damped
  }
  const RigidMotion rigid = rigid_motion(s.x, s.v, masses.of(s.inv_mass));
  const float kept = kept_fraction(10.0f, 0.002f);
  for (const auto& [begin, end] : {std::pair<std::size_t, std::size_t>(0, s.x.size()), {5, 11}, {7, 9}, {100, 100}}) {
    std::vector<Vec3> lanes = s.v;
    damp(lanes, s.x, s.inv_mass, rigid, kept, begin, end);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const bool damps = i >= begin && i < end && s.inv_mass[i] > 0.0f;
      const Vec3 scalar = damps ? damped(s.v[i], s.x[i], rigid, kept) : s.v[i];
      ASSERT_EQ(lanes[i], scalar) << "vertex " << i << " of [" << begin << ", " << end << ")";
    }
  }
}

TEST(Damping, ConservesMomentumAndDecaysTheDeformation) {
  Sheet s(24);
  VertexMasses masses;
  s.move_rigidly(spin());
  for (std::size_t i = 0; i < s.x.size(); ++i)  // a ripple on top of the spin
    s.v[i] += Vec3(0.0f, 0.4f * std::sin(9.0f * s.x[i].x()), 0.2f * std::cos(7.0f * s.x[i].z()));
  const RigidMotion rigid = rigid_motion(s.x, s.v, masses.of(s.inv_mass));
  const Vec3 p0 = s.momentum(), l0 = s.angular_momentum();
  const std::vector<Vec3> before = s.v;
  const float kept = kept_fraction(10.0f, 0.01f);
  EXPECT_NEAR(kept, std::exp(-0.1f), 1e-7f);
  for (std::size_t i = 0; i < s.x.size(); ++i) s.v[i] = damped(s.v[i], s.x[i], rigid, kept);
  EXPECT_LT((s.momentum() - p0).norm(), 1e-4f * p0.norm()) << "linear momentum";
  EXPECT_LT((s.angular_momentum() - l0).norm(), 1e-4f * l0.norm()) << "angular momentum";
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const Vec3 r = rigid.velocity_at(s.x[i]);
    ASSERT_LT(((s.v[i] - r) - kept * (before[i] - r)).norm(), 1e-6f) << "vertex " << i;
  }
}

TEST(Damping, SameBitsForAnyThreadCount) {
  Sheet s(150);  // 22,500 vertices: several blocks of the reduction
  VertexMasses masses;
  s.move_rigidly(spin());
  for (std::size_t i = 0; i < s.x.size(); ++i) s.v[i].y() += 0.01f * float(i % 17);
  RigidMotion one, two;
  tbb::task_arena(1).execute([&] { one = rigid_motion(s.x, s.v, masses.of(s.inv_mass)); });
  tbb::task_arena(2).execute([&] { two = rigid_motion(s.x, s.v, masses.of(s.inv_mass)); });
  EXPECT_EQ(one.centre, two.centre);
  EXPECT_EQ(one.linear, two.linear);
  EXPECT_EQ(one.angular, two.angular);
}

// The rigid motion does not depend on the unit of mass: the sums run in float, so a cloth of any
// weight, down to inverse masses that have no float reciprocal, gives the same finite motion.
TEST(Damping, AnyUnitOfMass) {
  Sheet s(40);
  s.move_rigidly(spin());
  for (std::size_t i = 0; i < s.x.size(); ++i) s.v[i].y() += 0.3f * std::sin(5.0f * s.x[i].x());
  VertexMasses masses;
  const RigidMotion reference = rigid_motion(s.x, s.v, masses.of(s.inv_mass));
  for (float scale : {1e-36f, 1e-42f, 1e30f}) {
    std::vector<float> inv_mass = s.inv_mass;
    for (float& w : inv_mass) w *= scale;
    const RigidMotion scaled = rigid_motion(s.x, s.v, masses.of(inv_mass));
    ASSERT_TRUE(scaled.linear.allFinite() && scaled.angular.allFinite()) << "inverse masses times " << scale;
    EXPECT_TRUE(scaled.centre.isApprox(reference.centre, 1e-5f)) << scale << ": " << scaled.centre.transpose();
    EXPECT_TRUE(scaled.linear.isApprox(reference.linear, 1e-5f)) << scale << ": " << scaled.linear.transpose();
    EXPECT_TRUE(scaled.angular.isApprox(reference.angular, 1e-5f)) << scale << ": " << scaled.angular.transpose();
  }
}

TEST(Damping, PinnedVerticesAndDegenerateCloths) {
  VertexMasses masses;  // one for all the calls below: it must follow the inverse masses' changes
  // A line of vertices cannot turn about itself: no spin about the line, and nothing undefined.
  std::vector<Vec3> x{Vec3(0, 1, 0), Vec3(1, 1, 0), Vec3(2, 1, 0)}, v{Vec3(0, 0, 1), Vec3(0, 0, 0), Vec3(0, 0, -1)};
  std::vector<float> inv_mass{1.0f, 1.0f, 1.0f};
  const RigidMotion line = rigid_motion(x, v, masses.of(inv_mass));
  ASSERT_TRUE(line.angular.allFinite());
  EXPECT_NEAR(line.angular.x(), 0.0f, 1e-7f);
  EXPECT_NEAR(line.angular.y(), 1.0f, 1e-6f) << "the line turns about y";
  // Pinned vertices are not part of the motion; with every vertex pinned there is none.
  inv_mass = {0.0f, 1.0f, 0.0f};
  const RigidMotion one = rigid_motion(x, v, masses.of(inv_mass));
  EXPECT_TRUE(one.centre.isApprox(x[1]));
  EXPECT_EQ(one.angular, Vec3::Zero());
  inv_mass.assign(3, 0.0f);
  const RigidMotion none = rigid_motion(x, v, masses.of(inv_mass));
  EXPECT_EQ(none.linear, Vec3::Zero());
  EXPECT_EQ(none.angular, Vec3::Zero());
}

// Through the stepper: a sheet thrown spinning through the air keeps its motion with damping on,
// to the accuracy of the free fall itself.
TEST(Damping, ThrownSpinningSheetIsNotSlowed) {
  ClothMesh mesh = make_grid(GridSpec{});
  const ClothTopology topology = build_topology(mesh);
  StepSettings settings;
  settings.method = ResponseMethod::Stable;  // damping "auto": on
  ASSERT_GT(settings.damping_in_use(), 0.0f);
  ClothState damped_state = make_state(mesh, MassSpec{}, {}), free_state = damped_state;
  RigidMotion throw_;
  throw_.centre = rigid_motion(damped_state.x, damped_state.v, VertexMasses().of(damped_state.inv_mass)).centre;
  throw_.linear = Vec3(0.5f, 3.0f, 0.0f);
  throw_.angular = Vec3(0.0f, 2.0f, 0.0f);  // about the sheet's normal: the constraints keep it rigid
  for (ClothState* s : {&damped_state, &free_state})
    for (std::size_t i = 0; i < s->size(); ++i) s->v[i] = throw_.velocity_at(s->x[i]);
  StepSettings undamped = settings;
  undamped.damping = 0.0f;
  Stepper with(topology, {}, settings), without(topology, {}, undamped);
  for (int f = 0; f < 50; ++f) {
    with.frame(damped_state);
    without.frame(free_state);
  }
  for (std::size_t i = 0; i < damped_state.size(); ++i)
    ASSERT_LT((damped_state.x[i] - free_state.x[i]).norm(), 1e-4f) << "vertex " << i;
}

TEST(Damping, AutoIsOnForStableOnlyAndRecorded) {
  for (ResponseMethod m : all_response_methods()) {
    StepSettings s;
    s.method = m;
    EXPECT_EQ(s.damping_in_use(), m == ResponseMethod::Stable ? StepSettings::kStableDamping : 0.0f) << to_string(m);
    s.damping = 3.0f;
    EXPECT_EQ(s.damping_in_use(), 3.0f) << to_string(m) << ": a given rate is used as given";
  }
  const std::string sphere = std::string(DRAPE_SOURCE_DIR) + "/scenes/sphere.json";
  for (const char* method : {"proposed", "stable"}) {
    const io::RunResult r = io::run_scene(io::load_scene(sphere, {std::string("method=") + method, "duration=0.02"}), {});
    EXPECT_EQ(r.summary["damping"], std::string(method) == "stable" ? 10.0 : 0.0) << method;
  }
}

// The stepper keeps the damping's masses between substeps: pinning vertices mid-run (as a viewer's
// grab does) must reach the next rigid motion. A stepper that ran before the pin and one made after
// it (no solids, so nothing else of the earlier run carries over) step the same bits.
TEST(Damping, PinningMidRunReachesTheRigidMotion) {
  ClothMesh mesh = make_grid(GridSpec{});
  const ClothTopology topology = build_topology(mesh);
  StepSettings settings;
  settings.method = ResponseMethod::Stable;
  ClothState state = make_state(mesh, MassSpec{}, {});
  for (std::size_t i = 0; i < state.size(); ++i) state.v[i] = Vec3(0.2f * state.x[i].z(), 1.0f, -0.3f * state.x[i].x());
  Stepper ran(topology, {}, settings);
  for (int f = 0; f < 5; ++f) ran.frame(state);
  for (const std::size_t i : {std::size_t{0}, state.size() / 3, state.size() - 1}) state.inv_mass[i] = 0.0f;
  ClothState fresh_state = state;
  Stepper fresh(topology, {}, settings);
  ran.frame(state);
  fresh.frame(fresh_state);
  for (std::size_t i = 0; i < state.size(); ++i) {
    ASSERT_EQ(state.x[i], fresh_state.x[i]) << "vertex " << i;
    ASSERT_EQ(state.v[i], fresh_state.v[i]) << "vertex " << i;
  }
}
