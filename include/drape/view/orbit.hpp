#pragma once
// The viewer's camera: it orbits a target point at some distance (yaw about the vertical, pitch
// above the horizon), so dragging can never roll it or flip it over the pole.
#include <drape/render/geometry.hpp>

namespace drape::view {

class OrbitCamera {
 public:
  /// Starts where `start` looks from (e.g. render::frame_camera's three-quarter view).
  explicit OrbitCamera(const render::Camera& start);

  /// Turns by a mouse drag of (dx, dy) pixels.
  void orbit(float dx, float dy);
  /// Moves the target in the view plane by a drag of (dx, dy) pixels in a viewport `height` high.
  void pan(float dx, float dy, float height);
  /// Mouse wheel `steps` (positive: closer).
  void zoom(float steps);

  render::Camera camera() const;

 private:
  Vec3 target_;
  float distance_, yaw_, pitch_, fov_degrees_;
};

/// What the viewer frames and lights: the cloth's bounds and those of the bounded solids (planes
/// extend to wherever one looks, so they count only through the cloth above them).
render::Aabb view_bounds(const std::vector<Solid>& solids, std::span<const Vec3> cloth);

}  // namespace drape::view
