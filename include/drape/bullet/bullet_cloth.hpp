#pragma once
// The reference scenes (docs SCENES.md) run in Bullet's btSoftBody, for side-by-side figures: the
// same cloth (vertices in drape's order, the same lumped masses, triangles, stretch edges and
// cross-edge bending pairs), the same substep dt / substeps and release, the solids as Bullet
// collision shapes. Bullet only advances the cloth; the METRICS.md figures come from drape's own
// MetricsRecorder against the scene's SDF solids, so both engines are measured by the same code.
// To interleave with drape's stepper (drape bench), step a BulletCloth and feed its positions,
// velocities, time and contacts to a MetricsRecorder, as run_bullet does.
//
// What Bullet is given, and why it is a fair setting, is written beside each choice in
// src/bullet/bullet_cloth.cpp. Solids: planes (as a large box: Bullet's soft bodies meet a
// btStaticPlaneShape only through thick triangle prisms), spheres, boxes, rounded boxes, capsules
// and cylinders, all at rest; anything else is refused.
// Bullet's headers stay out of this one (pimpl); the library defines DRAPE_HAVE_BULLET for its users.
#include <drape/io/scene.hpp>
#include <drape/metrics.hpp>

#include <cstddef>
#include <functional>
#include <memory>
#include <span>
#include <vector>

namespace drape::bullet {

class BulletCloth {
 public:
  /// Builds the Bullet world of a scene; throws std::invalid_argument naming the solid and what of
  /// it Bullet cannot be given (a torus, a union, a mesh, a moving solid). A plane becomes a box
  /// that reaches as far as the sheet can fall in scene.frames.
  explicit BulletCloth(const io::Scene& scene);
  ~BulletCloth();
  BulletCloth(const BulletCloth&) = delete;
  BulletCloth& operator=(const BulletCloth&) = delete;

  /// One substep of dt / substeps: one Bullet world step of exactly that length, then the nodes'
  /// positions and velocities copied out (a pass over the vertices, as drape's step writes them).
  void substep();
  /// Cloth vertex positions and velocities after the last substep, in drape's vertex order.
  std::span<const Vec3> positions() const;
  std::span<const Vec3> velocities() const;
  /// Vertices in contact with a solid in the last substep (Bullet's rigid contacts): the
  /// `contacts` a MetricsRecorder records.
  std::size_t contacts() const;
  double time() const;  ///< simulated time (s)
  /// Signed distance from x to Bullet's shape of scene solid `solid`, as Bullet computes it (GJK,
  /// EPA inside) where its sparse distance grid samples the solid: the check that a solid was
  /// given to Bullet as the scene has it. The float maximum where Bullet's EPA gives up.
  float solid_distance(std::size_t solid, const Vec3& x) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct BulletRun {
  MetricsSummary metrics;
  std::vector<double> frame_ms;  ///< wall time of each frame's substeps, metrics excluded
  double ms_per_frame = 0;       ///< median of frame_ms (METRICS.md); Bullet runs on one thread
};

/// Runs a scene in Bullet for scene.frames frames, recording the METRICS.md metrics after every
/// substep; throws io::RunError where the scene's guards trip (a non-finite or exploding state).
/// on_frame, if given, is called after every frame (progress; not timed).
BulletRun run_bullet(const io::Scene& scene, const std::function<void()>& on_frame = {});

/// The Bullet library's version, e.g. 324 for 3.24.
int bullet_version();

}  // namespace drape::bullet
