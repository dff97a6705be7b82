#pragma once
// The viewer's camera: it orbits a target point at some distance (yaw about the vertical, pitch
// above the horizon), so dragging can never roll it or flip it over the pole.
#include <drape/render/geometry.hpp>

#include <optional>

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
  /// The unit direction from the eye through the point (x, y) of a viewport width x height, in
  /// pixels with y down (the mouse's), for the camera() drawn at that viewport's aspect.
  Vec3 ray(float x, float y, float width, float height) const;

 private:
  Vec3 target_;
  float distance_, yaw_, pitch_, fov_degrees_;
};

/// What the viewer frames and lights: the cloth's bounds and those of the bounded solids (planes
/// extend to wherever one looks, so they count only through the cloth above them).
render::Aabb view_bounds(const std::vector<Solid>& solids, std::span<const Vec3> cloth);

/// The point nearest the eye of those within `tolerance` radians of the ray from `eye` along the
/// unit `direction` (an angle, so picking is as easy far as near); none when no point is.
std::optional<std::size_t> pick_point(std::span<const Vec3> points, const Vec3& eye, const Vec3& direction,
                                      float tolerance);

struct SolidHit {
  std::size_t solid = 0;
  float distance = 0.0f;  ///< along the ray, to the surface
};

/// Whether a viewer moves the solid when asked to: every solid but a plane, which is everywhere one
/// looks (a drag there orbits the camera).
bool draggable(const Solid& solid);

/// The nearest draggable solid the ray from `eye` along the unit `direction` meets within
/// `max_distance`, by sphere tracing the signed distances.
std::optional<SolidHit> pick_solid(const std::vector<Solid>& solids, const Vec3& eye, const Vec3& direction,
                                   float max_distance);

}  // namespace drape::view
