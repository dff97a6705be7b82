#include <drape/render/offscreen.hpp>

namespace drape::render {
namespace {

/// Travel beyond this many times the starting region's radius makes the camera follow.
constexpr float kFollowBeyond = 2.0f;

/// The bounds of the bounded solids (planes extend to wherever one looks).
Aabb solid_bounds(const std::vector<Solid>& solids, const Vec3& focus) {
  Aabb b;
  for (const DrawMesh& m : tessellate(solids, focus, 1.0f))
    if (!m.gridded) b.extend(bounds_of(m.positions));
  return b;
}

Aabb with(Aabb a, const Aabb& b) {
  if (!b.empty()) a.extend(b);
  return a;
}

}  // namespace

OffscreenScene::OffscreenScene(const std::vector<Solid>& solids, const Aabb& start, const Aabb& travel, int width,
                               int height, std::optional<Camera> camera)
    : renderer_(width, height), solids_(solid_bounds(solids, start.center())) {
  const Aabb start_region = with(start, solids_), whole = with(with(travel, start), solids_);
  follow_ = !camera && whole.radius() > kFollowBeyond * start_region.radius();
  // The ground patch covers all the travel; the camera frames the start when it will follow.
  renderer_.set_scene(scene_meshes(solids, whole), follow_ ? start_region : whole);
  const float aspect = static_cast<float>(width) / static_cast<float>(height);
  camera_ = camera ? *camera : frame_camera(follow_ ? start_region : whole, aspect);
}

Image OffscreenScene::render(std::span<const Vec3> positions, std::span<const Triangle> triangles,
                             std::optional<Aabb> focus) {
  if (follow_) {
    const Aabb region = focus ? *focus : bounds_of(positions);
    const Vec3 offset = camera_.eye - camera_.target;
    camera_.target = region.center();
    camera_.eye = camera_.target + offset;
    renderer_.set_shadow_region(region);
  }
  return renderer_.render({positions, triangles}, camera_);
}

}  // namespace drape::render
