// `drape render`: draw the frames of a finished run to PNG (and a video), headless.
#include "commands.hpp"
#include "progress.hpp"

#include <drape/io/run_dir.hpp>
#include <drape/render/context.hpp>
#include <drape/report/render_run.hpp>

#include <cstdio>
#include <memory>

namespace drape::cli {
namespace {

struct RenderArgs {
  std::string run_dir, out_dir, camera;
  int width = 800, height = 600;
  bool mp4 = false, quiet = false;
};

int render_command(const RenderArgs& a) {
  drape::report::RenderRunOptions options;
  drape::io::RunDirectory run;
  try {
    run = drape::io::open_run_directory(a.run_dir);
    if (!a.camera.empty()) options.camera = drape::render::parse_camera(a.camera);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape render: %s\n", e.what());
    return kExitBadInput;
  }
  options.out_dir = a.out_dir;
  options.width = a.width;
  options.height = a.height;
  options.mp4 = a.mp4;
  ProgressBar progress(stderr, !a.quiet);
  options.on_frame = [&](int done, int total) { progress.update(done, total); };
  try {
    const drape::report::RenderRunResult r = drape::report::render_run(run, options);
    progress.finish();
    if (!a.quiet) {
      std::printf("rendered %d frames of %s at %dx%d in %.1f s (%s)\n  wrote %s/\n", r.frames, a.run_dir.c_str(),
                  a.width, a.height, r.seconds, r.renderer.c_str(), r.out_dir.c_str());
      if (!r.video.empty()) std::printf("  wrote %s\n", r.video.c_str());
    }
  } catch (const std::exception& e) {
    progress.finish();
    std::fprintf(stderr, "drape render: %s\n", e.what());
    return kExitFailure;
  }
  return kExitSuccess;
}

}  // namespace

void add_render_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", "Render the frames of a run directory to PNG (headless OpenGL)");
  cmd->add_option("run_dir", args->run_dir, "A run directory written by `drape run`")->required();
  cmd->add_option("--out,-o", args->out_dir, "Output directory (default: RUN_DIR/render)");
  cmd->add_option("--width", args->width, "Image width in pixels")->check(CLI::Range(16, 8192));
  cmd->add_option("--height", args->height, "Image height in pixels")->check(CLI::Range(16, 8192));
  cmd->add_option("--camera", args->camera, "EX,EY,EZ,TX,TY,TZ[,FOV]: eye, target, vertical FOV in degrees "
                                            "(default: framed on the run)");
  cmd->add_flag("--mp4", args->mp4, "Also encode RUN_DIR/render/video.mp4 (H.264, ffmpeg)");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress bar and no summary");
  cmd->final_callback([args, &exit_code] { exit_code = render_command(*args); });
}

}  // namespace drape::cli
