// `drape run`: simulate a scene and write its run directory (see drape/io/run.hpp).
#include "commands.hpp"
#include "progress.hpp"

#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>
#include <drape/render/offscreen.hpp>
#include <drape/report/render_run.hpp>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace drape::cli {
namespace {
struct RunArgs {
  std::string scene_file;
  std::optional<std::string> method, format;
  std::string out_dir;
  std::optional<int> frames;
  std::optional<double> seconds;
  int threads = 0;
  int checkpoint_every = 10;
  std::string resume_dir;
  std::vector<std::string> overrides;
  bool quiet = false, force = false, render = false;
};

// SIGINT / SIGTERM ask the run to stop after the frame it is in (RunOptions::stop); the handler
// is reset to the default at once, so a second Ctrl-C ends drape without waiting.
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler stores to it");
std::atomic<bool> stop_requested{false};
volatile std::sig_atomic_t stop_signal = 0;

extern "C" void request_stop(int signal) {
  stop_signal = signal;
  stop_requested.store(true);
}

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = request_stop;
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  for (const int signal : {SIGINT, SIGTERM}) sigaction(signal, &action, nullptr);
}

/// Command-line choices become part of the scene document, so scene.json records what was run
/// and the scene validation checks them like any other field.
std::vector<std::string> command_line_overrides(const RunArgs& a) {
  std::vector<std::string> out = a.overrides;
  if (a.method) out.push_back("method=\"" + *a.method + "\"");
  if (a.format) out.push_back("output.format=\"" + *a.format + "\"");
  return out;
}

drape::io::Scene load(const RunArgs& a) {
  const auto overrides = command_line_overrides(a);
  drape::io::Scene scene =
      a.scene_file.empty() ? drape::io::load_builtin_scene(overrides) : drape::io::load_scene(a.scene_file, overrides);
  if (a.frames || a.seconds) {
    scene.frames = a.frames ? *a.frames : static_cast<int>(std::lround(*a.seconds / scene.step.dt));
    if (scene.frames < 1) throw CLI::ValidationError("--seconds", "runs no frame at this time step");
    scene.document.erase("duration");
    scene.document["frames"] = scene.frames;
  }
  return scene;
}

void print_summary(const drape::io::Scene& scene, const drape::io::RunResult& r, const std::string& out_dir) {
  const auto& m = r.metrics;
  auto opt = [](const std::optional<float>& v) {
    char text[32];
    if (!v) return std::string("n/a");
    std::snprintf(text, sizeof text, "%.3g", static_cast<double>(*v));
    return std::string(text);
  };
  std::printf("%s: %s, N=%d, %d substeps, %d threads\n", scene.name.c_str(),
              std::string(drape::to_string(scene.step.method)).c_str(), scene.cloth.grid_columns,
              scene.step.substeps, r.threads);
  std::printf("  %d frames (%.2f s simulated) in %.2f s, %.3f ms per frame (median)\n", r.frames,
              r.frames * static_cast<double>(scene.step.dt), r.wall_s, r.ms_per_frame);
  std::printf("  max_penetration %.3g m  jitter_rms %s m  normal_std %s m  max_strain %.3g", m.max_penetration,
              opt(m.jitter_rms).c_str(), opt(m.normal_std).c_str(), m.max_strain);
  if (m.slide_accel_ratio) std::printf("  slide_accel_ratio %s", opt(m.slide_accel_ratio).c_str());
  std::printf("\n");
  if (!out_dir.empty()) std::printf("  wrote %s/ (frames/, metrics.csv, summary.json)\n", out_dir.c_str());
}

int run_command(const RunArgs& a) {
  drape::io::Scene scene;
  std::string out_dir;
  std::optional<drape::io::Checkpoint> resume;
  try {
    if (a.resume_dir.empty()) {
      scene = load(a);
      out_dir = a.out_dir.empty() ? "out/" + scene.name : a.out_dir;
      drape::io::prepare_output_dir(out_dir, a.force);
    } else {
      drape::io::ResumePoint point = drape::io::prepare_resume(a.resume_dir);
      scene = std::move(point.scene);
      resume = std::move(point.checkpoint);
      out_dir = a.resume_dir;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape run: %s\n", e.what());
    return kExitBadInput;
  }
  if (!a.quiet)
    for (const std::string& note : scene.notes) std::printf("%s\n", note.c_str());
  for (const std::string& warning : scene.warnings) std::fprintf(stderr, "drape run: warning: %s\n", warning.c_str());
  drape::cli::ProgressBar progress(stderr, !a.quiet);
  drape::io::RunOptions options;
  options.out_dir = out_dir;
  options.force = a.force;
  options.threads = a.threads;
  options.checkpoint_every = a.checkpoint_every;
  options.keep_substeps = false;  // the rows go to metrics.csv: memory stays flat however long the run
  options.stop = &stop_requested;
  options.on_frame = [&](int done, int total) { progress.update(done, total); };
  install_stop_handlers();
  try {
    // --render: each frame the run keeps is also drawn to OUT/render/NNNNN.png as it is made.
    std::unique_ptr<drape::render::OffscreenScene> renderer;
    if (a.render) {
      const drape::render::Aabb start = drape::render::bounds_of(scene.cloth.positions);
      renderer = std::make_unique<drape::render::OffscreenScene>(scene.solids, start, start, 800, 600);
      std::filesystem::create_directories(std::filesystem::path(out_dir) / "render");
      options.on_output_frame = [&](int frame, const drape::ClothState& state) {
        drape::render::write_png(std::filesystem::path(out_dir) / "render" / drape::report::frame_png_name(frame),
                                 renderer->render(state.x, scene.cloth.triangles));
      };
    }
    const drape::io::RunResult result = drape::io::run_scene(scene, options, resume ? &*resume : nullptr);
    progress.finish();
    if (result.interrupted) {
      std::fprintf(stderr, "drape run: interrupted after frame %d of %d; continue with: drape run --resume %s\n",
                   result.frames, scene.frames, out_dir.c_str());
      return 128 + static_cast<int>(stop_signal);  // the shell's code for death by that signal
    }
    if (!a.quiet) print_summary(scene, result, out_dir);
  } catch (const std::exception& e) {
    progress.finish();
    std::fprintf(stderr, "drape run: %s\n", e.what());
    return kExitFailure;
  }
  return kExitSuccess;
}

}  // namespace

void add_run_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "Simulate a JSON scene and write meshes, metrics.csv and summary.json");
  // What defines a run: a resumed run takes all of it from its directory.
  std::vector<CLI::Option*> scene_options;
  scene_options.push_back(
      run->add_option("scene", args->scene_file, "Scene file (JSON, see docs/scenes.md); the built-in default scene if none")
          ->check(CLI::ExistingFile));
  std::vector<std::string> methods;
  for (ResponseMethod m : all_response_methods()) methods.emplace_back(to_string(m));
  scene_options.push_back(
      run->add_option("--method,-m", args->method,
                      "Contact response: baseline (v = v + v_c), proposed (v = v_t + v_c) or stable (proposed plus "
                      "the vertices' and tips' contacts inside the solve and damping)")
          ->check(CLI::IsMember(methods)));
  scene_options.push_back(run->add_option("--out,-o", args->out_dir, "Output directory (default: out/<scene name>)"));
  auto* frames = run->add_option("--frames", args->frames, "Frames to simulate (overrides the scene's duration)")
                     ->check(number_from(1, false));
  scene_options.push_back(frames);
  scene_options.push_back(run->add_option("--seconds", args->seconds, "Seconds to simulate (overrides the scene's duration)")
                              ->check(number_from(0.0, true))
                              ->excludes(frames));
  scene_options.push_back(
      run->add_option("--format", args->format, "Mesh format of the frames")->check(CLI::IsMember({"obj", "ply"})));
  run->add_option("--threads,-j", args->threads, "Worker threads (0: all cores)")->check(number_from(0, false));
  scene_options.push_back(
      run->add_option("--set", args->overrides, "Override a scene field: KEY=VALUE, KEY a dotted path (cloth.resolution=64)")
          ->type_name("KEY=VALUE"));
  run->add_flag("--quiet,-q", args->quiet, "No progress bar and no summary");
  scene_options.push_back(run->add_flag("--force,-f", args->force, "Write into a non-empty output directory"));
  scene_options.push_back(
      run->add_flag("--render", args->render, "Also render each written frame to OUT/render/NNNNN.png (800x600, headless)"));
  run->add_option("--checkpoint-every", args->checkpoint_every,
                  "Frames between checkpoints (DIR/checkpoint.bin, for --resume); 0: only when interrupted")
      ->check(number_from(0, false));
  auto* resume = run->add_option("--resume", args->resume_dir,
                                 "Continue the interrupted run in DIR from its last checkpoint (same scene, same result)")
                     ->type_name("DIR")
                     ->check(CLI::ExistingDirectory);
  for (CLI::Option* option : scene_options) resume->excludes(option);

  run->final_callback([args, &exit_code] { exit_code = run_command(*args); });
}

}  // namespace drape::cli
