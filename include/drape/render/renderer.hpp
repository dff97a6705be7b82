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
#include <string>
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

/// Unlit marks drawn over the picture (a viewer's overlays), colours linear RGB with alpha:
/// triangles, lines and points on the surfaces they mark, pulled a little towards the eye so that
/// they win the depth test there; `on_top` points over everything, so that marks inside a solid show.
struct Overlay {
  struct Batch {
    std::vector<Vec3> positions;
    std::vector<Eigen::Vector4f> colours;  ///< one per position
    void add(const Vec3& p, const Eigen::Vector4f& colour) {
      positions.push_back(p);
      colours.push_back(colour);
    }
    void clear() {
      positions.clear();
      colours.clear();
    }
  };
  Batch triangles, lines, points, on_top;  ///< three, two, one and one position per primitive
  float point_size = 5.0f;                  ///< pixels
  bool empty() const {
    return triangles.positions.empty() && lines.positions.empty() && points.positions.empty() &&
           on_top.positions.empty();
  }
  void clear() {
    triangles.clear();
    lines.clear();
    points.clear();
    on_top.clear();
  }
};

/// What a picture may trade for speed. Software OpenGL (llvmpipe) fills pixels about a hundred
/// times slower than a GPU: an interactive viewer there wants the cheap settings.
struct Quality {
  int shadow_size = 2048;     ///< texels of the square shadow map
  bool soft_shadows = true;   ///< 3 x 3 percentage-closer filtering, else one bilinear comparison
  static Quality fast() { return {512, false}; }
};

/// The current OpenGL context's renderer (GL_RENDERER), e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
std::string renderer_name();
/// Whether the current OpenGL context renders in software (Mesa's llvmpipe, softpipe or swrast).
bool software_rendering();

/// The static part of a picture: the solids (and a ground grid when the scene has no plane of its
/// own), tessellated around `bounds`, the region the camera and the shadow map cover.
std::vector<DrawMesh> scene_meshes(const std::vector<Solid>& solids, const Aabb& bounds);

class Renderer {
 public:
  /// Creates the programs, the shadow map and the offscreen framebuffers of this size.
  Renderer(int width, int height, Palette palette = {}, Quality quality = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Uploads the static meshes; `bounds` is what the shadow map covers.
  void set_scene(const std::vector<DrawMesh>& meshes, const Aabb& bounds);
  /// Moves the region the shadow map covers (a camera that follows the cloth).
  void set_shadow_region(const Aabb& bounds);
  /// Draws into the framebuffer bound now, over a viewport of the renderer's size.
  void draw(const ClothView& cloth, const Camera& camera, const Overlay* overlay = nullptr);
  /// Draws offscreen at `scale` (0..1] of the renderer's size and stretches the picture (bilinear)
  /// over the renderer's size of the framebuffer bound now: a viewer's lower render resolution,
  /// which costs a software rasterizer scale^2 as much.
  void draw_scaled(const ClothView& cloth, const Camera& camera, const Overlay* overlay, float scale);
  /// Draws offscreen (multisampled) and reads the picture back.
  Image render(const ClothView& cloth, const Camera& camera, const Overlay* overlay = nullptr);

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Gl;  // OpenGL objects, kept out of this header so users need no GL headers
  std::unique_ptr<Gl> gl_;
  void draw_overlay(const Overlay& overlay, const Eigen::Matrix4f& view_projection);
  void draw_viewport(const ClothView& cloth, const Camera& camera, const Overlay* overlay, int width, int height);
  int width_, height_;
  Palette palette_;
  Quality quality_;
  Aabb bounds_;
};

}  // namespace drape::render
