// The `stable` response's contacts inside the solve (contact_projection.hpp): a vertex contact found
// by the search is taken to the vertex's moved position, re-sampled while the field there faces the
// way the contact did, solved against the search's plane (carried with its solid) where it does
// not, and the vertex is pushed out to the thickness.
#include <drape/contact_projection.hpp>
#include <drape/stepper.hpp>

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <random>

using namespace drape;

namespace {

constexpr float kThickness = 0.002f;

/// One triangle whose corner 0 is at `corner` and whose others are far above; vertex contacts only.
struct OneVertex {
  ClothMesh mesh;
  ClothTopology topology;
  ContactSet contacts;
  explicit OneVertex(const Vec3& corner, const std::vector<Solid>& solids) {
    mesh.positions = {corner, corner + Vec3(0.1f, 1.0f, 0.0f), corner + Vec3(0.0f, 1.0f, 0.1f)};
    mesh.triangles = {{0, 1, 2}};
    topology = build_topology(mesh);
    ContactSettings settings;
    settings.faces = settings.edges = false;
    SearchStats stats;
    find_contacts(topology, mesh.positions, std::vector<float>(mesh.positions.size(), 1.0f), solids, settings,
                  contacts, stats);
  }
  std::vector<Vec3> p;  ///< the positions after the last move's projection
  /// Moves corner 0 to `to` and projects, the solids having moved for `elapsed` seconds.
  const Contact& move(const Vec3& to, const std::vector<Solid>& solids, float elapsed) {
    p = mesh.positions;
    p[0] = to;
    const std::vector<float> inv_mass(p.size(), 1.0f);
    project_vertex_contacts(p, mesh.positions, inv_mass, solids, kThickness, elapsed, 0.002f, contacts);
    return contacts.vertices.contacts[0];
  }
};

/// A slab 2 cm thick, its top at y = 0.01: thin, so a point pulled 1.3 cm in has crossed its middle.
std::vector<Solid> slab() { return {{"slab", Shape{Box{Vec3(0.5f, 0.01f, 0.5f)}, {}}, 0.0f}}; }

}  // namespace

TEST(ContactInsideTheSolve, ReSamplesTheFieldWhereItFacesTheSameWay) {
  const std::vector<Solid> ball{{"ball", Shape{Sphere{0.25f}, {}}, 0.0f}};
  OneVertex v(Vec3(0.0f, 0.251f, 0.0f), ball);
  ASSERT_TRUE(v.contacts.vertices.found(0));
  const Vec3 to(0.01f, 0.2495f, 0.0f);  // 2.3 degrees round the sphere, 0.3 mm in
  const Contact& c = v.move(to, ball, 0.002f);
  EXPECT_NEAR(c.depth, kThickness - (to.norm() - 0.25f), 1e-6f);
  EXPECT_TRUE(c.normal.isApprox(to.normalized(), 1e-5f)) << c.normal.transpose();
  EXPECT_TRUE(c.point.isApprox(to));
  EXPECT_NEAR(v.p[0].norm(), 0.25f + kThickness, 1e-6f) << "pushed out to the thickness";
}

TEST(ContactInsideTheSolve, LeavesAPinnedVertexAndOneClearOfTheSolid) {
  const std::vector<Solid> ball{{"ball", Shape{Sphere{0.25f}, {}}, 0.0f}};
  OneVertex v(Vec3(0.0f, 0.251f, 0.0f), ball);
  const Contact& clear = v.move(Vec3(0.0f, 0.26f, 0.0f), ball, 0.002f);
  EXPECT_FALSE(clear.active()) << "8 mm above the thickness: not violated";
  EXPECT_EQ(v.p[0], Vec3(0.0f, 0.26f, 0.0f));
  std::vector<Vec3> p = v.mesh.positions;
  p[0] = Vec3(0.0f, 0.24f, 0.0f);
  const std::vector<float> pinned{0.0f, 1.0f, 1.0f};
  project_vertex_contacts(p, v.mesh.positions, pinned, ball, kThickness, 0.002f, 0.002f, v.contacts);
  EXPECT_EQ(p[0], Vec3(0.0f, 0.24f, 0.0f)) << "a pinned vertex stays where it is";
}

TEST(ContactInsideTheSolve, KeepsTheSearchsPlaneWhereThePointCrossedAThinPart) {
  const std::vector<Solid> solids = slab();
  OneVertex v(Vec3(0.0f, 0.011f, 0.0f), solids);  // 1 mm above the top: within the thickness
  ASSERT_TRUE(v.contacts.vertices.found(0));
  ASSERT_TRUE(v.contacts.vertices.contacts[0].normal.isApprox(Vec3::UnitY()));
  // Pulled 3 mm below the slab's middle plane, where the field points down and out of the bottom:
  // re-sampled, the contact would push the vertex through. The search's plane pushes it back up.
  const Contact& c = v.move(Vec3(0.0f, -0.003f, 0.0f), solids, 0.002f);
  EXPECT_TRUE(c.normal.isApprox(Vec3::UnitY())) << c.normal.transpose();
  EXPECT_NEAR(c.depth, kThickness - (-0.003f - 0.01f), 1e-6f) << "back to the thickness above the top";
  EXPECT_NEAR(v.p[0].y(), 0.01f + kThickness, 1e-6f) << "pushed up, not through";
}

TEST(ContactInsideTheSolve, CarriesThePlaneWithAMovingSolid) {
  std::vector<Solid> solids = slab();
  OneVertex v(Vec3(0.0f, 0.011f, 0.0f), solids);
  ASSERT_TRUE(v.contacts.vertices.found(0));
  // The slab rises at 1 m/s and is placed where it is after the substep (2 mm up), as the stepper
  // places it before the solve: the plane is carried up with it.
  const float h = 0.002f;
  solids[0].velocity.linear = Vec3(0.0f, 1.0f, 0.0f);
  solids[0].shape.transform.translation = Vec3(0.0f, h, 0.0f);
  const Contact& c = v.move(Vec3(0.0f, -0.003f, 0.0f), solids, h);
  EXPECT_TRUE(c.normal.isApprox(Vec3::UnitY())) << c.normal.transpose();
  EXPECT_NEAR(c.depth, kThickness - (-0.003f - (0.01f + h)), 1e-6f);
  // A further pass of the same substep (elapsed 0) does not move the plane again.
  const Contact& again = v.move(Vec3(0.0f, -0.003f, 0.0f), solids, 0.0f);
  EXPECT_NEAR(again.depth, kThickness - (-0.003f - (0.01f + h)), 1e-6f);
}

// On one sphere at rest the projection runs four vertices at a time (sphere_lanes.hpp); with a
// second solid, out of reach, the same vertices take the scalar loop. Both must end to the bit at
// the same positions and contacts, over every case: the field re-sampled or the search's plane
// kept, a contact violated or not, friction static or kinetic, pinned vertices, vertices not
// found, and a count of vertices that leaves the last ones to the scalar loop.
TEST(ContactInsideTheSolve, SphereFourAtATimeGivesTheScalarBits) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const Transform placement{Vec3(0.1f, -0.2f, 0.05f), axis_angle_degrees(Vec3(1, 2, 3), 37.0f), 1.3f};
  const std::vector<Solid> alone{{"ball", Shape{Sphere{0.25f}, placement}, 0.4f}};
  std::vector<Solid> with_far = alone;
  with_far.push_back({"far", Shape{Plane{}, {Vec3(0.0f, -50.0f, 0.0f), Quat::Identity(), 1.0f}}, 0.0f});
  const float radius = 0.25f * placement.scale;

  constexpr std::size_t n = 4003;
  std::vector<Vec3> x(n), p(n);
  std::vector<float> inv_mass(n);
  ContactSet one, two;
  one.solid_count = 1;
  two.solid_count = 2;
  one.vertices.resize(n);
  two.vertices.resize(2 * n);
  std::size_t turned = 0, violated = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 out = Vec3(u(rng), u(rng), u(rng)).normalized();
    x[i] = placement.translation + (radius + 0.004f * u(rng)) * out;
    p[i] = x[i] + 0.003f * Vec3(u(rng), u(rng), u(rng));
    inv_mass[i] = u(rng) < -0.8f ? 0.0f : 50.0f;
    const bool found = u(rng) < 0.6f;
    one.vertices.state[i] = found ? SlotState::Found : SlotState::Searched;
    two.vertices.state[i] = one.vertices.state[i];
    two.vertices.state[n + i] = SlotState::Culled;
    Contact& c = one.vertices.contacts[i];
    // Normals near the radial direction and some turned past 25 degrees from it.
    const float turn = u(rng) < 0.0f ? 0.1f : 1.5f;
    c.normal = (out + turn * Vec3(u(rng), u(rng), u(rng))).normalized();
    c.depth = 0.003f * u(rng);
    c.point = x[i];
    two.vertices.contacts[i] = c;
    turned += found && c.normal.dot((p[i] - placement.translation).normalized()) < 0.9f;
    violated += found && (p[i] - placement.translation).norm() < radius + kThickness;
  }
  ASSERT_GT(turned, n / 10);
  ASSERT_GT(violated, n / 10);

  std::vector<Vec3> p_one = p, p_two = p;
  project_vertex_contacts(p_one, x, inv_mass, alone, kThickness, 0.002f, 0.002f, one);
  project_vertex_contacts(p_two, x, inv_mass, with_far, kThickness, 0.002f, 0.002f, two);
  auto bits = [](const Vec3& v) {
    return std::array<std::uint32_t, 3>{std::bit_cast<std::uint32_t>(v.x()), std::bit_cast<std::uint32_t>(v.y()),
                                        std::bit_cast<std::uint32_t>(v.z())};
  };
  std::size_t moved = 0, mismatches = 0;
  for (std::size_t i = 0; i < n; ++i) {
    moved += p_one[i] != p[i];
    const Contact &a = one.vertices.contacts[i], &b = two.vertices.contacts[i];
    const bool same = bits(p_one[i]) == bits(p_two[i]) && bits(a.normal) == bits(b.normal) &&
                      bits(a.point) == bits(b.point) && std::bit_cast<std::uint32_t>(a.depth) == std::bit_cast<std::uint32_t>(b.depth);
    if (!same && mismatches++ < 5)
      ADD_FAILURE() << "vertex " << i << ": p " << p_one[i].transpose() << " / " << p_two[i].transpose() << ", depth "
                    << a.depth << " / " << b.depth;
  }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_GT(moved, n / 10) << "pushed out";
}

// The support's masses (support_inverse_masses): support times the mass on the solid, the vertex's
// own mass kSupportBand thicknesses further out, linear in inverse mass between; the nearer of the
// two searches counts, and pinned vertices stay pinned.
TEST(Support, WeighsTheClothThatRestsOnASolidHeavier) {
  const float t = kThickness, band = kSupportBand * kThickness;
  const std::vector<float> inv_mass = {2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 0.0f, 2.0f};
  const std::vector<float> clearance = {-0.001f, t, t + 0.5f * band, t + band, 1.0f, t, 1.0f};
  std::vector<float> previous = clearance;
  previous[6] = t;  // on the solid at the search before: it still counts as resting there
  std::vector<float> out(inv_mass.size());
  support_inverse_masses(inv_mass, clearance, previous, t, 5.0f, out, 0, out.size());
  EXPECT_FLOAT_EQ(out[0], 0.4f) << "inside the solid: support times the mass";
  EXPECT_FLOAT_EQ(out[1], 0.4f) << "at the thickness";
  EXPECT_FLOAT_EQ(out[2], 2.0f * (0.2f + 0.8f * 0.5f)) << "halfway through the band";
  EXPECT_FLOAT_EQ(out[3], 2.0f) << "past the band: its own mass";
  EXPECT_FLOAT_EQ(out[4], 2.0f);
  EXPECT_EQ(out[5], 0.0f) << "pinned";
  EXPECT_FLOAT_EQ(out[6], 0.4f) << "the nearer of the two searches";
  support_inverse_masses(inv_mass, clearance, {}, t, 5.0f, out, 6, 7);
  EXPECT_FLOAT_EQ(out[6], 2.0f) << "without a search before, the last one's clearance alone";
  support_inverse_masses(inv_mass, clearance, previous, t, 1.0f, out, 0, out.size());
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i], inv_mass[i]) << "support 1 weighs own masses, " << i;
}

namespace {

/// One horizontal triangle of circumradius 15 mm centred over the origin at height y, searched
/// against `solid` with tips asked for (1 mm deeper than the corners, the `stable` default).
struct TipFace {
  ClothMesh mesh;
  ClothTopology topology;
  std::vector<Solid> solids;
  ContactSettings settings;
  ContactSet contacts;
  TipFace(Solid solid, float y) : solids{std::move(solid)} {
    mesh.positions = {Vec3(0.0f, y, 0.015f), Vec3(-0.013f, y, -0.0075f), Vec3(0.013f, y, -0.0075f)};
    mesh.triangles = {{0, 2, 1}};
    topology = build_topology(mesh);
    settings.tip_depth = 0.001f;
    SearchStats stats;
    find_contacts(topology, mesh.positions, std::vector<float>(3, 1.0f), solids, settings, contacts, stats);
  }
  /// The face moved by `by` from where it was searched, and its tip projected once.
  std::vector<Vec3> project(const Vec3& by, const std::vector<float>& inv_mass = std::vector<float>(3, 1.0f)) const {
    std::vector<Vec3> p = mesh.positions;
    for (Vec3& q : p) q += by;
    project_tip_contacts(p, mesh.positions, topology, inv_mass, solids, settings, 0.002f, contacts);
    return p;
  }
  float deepest_phi(const std::vector<Vec3>& p) const {
    return deepest_point_on_triangle(solids[0].shape, p[0], p[1], p[2], settings).sdf.phi;
  }
};

/// A bead 3 mm in radius at the origin, searched by descent (a rounded box, not the sphere's closed
/// form): a tip under the triangle, which no vertex contact sees.
Solid bead(float friction) {
  return {"bead", Shape{RoundedBox{Vec3::Constant(0.003f), 0.003f}, {}}, friction};
}

}  // namespace

TEST(TipInsideTheSolve, PushesTheFaceOffTheBeadAndHoldsItByFriction) {
  const TipFace face(bead(0.5f), 0.004f);
  ASSERT_EQ(face.contacts.tip_slots.size(), 1u) << "1 mm over the bead, its corners 12 mm off it";
  for (const Vec3& x : face.mesh.positions) ASSERT_GT(face.solids[0].shape.phi(x), 0.01f);
  // The solve took the face 1 mm into the bead and 0.5 mm on along x, less than mu times the push.
  const Vec3 slip(0.0005f, 0.0f, 0.0f), down(0.0f, -0.002f, 0.0f);
  const std::vector<Vec3> p = face.project(slip + down);
  EXPECT_NEAR(face.deepest_phi(p), kThickness, 2e-4f) << "the point pushed out to the thickness";
  Vec3 moved = Vec3::Zero();
  for (std::size_t k = 0; k < 3; ++k) moved += (p[k] - face.mesh.positions[k]) / 3.0f;
  EXPECT_NEAR(moved.x(), 0.0f, 2e-5f) << "static friction takes the slip back";
  EXPECT_GT(moved.y(), 0.0f);
  // Without friction the slip stays.
  const TipFace smooth(bead(0.0f), 0.004f);
  const std::vector<Vec3> q = smooth.project(slip + down);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(q[k].x(), smooth.mesh.positions[k].x() + slip.x(), 2e-5f) << k;
  // A pinned corner stays where the solve left it.
  const std::vector<Vec3> pinned = face.project(down, {0.0f, 1.0f, 1.0f});
  EXPECT_EQ(pinned[0], face.mesh.positions[0] + down);
  EXPECT_GT(pinned[1].y(), face.mesh.positions[1].y() + down.y());
}

TEST(TipInsideTheSolve, KeepsTheFacesSideWherePulledPastAThinPartsMiddle) {
  // A blade 4 mm thick, its ridge at y = 0.1; the face, searched 1 mm over it, pulled 3.5 mm down:
  // 2.5 mm under the ridge, further than the blade's sides, where the field points sideways.
  const TipFace face({"blade", Shape{Box{Vec3(0.2f, 0.1f, 0.002f)}, {}}, 0.0f}, 0.101f);
  ASSERT_EQ(face.contacts.tip_slots.size(), 1u);
  const Vec3 down(0.0f, -0.0035f, 0.0f);
  const SurfacePoint inside = deepest_point_on_triangle(face.solids[0].shape, face.mesh.positions[0] + down,
                                                        face.mesh.positions[1] + down, face.mesh.positions[2] + down,
                                                        face.settings);
  ASSERT_LT(std::abs(inside.sdf.grad.y()), 0.5f) << "the field there points out of the blade's side";
  const std::vector<Vec3> p = face.project(down);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(p[k].z(), face.mesh.positions[k].z()) << "pushed along the face's normal alone, corner " << k;
    EXPECT_GT(p[k].y(), face.mesh.positions[k].y() + down.y()) << "back up toward the side it came from";
  }
}

TEST(TipInsideTheSolve, AutoDepthIsHalfAThicknessForStableOnly) {
  for (ResponseMethod m : all_response_methods()) {
    StepSettings s;
    s.method = m;
    s.contact.thickness = 0.004f;
    const bool stable = m == ResponseMethod::Stable;
    EXPECT_EQ(s.tip_depth_in_use(), stable ? 0.002f : 0.0f) << to_string(m);
    s.tip_depth = 0.003f;
    EXPECT_EQ(s.tip_depth_in_use(), stable ? 0.003f : 0.0f) << to_string(m) << ": the paper's two hold no tips";
  }
}
