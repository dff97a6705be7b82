#include <drape/bullet/bullet_cloth.hpp>

#include <drape/io/run.hpp>

#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace drape::bullet {
namespace {

btVector3 bt(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
btQuaternion bt(const Quat& q) { return {q.x(), q.y(), q.z(), q.w()}; }
Vec3 vec(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

// Bullet's soft-rigid contacts (fCollision::SDF_RS) test each cloth node against a sparse signed
// distance grid of the solid, built lazily by GJK and interpolated trilinearly. Its default voxel
// (0.25 m) is as large as the reference sphere, whose interpolated distance would then be off by
// centimetres; at 0.02 m the error on that sphere is h^2 / (8 r) = 0.2 mm, a tenth of the contact
// thickness, and a plane or a box face (a linear field) stays exact.
constexpr btScalar kSdfVoxel = 0.02f;

/// Where a plane's half-space is put: a box whose top face is the plane, centred under the
/// cloth. Bullet's soft bodies meet a btStaticPlaneShape (a concave shape) only through
/// per-triangle prisms reaching 6 cm out of it, with a 4 cm margin: a sheet rests 10 cm above it.
/// The box reaches farther than the cloth can travel in the scene: a free fall from its start
/// velocity for the whole run, plus the sheet's own size.
btScalar plane_box_reach(const io::Scene& scene) {
  const double duration = scene.frames * static_cast<double>(scene.step.dt);
  Eigen::AlignedBox3f sheet;
  for (const Vec3& p : scene.cloth.positions) sheet.extend(p);
  const double size = sheet.isEmpty() ? 0.0 : static_cast<double>(sheet.diagonal().norm());
  return static_cast<btScalar>(1.0 + size + scene.initial_velocity.norm() * duration +
                               0.5 * scene.step.gravity.norm() * duration * duration);
}

/// A Bullet collision shape for a solid and its world placement.
struct PlacedShape {
  std::unique_ptr<btCollisionShape> shape;
  btTransform transform;
};

std::invalid_argument unsupported(const io::Scene& scene, const Solid& solid, const std::string& what) {
  return std::invalid_argument(scene.source + ": solid '" + solid.name + "': " + what);
}

PlacedShape convert(const io::Scene& scene, const Solid& solid, const Vec3& cloth_centre) {
  if (solid.motion.moving())
    throw unsupported(scene, solid, "moves; the Bullet comparison runs solids at rest only");
  const Transform& t = solid.shape.transform;
  const float s = t.scale;
  // Bullet's primitives are centred on their origin with their axis along y, as drape's are, so
  // the shape's own transform places them; only the scale goes into their sizes.
  const btTransform placed(bt(t.rotation), bt(t.translation));
  // Convex shapes carry a collision margin that Bullet adds around their core (4 cm by default,
  // rounding a box's edges): 0 keeps the solid exactly the scene's.
  auto exact = [](btCollisionShape* shape) {
    shape->setMargin(0.0f);
    return std::unique_ptr<btCollisionShape>(shape);
  };
  return std::visit(
      [&](const auto& g) -> PlacedShape {
        using G = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<G, Plane>) {
          const Vec3 n = t.direction_to_world(g.normal);
          const Vec3 on_plane = t.to_world(g.offset * g.normal);
          const Vec3 top = cloth_centre - n * n.dot(cloth_centre - on_plane);
          const btScalar reach = plane_box_reach(scene);
          const Vec3 centre = top - n * reach;
          return {exact(new btBoxShape(btVector3(reach, reach, reach))),
                  btTransform(bt(Quat::FromTwoVectors(Vec3::UnitY(), n)), bt(centre))};
        } else if constexpr (std::is_same_v<G, Sphere>) {
          // A sphere is all margin in Bullet (its core is a point): its radius is the margin.
          return {std::make_unique<btSphereShape>(s * g.radius), placed};
        } else if constexpr (std::is_same_v<G, Box>) {
          return {exact(new btBoxShape(bt(s * g.half_extents))), placed};
        } else if constexpr (std::is_same_v<G, RoundedBox>) {
          // Bullet's margin is exactly a rounding: the core shrinks by it and the distance is the
          // core's minus the margin, drape's rounded box of outer half extents and radius.
          auto box = std::make_unique<btBoxShape>(bt(s * g.half_extents));
          box->setMargin(s * g.radius);
          return {std::move(box), placed};
        } else if constexpr (std::is_same_v<G, Capsule>) {
          return {std::make_unique<btCapsuleShape>(s * g.radius, 2.0f * s * g.half_length), placed};
        } else if constexpr (std::is_same_v<G, Cylinder>) {
          return {exact(new btCylinderShape(btVector3(s * g.radius, s * g.half_height, s * g.radius))), placed};
        } else if constexpr (std::is_same_v<G, Torus>) {
          throw unsupported(scene, solid, "a torus has no Bullet collision shape");
        } else if constexpr (std::is_same_v<G, Union>) {
          throw unsupported(scene, solid, "a union is not supported by the Bullet comparison");
        } else {
          // Bullet meets a concave btBvhTriangleMeshShape only through per-triangle prisms (the
          // plane's problem above); in a trial, a sheet dropped on a two-triangle floor made so
          // ended 13 m up. There is nothing fair to compare.
          throw unsupported(scene, solid,
                            "a mesh solid is not supported: Bullet's soft bodies collide with triangle meshes "
                            "through 12 cm thick per-triangle prisms, which do not hold a sheet on the surface");
        }
      },
      solid.shape.geometry);
}

/// Bullet's links are PBD constraints: each pass moves them a fraction kLST of the way to their
/// rest length. drape's XPBD constraint of compliance alpha closes a fraction w / (w + alpha / h^2)
/// of an isolated constraint's error in a substep of h, whatever the iteration count (w: the sum
/// of the two inverse masses); `passes` PBD passes of stiffness k close 1 - (1 - k)^passes. Equal
/// fractions give the same cloth at the typical w (the mean over the constraints).
btScalar link_stiffness(float compliance, double w, double h, int passes) {
  if (compliance <= 0.0f) return 1.0f;
  const double closed = w / (w + compliance / (h * h));
  return static_cast<btScalar>(1.0 - std::pow(1.0 - closed, 1.0 / passes));
}

double mean_inverse_mass(const std::vector<DistanceConstraint>& constraints, const std::vector<float>& inv_mass) {
  double sum = 0.0;
  for (const DistanceConstraint& c : constraints) sum += inv_mass[c.a] + inv_mass[c.b];
  return constraints.empty() ? 0.0 : sum / static_cast<double>(constraints.size());
}

}  // namespace

struct BulletCloth::Impl {
  // Bullet's world, declared in the order it is built; members are destroyed in reverse.
  btSoftBodyRigidBodyCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btSoftRigidDynamicsWorld world{&dispatcher, &broadphase, &solver, &configuration};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  std::unique_ptr<btSoftBody> cloth;
  btScalar h = 0;
  long substeps = 0;
  std::vector<Vec3> x, v;

  void read_state() {
    for (std::size_t i = 0; i < x.size(); ++i) {
      const btSoftBody::Node& n = cloth->m_nodes[static_cast<int>(i)];
      x[i] = vec(n.m_x);
      v[i] = vec(n.m_v);
    }
  }

  ~Impl() {
    if (cloth) world.removeSoftBody(cloth.get());
    for (auto& body : bodies) world.removeRigidBody(body.get());
  }
};

BulletCloth::BulletCloth(const io::Scene& scene) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const StepSettings& step = scene.step;
  m.h = step.substep_dt();

  // The cloth as drape starts it: lumped masses, pins, and the leapfrog release (stepper.hpp), so
  // both engines integrate the same initial state with the same symplectic Euler predictor.
  const ClothTopology topology = build_topology(scene.cloth);
  ClothState state = make_state(scene.cloth, scene.mass, scene.pins);
  release(state, scene.initial_velocity, step);
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : state.x) centre += p;
  if (!state.x.empty()) centre /= static_cast<float>(state.size());

  for (const Solid& solid : scene.solids) {
    PlacedShape placed = convert(scene, solid, centre);
    // Static bodies (mass 0). Bullet's soft-rigid friction coefficient is the product of the
    // soft body's kDF and the body's friction: kDF = 1 and the body's friction = mu make it mu.
    // Bullet uses it as Coulomb's cone to decide sticking (|dx_t| < mu |dx_n| over the substep);
    // sliding, it removes the fraction mu of the tangential motion each substep, a drag rather
    // than Coulomb's mu |dx_n|, so an incline_friction sheet stops where Coulomb's slides on.
    btRigidBody::btRigidBodyConstructionInfo info(0.0f, nullptr, placed.shape.get());
    info.m_startWorldTransform = placed.transform;
    info.m_friction = solid.friction;
    m.bodies.push_back(std::make_unique<btRigidBody>(info));
    m.world.addRigidBody(m.bodies.back().get());
    m.shapes.push_back(std::move(placed.shape));
  }

  btSoftBodyWorldInfo& info = m.world.getWorldInfo();
  info.m_gravity = bt(step.gravity);
  info.air_density = 0.0f;  // drape has no air: no aerodynamic drag or lift
  info.m_sparsesdf.Initialize();
  info.m_sparsesdf.setDefaultVoxelsz(kSdfVoxel);
  info.m_sparsesdf.Reset();
  m.world.setGravity(bt(step.gravity));

  const int n = static_cast<int>(state.size());
  std::vector<btVector3> x0(state.size());
  std::vector<btScalar> mass(state.size());
  for (std::size_t i = 0; i < state.size(); ++i) {
    x0[i] = bt(state.x[i]);
    mass[i] = state.inv_mass[i] > 0.0f ? 1.0f / state.inv_mass[i] : 0.0f;  // 0: a pinned node
  }
  m.cloth = std::make_unique<btSoftBody>(&info, n, x0.data(), mass.data());
  btSoftBody& cloth = *m.cloth;
  for (std::size_t i = 0; i < state.size(); ++i) cloth.m_nodes[static_cast<int>(i)].m_v = bt(state.v[i]);

  // The same constraints as drape's: a stretch link per mesh edge and a bending link per
  // cross-edge pair (Bullet's generateBendingConstraints(2) would link every 2-ring neighbour,
  // a stiffer cloth), with the stiffness that matches each one's compliance (link_stiffness).
  btSoftBody::Material* stretch = cloth.m_materials[0];
  stretch->m_kLST = link_stiffness(step.stretch_compliance, mean_inverse_mass(topology.stretch.constraints, state.inv_mass),
                                   m.h, step.iterations);
  btSoftBody::Material* bend = cloth.appendMaterial();
  bend->m_kLST = link_stiffness(step.bend_compliance, mean_inverse_mass(topology.bending.constraints, state.inv_mass),
                                m.h, step.iterations);
  for (const Edge& e : topology.edges) cloth.appendLink(static_cast<int>(e[0]), static_cast<int>(e[1]), stretch, false);
  for (const DistanceConstraint& c : topology.bending.constraints)
    cloth.appendLink(static_cast<int>(c.a), static_cast<int>(c.b), bend, false);
  for (const Triangle& f : topology.triangles)
    cloth.appendFace(static_cast<int>(f[0]), static_cast<int>(f[1]), static_cast<int>(f[2]), stretch);

  btSoftBody::Config& cfg = cloth.m_cfg;
  cfg.piterations = step.iterations;  // as many constraint passes per substep as drape makes
  cfg.collisions = btSoftBody::fCollision::SDF_RS;  // nodes against rigid solids; no self-collision, as drape
  cfg.kDF = 1.0f;  // the friction is the solid's mu (above)
  cfg.kDP = 0.0f;  // no velocity damping, as drape
  // Everything else is Bullet's default. In particular kKHR: a contact with a static solid puts
  // the node back where it was before the substep and then kKHR (0.1) times the predicted
  // penetration farther out, a restitution; 1 would make every landing an elastic bounce. The
  // contacts are solved before the links in each pass, as Bullet orders them.
  // Contacts hold nodes at the margin, as drape's keep phi >= thickness (the default margin,
  // 0.25 m, would hold the sheet a hand's width off every solid).
  cloth.getCollisionShape()->setMargin(step.contact.thickness);
  cloth.setActivationState(DISABLE_DEACTIVATION);  // a resting sheet must keep being simulated
  m.world.addSoftBody(m.cloth.get());

  m.x = state.x;
  m.v = state.v;
}

BulletCloth::~BulletCloth() = default;

void BulletCloth::substep() {
  // maxSubSteps = 0: one world step of exactly h, without Bullet's fixed-step interpolation.
  impl_->world.stepSimulation(impl_->h, 0);
  ++impl_->substeps;
  impl_->read_state();
}

std::span<const Vec3> BulletCloth::positions() const { return impl_->x; }
std::span<const Vec3> BulletCloth::velocities() const { return impl_->v; }
std::size_t BulletCloth::contacts() const { return static_cast<std::size_t>(impl_->cloth->m_rcontacts.size()); }
double BulletCloth::time() const { return static_cast<double>(impl_->substeps) * static_cast<double>(impl_->h); }

float BulletCloth::solid_distance(std::size_t solid, const Vec3& x) const {
  const btRigidBody& body = *impl_->bodies.at(solid);
  btGjkEpaSolver2::sResults result;
  return btGjkEpaSolver2::SignedDistance(body.getWorldTransform().invXform(bt(x)), 0.0f,
                                         static_cast<const btConvexShape*>(body.getCollisionShape()),
                                         btTransform::getIdentity(), result);
}

BulletRun run_bullet(const io::Scene& scene, const std::function<void()>& on_frame) {
  using Clock = std::chrono::steady_clock;
  BulletCloth cloth(scene);
  const ClothTopology topology = build_topology(scene.cloth);
  ClothState state = make_state(scene.cloth, scene.mass, scene.pins);
  release(state, scene.initial_velocity, scene.step);
  MetricsRecorder recorder(topology, scene.solids, scene.step.gravity, scene.metrics);
  recorder.start(state);
  io::StateGuard guard(topology, scene.guards, nullptr);  // Bullet's state: no drape remedies

  BulletRun run;
  for (int frame = 1; frame <= scene.frames; ++frame) {
    double frame_s = 0.0;
    for (int k = 0; k < scene.step.substeps; ++k) {
      const auto t0 = Clock::now();
      cloth.substep();
      frame_s += std::chrono::duration<double>(Clock::now() - t0).count();
      std::ranges::copy(cloth.positions(), state.x.begin());
      std::ranges::copy(cloth.velocities(), state.v.begin());
      recorder.record(cloth.time(), state, cloth.contacts());
    }
    run.frame_ms.push_back(1e3 * frame_s);
    guard.check(state, frame, scene.step.dt, scene.source);
    if (on_frame) on_frame();
  }
  run.metrics = recorder.summary();
  run.ms_per_frame = io::upper_median(run.frame_ms);
  return run;
}

int bullet_version() { return btGetVersion(); }

}  // namespace drape::bullet
