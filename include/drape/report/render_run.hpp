#pragma once
// Rendering a finished run directory to PNG frames (and an H.264 video): `drape render`.
#include <drape/io/run_dir.hpp>
#include <drape/render/geometry.hpp>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

namespace drape::report {

struct RenderRunOptions {
  std::filesystem::path out_dir;  ///< empty: RUN_DIR/render
  int width = 800, height = 600;
  std::optional<render::Camera> camera;  ///< empty: framed on the run (run_extent)
  bool mp4 = false;                      ///< also encode OUT/video.mp4 with ffmpeg
  std::function<void(int, int)> on_frame;  ///< (frames rendered, frames in all)
};

struct RenderRunResult {
  int frames = 0;
  std::filesystem::path out_dir, video;
  std::string renderer;  ///< GL_RENDERER, GL_VERSION
  double seconds = 0;
};

/// "NNNNN.png": the picture of frame `frame`, named like the frame's mesh.
std::string frame_png_name(int frame);

/// Where the cloth starts (its first frame) and where it travels (its first and last frames).
struct RunExtent {
  render::Aabb start, travel;
};
RunExtent run_extent(const io::RunDirectory& run);

/// Renders every frame to OUT/NNNNN.png (the frame's number). Throws render::ContextError without
/// OpenGL, io::MeshError on an unreadable frame, std::runtime_error when ffmpeg fails.
RenderRunResult render_run(const io::RunDirectory& run, const RenderRunOptions& options);

/// Encodes DIR/*.png, in name order, at `fps` into `file` (H.264, yuv420p, even dimensions).
void encode_mp4(const std::filesystem::path& png_dir, double fps, const std::filesystem::path& file);

}  // namespace drape::report
