#pragma once
// The drawing shared by `drape render` (offscreen) and an interactive viewer (on screen): shaded
// two-sided cloth with smooth normals and a distinct back-face colour, the solids, a ground grid,
// a directional light with a soft (percentage-closer filtered) shadow map and a hemispherical
// ambient term, so that where cloth touches a solid stays readable. Needs a current OpenGL 3.3
// core context (HeadlessContext, or a window's).
#include <drape/render/geometry.hpp>
#include <drape/render/image.hpp>

#include <memory>
#include <span>
#include <vector>

namespace drape::render {

struct ClothView {
  std::span<const Vec3> positions;
  std::span<const Triangle> triangles;
};

/// Colours in linear RGB, 0..1.
struct Palette {
  Vec3 cloth_front = Vec3(0.86f, 0.34f, 0.22f);
  Vec3 cloth_back = Vec3(0.22f, 0.42f, 0.80f);
  Vec3 solid = Vec3(0.70f, 0.70f, 0.68f);
  Vec3 ground = Vec3(0.82f, 0.82f, 0.80f);
  Vec3 background = Vec3(0.93f, 0.94f, 0.95f);
};

/// The static part of a picture: the solids (and a ground grid when the scene has no plane of its
/// own), tessellated around `bounds`, the region the camera and the shadow map cover.
std::vector<DrawMesh> scene_meshes(const std::vector<Solid>& solids, const Aabb& bounds);

class Renderer {
 public:
  /// Creates the programs, the shadow map and an offscreen multisampled framebuffer of this size.
  Renderer(int width, int height, Palette palette = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Uploads the static meshes; `bounds` is what the shadow map covers.
  void set_scene(const std::vector<DrawMesh>& meshes, const Aabb& bounds);
  /// Moves the region the shadow map covers (a camera that follows the cloth).
  void set_shadow_region(const Aabb& bounds);
  /// Draws into the framebuffer bound now, over a viewport of the renderer's size.
  void draw(const ClothView& cloth, const Camera& camera);
  /// Draws offscreen and reads the picture back.
  Image render(const ClothView& cloth, const Camera& camera);

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Gl;  // OpenGL objects, kept out of this header so users need no GL headers
  std::unique_ptr<Gl> gl_;
  int width_, height_;
  Palette palette_;
  Aabb bounds_;
};

}  // namespace drape::render
