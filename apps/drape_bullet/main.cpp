// drape-bullet: a scene run in Bullet's btSoftBody (drape/bullet/bullet_cloth.hpp), with the same
// METRICS.md figures `drape run` prints, measured by the same code. Exit codes as drape's: 0
// success, 1 the run failed, 2 bad input (options, scene, a solid Bullet cannot be given).
#include <drape/bullet/bullet_cloth.hpp>
#include <drape/io/mesh_io.hpp>
#include <drape/io/run.hpp>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

std::string show(const std::optional<float>& v) {
  if (!v) return "n/a";
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", static_cast<double>(*v));
  return text;
}

void print_table(const drape::io::Scene& scene, const drape::bullet::BulletRun& r) {
  const drape::MetricsSummary& m = r.metrics;
  const int version = drape::bullet::bullet_version();
  std::printf("%s in Bullet %d.%02d (btSoftBody): N=%d, %d substeps, %d iterations, 1 thread, %d frames (%.2f s)\n",
              scene.name.c_str(), version / 100, version % 100, scene.cloth.grid_columns, scene.step.substeps,
              scene.step.iterations, scene.frames, scene.frames * static_cast<double>(scene.step.dt));
  std::printf("  %-18s %10s  %s\n", "metric", "value", "unit");
  auto row = [](const char* name, const std::string& value, const char* unit) {
    std::printf("  %-18s %10s  %s\n", name, value.c_str(), unit);
  };
  char ms[32];
  std::snprintf(ms, sizeof ms, "%.3f", r.ms_per_frame);
  row("ms_per_frame", ms, "ms (median)");
  row("max_penetration", show(m.max_penetration), "m");
  row("jitter_rms", show(m.jitter_rms), "m per substep");
  row("normal_std", show(m.normal_std), "m");
  row("normal_speed_rms", show(m.normal_speed_rms), "m/s");
  row("max_strain", show(m.max_strain), "1");
  if (m.slide_accel) row("slide_accel", show(m.slide_accel), "m/s^2");
  if (m.slide_accel_ratio) row("slide_accel_ratio", show(m.slide_accel_ratio), "1");
}

nlohmann::json summary_json(const drape::io::Scene& scene, const drape::bullet::BulletRun& r) {
  const int version = drape::bullet::bullet_version();
  return {{"engine", "bullet"},
          {"bullet_version", std::to_string(version / 100) + "." + std::to_string(version % 100)},
          {"scene", scene.name},
          {"source", scene.source},
          {"N", scene.cloth.grid_columns},
          {"vertices", scene.cloth.positions.size()},
          {"triangles", scene.cloth.triangles.size()},
          {"dt", drape::io::decimal(scene.step.dt)},
          {"substeps", scene.step.substeps},
          {"iterations", scene.step.iterations},
          {"threads", 1},
          {"frames", scene.frames},
          {"metrics", drape::io::metrics_json(r.metrics, r.ms_per_frame)},
          {"frame_ms", r.frame_ms}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"drape-bullet: a drape scene run in Bullet's btSoftBody, measured with drape's METRICS.md metrics"};
  std::string scene_file, json_file;
  std::vector<std::string> overrides;
  std::optional<int> frames;
  app.add_option("scene", scene_file, "Scene file (default: the built-in scene)")->check(CLI::ExistingFile);
  app.add_option("--set", overrides, "Override a scene value, KEY=VALUE (e.g. cloth.resolution=64)");
  app.add_option("--frames", frames, "Frames to run (default: the scene's)")->check(CLI::Range(1, 100000000));
  app.add_option("--json", json_file, "Also write the settings, metrics and frame times to this JSON file");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "drape-bullet: %s (see drape-bullet --help)\n", e.what());
    return kExitBadInput;
  }

  drape::io::Scene scene;
  try {
    scene = scene_file.empty() ? drape::io::load_builtin_scene(overrides) : drape::io::load_scene(scene_file, overrides);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape-bullet: %s\n", e.what());
    return kExitBadInput;
  }
  if (frames) scene.frames = *frames;
  try {
    const drape::bullet::BulletRun run = drape::bullet::run_bullet(scene);
    print_table(scene, run);
    if (!json_file.empty()) drape::io::write_file_atomic(json_file, summary_json(scene, run).dump(2) + "\n");
  } catch (const std::invalid_argument& e) {  // a solid Bullet cannot be given
    std::fprintf(stderr, "drape-bullet: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape-bullet: %s\n", e.what());
    return kExitFailure;
  }
  return 0;
}
