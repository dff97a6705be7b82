#pragma once
// `drape compare`: every contact response (all_response_methods()) on the same scenes with the same
// settings, their frames interleaved in one process so that their timings share the machine's state,
// then a report: the METRICS.md table with each method's ratio to the baseline, the cost per frame,
// plots (tools/plot_compare.py, python3-matplotlib), rendered stills, and optional sweeps.
//
// Two phases, so that bad input is refused before anything is written or run:
// plan_compare() loads and validates every scene variant; run_compare() runs and writes.
#include <drape/io/scene.hpp>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace drape::report {

/// --sweep KEY=V1,V2,...: KEY is `substeps`, `n` (cloth.resolution), `mu` (the friction of every
/// solid) or any scene field by its dotted path (docs/scenes.md).
struct Sweep {
  std::string key;
  std::vector<std::string> values;
};
/// Throws std::invalid_argument with a one-line message naming the option.
Sweep parse_sweep(std::string_view text);

struct CompareOptions {
  std::vector<std::filesystem::path> scenes;
  std::filesystem::path out_dir = "out/compare";
  std::optional<int> n, substeps, frames;
  std::optional<Sweep> sweep;
  std::string sweep_scene;  ///< empty: sweep every scene; else only the scene of this name
  int threads = 0;          ///< 0: all cores
  int still_width = 320, still_height = 240;
  /// Non-empty: also write this markdown (the paper reproduction, with the claims judged) and its
  /// images in the folder of the same name without the extension.
  std::filesystem::path paper_doc;
  std::function<void(const std::string&)> log;  ///< progress lines
};

/// One simulation: a scene variant run with one response.
struct PlannedRun {
  std::string method;
  io::Scene scene;
  std::filesystem::path dir;
};
/// The responses on one variant of a scene (the scene's own settings, or one swept value).
struct PlannedVariant {
  std::string value;  ///< the swept value; empty for the main comparison
  std::vector<PlannedRun> runs;
};
struct PlannedScene {
  std::string name;
  std::filesystem::path file, dir;
  PlannedVariant main;
  std::optional<Sweep> sweep;
  std::vector<PlannedVariant> sweep_variants;
};
struct ComparePlan {
  CompareOptions options;
  std::vector<PlannedScene> scenes;
};

/// The SCENES.md set under `scenes_dir` (plane, incline, incline_friction, sphere, table, and mesh
/// once it exists). Throws std::invalid_argument naming a missing file.
std::vector<std::filesystem::path> paper_scenes(const std::filesystem::path& scenes_dir);

/// Loads every scene variant (throws io::SceneError or std::invalid_argument); writes nothing.
ComparePlan plan_compare(const CompareOptions& options);

struct CompareResult {
  std::filesystem::path report_md, report_html;
  bool plotted = false;
  std::string plot_note;  ///< why there are no plots, when there are none
};
/// Runs the plan and writes the report into options.out_dir (which must be prepared). Throws
/// io::RunError (a simulation failed) or std::runtime_error (rendering, plotting).
CompareResult run_compare(const ComparePlan& plan);

}  // namespace drape::report
