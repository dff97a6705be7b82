#include <drape/io/mesh_io.hpp>
#include <drape/render/offscreen.hpp>
#include <drape/report/render_run.hpp>

#include "process.hpp"

#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace drape::report {
namespace fs = std::filesystem;

std::string frame_png_name(int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%05d.png", frame);
  return name;
}

RunExtent run_extent(const io::RunDirectory& run) {
  RunExtent e;
  e.start = e.travel = render::bounds_of(io::read_mesh(run.frames.front().file).positions);
  e.travel.extend(render::bounds_of(io::read_mesh(run.frames.back().file).positions));
  return e;
}

RenderRunResult render_run(const io::RunDirectory& run, const RenderRunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.mp4 && !in_path("ffmpeg")) throw std::runtime_error("--mp4: ffmpeg is not installed (apt-get install ffmpeg)");
  RenderRunResult result;
  result.out_dir = options.out_dir.empty() ? run.dir / "render" : options.out_dir;
  const RunExtent extent = run_extent(run);
  render::OffscreenScene scene(run.scene.solids, extent.start, extent.travel, options.width, options.height,
                               options.camera);
  result.renderer = scene.description();
  fs::create_directories(result.out_dir);
  const int total = static_cast<int>(run.frames.size());
  for (const io::RunFrame& frame : run.frames) {
    const ClothMesh mesh = io::read_mesh(frame.file);
    render::write_png(result.out_dir / frame_png_name(frame.index), scene.render(mesh.positions, mesh.triangles));
    ++result.frames;
    if (options.on_frame) options.on_frame(result.frames, total);
  }
  if (options.mp4) {
    const int spacing = run.frames.size() > 1 ? run.frames[1].index - run.frames[0].index : 1;
    result.video = result.out_dir / "video.mp4";
    encode_mp4(result.out_dir, 1.0 / (spacing * static_cast<double>(run.scene.step.dt)), result.video);
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

void encode_mp4(const fs::path& png_dir, double fps, const fs::path& file) {
  const int code = run_process({"ffmpeg", "-y", "-loglevel", "error", "-framerate", std::to_string(fps),
                                "-pattern_type", "glob", "-i", (png_dir / "*.png").string(), "-vf",
                                "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
                                file.string()});
  if (code != 0) throw std::runtime_error(file.string() + ": ffmpeg failed (exit " + std::to_string(code) + ")");
}

}  // namespace drape::report
