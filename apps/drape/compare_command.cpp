// `drape compare`: every contact response on the same scenes, and a report (drape/report/compare.hpp).
#include "commands.hpp"

#include <drape/io/run.hpp>
#include <drape/report/compare.hpp>

#include <cstdio>
#include <memory>

namespace drape::cli {
namespace {

struct CompareArgs {
  std::vector<std::string> scenes;
  std::string out_dir, sweep;
  std::optional<int> n, substeps, frames;
  int threads = 0;
  bool paper = false, force = false, quiet = false;
};

int compare_command(const CompareArgs& a) {
  drape::report::CompareOptions options;
  drape::report::ComparePlan plan;
  try {
    options.scenes.assign(a.scenes.begin(), a.scenes.end());
    options.n = a.n;
    options.substeps = a.substeps;
    options.frames = a.frames;
    options.threads = a.threads;
    if (!a.sweep.empty()) options.sweep = drape::report::parse_sweep(a.sweep);
    if (a.paper) {
      // The SCENES.md set, a substep sweep on the plane, and the committed document.
      options.scenes = drape::report::paper_scenes("scenes");
      if (!options.sweep) options.sweep = drape::report::parse_sweep("substeps=1,2,5,10");
      options.sweep_scene = "plane";
      options.paper_doc = "docs/paper-reproduction.md";
      options.still_width = 240;
      options.still_height = 180;
    }
    options.out_dir = !a.out_dir.empty() ? a.out_dir : a.paper ? "out/paper" : "out/compare";
    if (!a.quiet) options.log = [](const std::string& line) { std::fprintf(stderr, "drape compare: %s\n", line.c_str()); };
    plan = drape::report::plan_compare(options);
    drape::io::prepare_output_dir(options.out_dir, a.force);
    // prepare_output_dir makes a run's frames/ folder; a comparison keeps its frames per run.
    std::filesystem::remove(options.out_dir / "frames");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape compare: %s\n", e.what());
    return kExitBadInput;
  }
  try {
    const drape::report::CompareResult r = drape::report::run_compare(plan);
    if (!a.quiet) {
      std::printf("wrote %s and %s\n", r.report_md.c_str(), r.report_html.c_str());
      if (a.paper) std::printf("wrote %s\n", options.paper_doc.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape compare: %s\n", e.what());
    return kExitFailure;
  }
  return kExitSuccess;
}

}  // namespace

void add_compare_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand(
      "compare", "Run every contact response on the same scenes and write report.md/.html, plots and stills");
  // Scene files are checked by the scene loader, whose one-line errors name the file.
  auto* scenes = cmd->add_option("scenes", args->scenes, "Scene files (JSON)");
  cmd->add_option("--out,-o", args->out_dir, "Output directory (default: out/compare, or out/paper with --paper)");
  cmd->add_option("--n", args->n, "Cloth resolution N (N x N vertices) for every scene")->check(CLI::Range(2, 16384));
  cmd->add_option("--substeps", args->substeps, "Substeps per frame for every scene")->check(CLI::PositiveNumber);
  cmd->add_option("--frames", args->frames, "Frames to simulate (instead of each scene's duration)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--sweep", args->sweep, "KEY=V1,V2,...: also run each value (KEY substeps, n, mu or a scene field)")
      ->type_name("KEY=VALUES");
  cmd->add_option("--threads,-j", args->threads, "Worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--paper", args->paper,
                "The SCENES.md set from scenes/ with a substep sweep on plane; also writes docs/paper-reproduction.md")
      ->excludes(scenes);
  cmd->add_flag("--force,-f", args->force, "Write into a non-empty output directory");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress lines and no summary");
  cmd->final_callback([args, &exit_code] { exit_code = compare_command(*args); });
}

}  // namespace drape::cli
