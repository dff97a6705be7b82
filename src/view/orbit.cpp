#include <drape/view/orbit.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace drape::view {
namespace {

constexpr float kRadiansPerPixel = 0.008f;
constexpr float kMaxPitch = 1.5f;  // just short of straight down or up, where yaw is undefined
constexpr float kZoomPerStep = 0.9f;

}  // namespace

OrbitCamera::OrbitCamera(const render::Camera& start)
    : target_(start.target), fov_degrees_(start.fov_degrees) {
  const Vec3 offset = start.eye - start.target;
  distance_ = std::max(offset.norm(), 1e-3f);
  yaw_ = std::atan2(offset.x(), offset.z());
  pitch_ = std::asin(std::clamp(offset.y() / distance_, -1.0f, 1.0f));
}

void OrbitCamera::orbit(float dx, float dy) {
  yaw_ -= kRadiansPerPixel * dx;
  pitch_ = std::clamp(pitch_ + kRadiansPerPixel * dy, -kMaxPitch, kMaxPitch);
}

void OrbitCamera::pan(float dx, float dy, float height) {
  const render::Camera c = camera();
  const Vec3 forward = (c.target - c.eye).normalized();
  const Vec3 right = forward.cross(Vec3::UnitY()).normalized();
  const Vec3 up = right.cross(forward);
  // A drag across the whole viewport moves the target by the height the view spans at the target.
  const float metres_per_pixel =
      2.0f * distance_ * std::tan(0.5f * fov_degrees_ * std::numbers::pi_v<float> / 180.0f) / std::max(height, 1.0f);
  target_ += metres_per_pixel * (-dx * right + dy * up);
}

void OrbitCamera::zoom(float steps) { distance_ = std::max(distance_ * std::pow(kZoomPerStep, steps), 1e-3f); }

render::Camera OrbitCamera::camera() const {
  render::Camera c;
  c.target = target_;
  c.eye = target_ + distance_ * Vec3(std::cos(pitch_) * std::sin(yaw_), std::sin(pitch_), std::cos(pitch_) * std::cos(yaw_));
  c.fov_degrees = fov_degrees_;
  return c;
}

Vec3 OrbitCamera::ray(float x, float y, float width, float height) const {
  const render::Camera c = camera();
  const Vec3 forward = (c.target - c.eye).normalized();
  const Vec3 right = forward.cross(c.up).normalized();
  const Vec3 up = right.cross(forward);
  const float half = std::tan(0.5f * fov_degrees_ * std::numbers::pi_v<float> / 180.0f);
  const float aspect = width / std::max(height, 1.0f);
  const float ndc_x = 2.0f * x / std::max(width, 1.0f) - 1.0f, ndc_y = 1.0f - 2.0f * y / std::max(height, 1.0f);
  return (forward + ndc_x * half * aspect * right + ndc_y * half * up).normalized();
}

std::optional<std::size_t> pick_point(std::span<const Vec3> points, const Vec3& eye, const Vec3& direction,
                                      float tolerance) {
  std::optional<std::size_t> best;
  float best_depth = std::numeric_limits<float>::max();
  const float cos_tolerance = std::cos(tolerance);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3 to = points[i] - eye;
    const float depth = to.dot(direction), distance = to.norm();
    if (depth <= 0.0f || depth < cos_tolerance * distance || depth >= best_depth) continue;
    best = i;
    best_depth = depth;
  }
  return best;
}

bool draggable(const Solid& solid) { return !std::holds_alternative<Plane>(solid.shape.geometry); }

std::optional<SolidHit> pick_solid(const std::vector<Solid>& solids, const Vec3& eye, const Vec3& direction,
                                   float max_distance) {
  constexpr int kSteps = 256;
  const float hit = 1e-4f * max_distance;
  std::optional<SolidHit> best;
  for (std::size_t k = 0; k < solids.size(); ++k) {
    if (!draggable(solids[k])) continue;
    float t = 0.0f;
    for (int step = 0; step < kSteps && t < max_distance; ++step) {
      const float phi = solids[k].shape.sample(eye + t * direction).phi;
      if (phi < hit) {
        if (!best || t < best->distance) best = SolidHit{k, t};
        break;
      }
      t += phi;  // a signed distance: no surface is nearer than phi
    }
  }
  return best;
}

render::Aabb view_bounds(const std::vector<Solid>& solids, std::span<const Vec3> cloth) {
  render::Aabb b = render::bounds_of(cloth);
  for (const render::DrawMesh& m : render::tessellate(solids, b.center(), 1.0f))
    if (!m.gridded) b.extend(render::bounds_of(m.positions));
  return b;
}

}  // namespace drape::view
