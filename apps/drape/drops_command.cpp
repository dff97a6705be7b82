// `drape drops`: one scene dropped from several nearby places, each response's METRICS.md figures
// over the drops. A single drop's jitter_rms moves by a factor of 2-5 when the sheet starts a
// millimetre away (docs/contact.md), so a claim about a response, or a change to one, is judged on
// the geometric mean and the spread of a set of drops rather than on one run.
#include "commands.hpp"
#include "progress.hpp"

#include <drape/contact_response.hpp>
#include <drape/io/mesh_io.hpp>
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace drape::cli {
namespace {

struct DropsArgs {
  std::string scene_file;
  std::vector<std::string> methods{"stable"};
  int drops = 12;
  double spacing = 0.002;
  std::optional<int> frames;
  int threads = 0, jobs = 1;
  std::vector<std::string> overrides;
  std::string json_file;
  bool quiet = false;
};

/// Where drop k starts, relative to the scene as written: a lattice `spacing` apart, 4 along x,
/// then 3 in height, then along z, so drop 0 is the scene itself and 12 drops span 6 x 4 mm.
Vec3 drop_offset(int k, double spacing) {
  const float s = static_cast<float>(spacing);
  return {s * static_cast<float>(k % 4), s * static_cast<float>((k / 4) % 3), s * static_cast<float>(k / 12)};
}

/// The scene with its cloth moved by `offset`, through the document, so each drop is the scene a
/// user would get with the same --set: x and z by cloth.translation, the height by cloth.above.gap
/// where the cloth is placed above a mesh (whose translation keeps y = 0), else by the translation.
io::Scene moved(const io::Scene& scene, const Vec3& offset, int frames) {
  nlohmann::json document = scene.document;
  nlohmann::json& cloth = document["cloth"];
  nlohmann::json translation = cloth.value("translation", nlohmann::json::array({0.0, 0.0, 0.0}));
  const bool above = cloth.contains("above");
  for (int axis = 0; axis < 3; ++axis)
    if (!(above && axis == 1)) translation[axis] = translation[axis].get<double>() + io::decimal(offset[axis]);
  cloth["translation"] = translation;
  if (above) cloth["above"]["gap"] = cloth["above"]["gap"].get<double>() + io::decimal(offset.y());
  io::Scene out = io::parse_scene(document, scene.source, scene.base_dir, &scene);  // its solids, not read again
  out.frames = frames;
  return out;
}

struct Drop {
  int index = 0;
  Vec3 offset = Vec3::Zero();
  std::optional<io::RunResult> result;
  std::string error;  ///< non-empty: the run failed (a guard tripped, the state went non-finite)
};

struct MethodDrops {
  std::string method;
  std::vector<io::Scene> scenes;  ///< one per drop
  std::vector<Drop> drops;
};

/// The figures over a method's drops: the geometric mean of jitter_rms (the drops spread by
/// factors, not by a constant), the median of max_strain, the largest penetration.
struct Spread {
  std::size_t ok = 0, failed = 0, without_window = 0;  ///< runs; of the ok, those with no contact in the window
  std::optional<double> jitter_gmean, jitter_min, jitter_max;
  double penetration_max = 0;
  std::size_t penetrating = 0;  ///< drops with max_penetration over 0.1 mm (issue 8's bound)
  double strain_median = 0, strain_min = 0, strain_max = 0, ms_median = 0;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

Spread spread_of(const std::vector<Drop>& drops) {
  Spread s;
  std::vector<double> jitter, strain, ms;
  for (const Drop& d : drops) {
    if (!d.result) {
      ++s.failed;
      continue;
    }
    ++s.ok;
    const MetricsSummary& m = d.result->metrics;
    if (m.jitter_rms) jitter.push_back(static_cast<double>(*m.jitter_rms));
    else ++s.without_window;
    s.penetration_max = std::max(s.penetration_max, static_cast<double>(m.max_penetration));
    s.penetrating += m.max_penetration > 1e-4f;
    strain.push_back(static_cast<double>(m.max_strain));
    ms.push_back(d.result->ms_per_frame);
  }
  if (!jitter.empty()) {
    // A drop that rests exactly (jitter 0, a flat sheet on a plane) makes the mean 0, as its limit.
    double log_sum = 0.0;
    for (double j : jitter) log_sum += j > 0.0 ? std::log(j) : -std::numeric_limits<double>::infinity();
    s.jitter_gmean = std::exp(log_sum / static_cast<double>(jitter.size()));
    s.jitter_min = *std::min_element(jitter.begin(), jitter.end());
    s.jitter_max = *std::max_element(jitter.begin(), jitter.end());
  }
  if (!strain.empty()) {
    s.strain_median = median(strain);
    s.strain_min = *std::min_element(strain.begin(), strain.end());
    s.strain_max = *std::max_element(strain.begin(), strain.end());
  }
  s.ms_median = median(ms);
  return s;
}

/// Three significant digits; below a millimetre (jitter, penetration) in powers of ten.
std::string number(std::optional<double> v) {
  if (!v) return "n/a";
  char text[32];
  std::snprintf(text, sizeof text, *v != 0.0 && std::abs(*v) < 1e-3 ? "%.2e" : "%.3g", *v);
  return text;
}

void print_table(const io::Scene& scene, const DropsArgs& a, const std::vector<MethodDrops>& methods) {
  std::printf("%s: %d drops %.3g mm apart (4 along x, then 3 in height, then along z), N=%d, %d frames\n",
              scene.name.c_str(), a.drops, a.spacing * 1e3, scene.cloth.grid_columns, methods.front().scenes.front().frames);
  std::printf("  %-9s %5s  %-32s  %-23s  %-26s  %s\n", "method", "drops", "jitter_rms (m): gmean [min, max]",
              "max_penetration (m)", "max_strain: median [min, max]", "ms/frame");
  for (const MethodDrops& m : methods) {
    const Spread s = spread_of(m.drops);
    const std::string jitter = number(s.jitter_gmean) + " [" + number(s.jitter_min) + ", " + number(s.jitter_max) + "]";
    const std::string penetration =
        number(s.penetration_max) + " (" + std::to_string(s.penetrating) + " over 0.1 mm)";
    const std::string strain = number(s.strain_median) + " [" + number(s.strain_min) + ", " + number(s.strain_max) + "]";
    std::printf("  %-9s %5zu  %-32s  %-23s  %-26s  %s\n", m.method.c_str(), s.ok, jitter.c_str(), penetration.c_str(),
                strain.c_str(), number(s.ms_median).c_str());
    if (s.without_window > 0) std::printf("    %zu drop(s) without contact in the jitter window\n", s.without_window);
    for (const Drop& d : m.drops)
      if (!d.error.empty()) std::printf("    drop %d failed: %s\n", d.index, d.error.c_str());
  }
}

nlohmann::json drops_json(const io::Scene& scene, const DropsArgs& a, const std::vector<MethodDrops>& methods) {
  using nlohmann::json;
  auto optional = [](std::optional<double> v) { return v ? json(*v) : json(); };
  json out = json::array();
  for (const MethodDrops& m : methods) {
    const Spread s = spread_of(m.drops);
    json drops = json::array();
    for (const Drop& d : m.drops) {
      json row = {{"drop", d.index},
                  {"offset", {io::decimal(d.offset.x()), io::decimal(d.offset.y()), io::decimal(d.offset.z())}},
                  {"status", d.result ? "ok" : "failed"}};
      if (d.result) row["metrics"] = d.result->summary["metrics"];
      else row["error"] = d.error;
      drops.push_back(std::move(row));
    }
    out.push_back({{"method", m.method},
                   {"drops_ok", s.ok},
                   {"drops_failed", s.failed},
                   {"jitter_rms_gmean", optional(s.jitter_gmean)},
                   {"jitter_rms_min", optional(s.jitter_min)},
                   {"jitter_rms_max", optional(s.jitter_max)},
                   {"max_penetration_max", s.penetration_max},
                   {"drops_over_0.1mm", s.penetrating},
                   {"max_strain_median", s.strain_median},
                   {"max_strain_min", s.strain_min},
                   {"max_strain_max", s.strain_max},
                   {"ms_per_frame_median", s.ms_median},
                   {"drops", std::move(drops)}});
  }
  return {{"drape_version", DRAPE_VERSION}, {"scene", scene.name},     {"source", scene.source},
          {"N", scene.cloth.grid_columns},  {"drops", a.drops},        {"spacing", a.spacing},
          {"frames", methods.front().scenes.front().frames},          {"methods", std::move(out)}};
}

int drops_command(const DropsArgs& a) {
  io::Scene base;
  std::vector<MethodDrops> methods;
  try {
    if (a.jobs > 1 && a.threads != 1 && a.threads != 0)
      throw std::invalid_argument("--jobs " + std::to_string(a.jobs) + " runs each drop on one thread: leave --threads out");
    base = a.scene_file.empty() ? io::load_builtin_scene(a.overrides) : io::load_scene(a.scene_file, a.overrides);
    const int frames = a.frames.value_or(base.frames);
    for (const std::string& name : a.methods) {
      MethodDrops& m = methods.emplace_back();
      m.method = name;
      io::Scene with_method = base;
      with_method.document["method"] = name;
      for (int k = 0; k < a.drops; ++k) {
        m.drops.push_back({k, drop_offset(k, a.spacing), std::nullopt, {}});
        m.scenes.push_back(moved(with_method, m.drops.back().offset, frames));  // refused here, before any run
      }
    }
    if (!a.json_file.empty()) check_json_writable(a.json_file);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape drops: %s\n", e.what());
    return kExitBadInput;
  }
  if (!a.quiet)
    for (const std::string& note : base.notes) std::printf("%s\n", note.c_str());

  // Every (method, drop) run is a task; --jobs of them at once, each on its own thread.
  struct Task {
    MethodDrops* method;
    std::size_t drop;
  };
  std::vector<Task> tasks;
  for (MethodDrops& m : methods)
    for (std::size_t k = 0; k < m.drops.size(); ++k) tasks.push_back({&m, k});
  ProgressBar progress(stderr, !a.quiet);
  std::atomic<std::size_t> next{0};
  std::atomic<int> frames_done{0};
  int frames_total = 0;
  for (const Task& t : tasks) frames_total += t.method->scenes[t.drop].frames;
  std::mutex progress_mutex;
  auto worker = [&] {
    for (std::size_t i = next++; i < tasks.size(); i = next++) {
      const Task& t = tasks[i];
      io::RunOptions options;  // out_dir empty: nothing written
      options.threads = a.jobs > 1 ? 1 : a.threads;
      options.keep_substeps = false;
      options.on_frame = [&](int, int) {
        const int done = ++frames_done;
        const std::lock_guard lock(progress_mutex);
        progress.update(done, frames_total);
      };
      Drop& drop = t.method->drops[t.drop];
      try {
        drop.result = io::run_scene(t.method->scenes[t.drop], options);
      } catch (const std::exception& e) {
        drop.error = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < std::min<int>(a.jobs, static_cast<int>(tasks.size())); ++j) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  progress.finish();

  if (!a.quiet) print_table(base, a, methods);
  if (!a.json_file.empty()) {
    try {
      io::write_file_atomic(a.json_file, drops_json(base, a, methods).dump(2) + "\n");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drape drops: %s\n", e.what());
      return kExitFailure;
    }
  }
  const bool failed = std::any_of(methods.begin(), methods.end(), [](const MethodDrops& m) {
    return std::any_of(m.drops.begin(), m.drops.end(), [](const Drop& d) { return !d.error.empty(); });
  });
  if (failed) std::fprintf(stderr, "drape drops: some drops failed (listed above)\n");
  return failed ? kExitFailure : kExitSuccess;
}

}  // namespace

void add_drops_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<DropsArgs>();
  CLI::App* cmd = app.add_subcommand(
      "drops", "Drop a scene's cloth from several nearby places: each response's METRICS.md figures over the drops");
  cmd->add_option("scene", args->scene_file, "Scene file (JSON, see docs/scenes.md); the built-in default scene if none")
      ->check(CLI::ExistingFile);
  std::vector<std::string> names;
  for (ResponseMethod m : all_response_methods()) names.emplace_back(to_string(m));
  cmd->add_option("--method,-m", args->methods, "Contact responses (baseline, proposed, stable)")
      ->delimiter(',')
      ->check(CLI::IsMember(names))
      ->capture_default_str();
  cmd->add_option("--drops", args->drops, "Drops per response (drop 0 is the scene as written)")
      ->check(number_from(1, false))
      ->capture_default_str();
  cmd->add_option("--spacing", args->spacing, "Distance between neighbouring drops' starts (m)")
      ->check(number_from(0.0, true))
      ->capture_default_str();
  cmd->add_option("--frames", args->frames, "Frames per drop (instead of the scene's duration)")->check(number_from(1, false));
  cmd->add_option("--set", args->overrides, "Override a scene field: KEY=VALUE (docs/scenes.md)")->type_name("KEY=VALUE");
  cmd->add_option("--threads,-j", args->threads, "Worker threads of each drop (0: all cores)")->check(number_from(0, false));
  cmd->add_option("--jobs", args->jobs, "Drops run at once, each on one thread")
      ->check(number_from(1, false))
      ->capture_default_str();
  cmd->add_option("--json", args->json_file, "Also write every drop's figures and the spreads to FILE");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress bar and no table (with --json)");
  cmd->footer(
      "Drop k starts moved by spacing x (k mod 4, floor(k/4) mod 3, floor(k/12)) along x, height and z: the x and z\n"
      "through cloth.translation, the height through it too or, where the scene places the cloth above a mesh,\n"
      "through cloth.above.gap; drop 0 is the scene as written. Over each response's drops: jitter_rms as a geometric\n"
      "mean with its range (one drop's moves by a factor of 2-5 between starts a millimetre apart), max_penetration\n"
      "the largest and how many drops exceed 0.1 mm, max_strain the median and range, ms/frame the median.\n"
      "Nothing is written but --json. A drop that fails (a guard tripped) is listed and the exit code is 1.");
  cmd->final_callback([args, &exit_code] { exit_code = drops_command(*args); });
}

}  // namespace drape::cli
