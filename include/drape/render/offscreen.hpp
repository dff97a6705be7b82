#pragma once
// Everything needed to draw one scene headless: the context, the renderer with the scene's solids
// uploaded, and the camera. What `drape render`, `drape run --render` and the stills of
// `drape compare` draw with.
//
// The camera is fixed (so trembling shows as motion against a still background) unless the cloth
// travels far beyond where it starts (a sheet sliding down an incline): then it keeps its direction
// and distance and follows the cloth.
#include <drape/render/context.hpp>
#include <drape/render/renderer.hpp>

#include <optional>

namespace drape::render {

class OffscreenScene {
 public:
  /// `start`: the cloth's bounds at the beginning; `travel`: over everything that will be drawn
  /// (the same as `start` when unknown). With the bounded solids they set the framing, the ground
  /// patch and the shadow map. A given `camera` is used as it is.
  OffscreenScene(const std::vector<Solid>& solids, const Aabb& start, const Aabb& travel, int width, int height,
                 std::optional<Camera> camera = std::nullopt);

  /// `focus`: the cloth's bounds to follow, when the camera follows (default: these positions').
  Image render(std::span<const Vec3> positions, std::span<const Triangle> triangles,
               std::optional<Aabb> focus = std::nullopt);
  std::string description() const { return context_.description(); }

 private:
  HeadlessContext context_;  // first: the renderer's GL objects need it, and die before it
  Renderer renderer_;
  Camera camera_;
  Aabb solids_;          ///< bounds of the bounded solids
  bool follow_ = false;
};

}  // namespace drape::render
