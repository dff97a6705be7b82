// `drape bench`: the Speed issue's table — ms per frame, vertex-substeps per second, the phase
// split, peak memory, contact search counters and the METRICS.md quality figures — for every scene,
// N, thread count and response (bench.hpp), and the proposed response's overhead over the baseline.
#include "bench.hpp"
#include "commands.hpp"
#include "progress.hpp"

#include <drape/contact_response.hpp>
#include <drape/io/mesh_io.hpp>

#include <tbb/info.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace drape::cli {
namespace {
namespace fs = std::filesystem;
using bench::Row;

struct BenchArgs {
  bench::BenchOptions options;
  std::string json_file, vs;
  bool quiet = false;
};

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, v >= 1000.0 ? "%.0f" : "%.3g", v);
  return text;
}
std::string number(const std::optional<float>& v) { return v ? number(static_cast<double>(*v)) : "n/a"; }

/// Prints rows as columns: the first row is the header, the first `left` columns are left-aligned,
/// the rest right-aligned. A row with fewer cells than the header (a failed configuration) ends in
/// its last cell, which spans the remaining columns and takes no part in their widths.
void print_table(const std::vector<std::vector<std::string>>& rows, std::size_t left) {
  std::vector<std::size_t> width(rows.front().size(), 0);
  for (const auto& row : rows)
    for (std::size_t c = 0; c < row.size(); ++c)
      if (row.size() == width.size() || c + 1 < row.size()) width[c] = std::max(width[c], row[c].size());
  for (const auto& row : rows) {
    std::string line;
    for (std::size_t c = 0; c < row.size(); ++c) {
      const bool spans = row.size() < width.size() && c + 1 == row.size();
      const std::string pad(spans ? 0 : width[c] - row[c].size(), ' ');
      line += (c ? "  " : "") + (c < left || spans ? row[c] + pad : pad + row[c]);
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::printf("  %s\n", line.c_str());
  }
}

/// The columns that name a configuration.
std::vector<std::string> key(const Row& r) {
  const bench::Config& c = *r.config;
  return {c.scene.name, std::to_string(c.scene.cloth.grid_columns), std::to_string(c.threads),
          c.engine == "drape" ? std::string(to_string(c.scene.step.method)) : c.engine};
}
const std::vector<std::string> kKeyHeader = {"scene", "N", "threads", "method"};
std::vector<std::string> with_key(std::vector<std::string> head, std::vector<std::string> tail) {
  head.insert(head.end(), tail.begin(), tail.end());
  return head;
}

void print_result(const bench::BenchPlan& plan, const bench::BenchResult& result) {
  std::printf("Time per frame (ms, metrics excluded; every frame of %d run%s round robin), throughput, memory:\n",
              plan.repeat, plan.repeat == 1 ? "" : "s");
  std::vector<std::vector<std::string>> times{with_key(
      kKeyHeader,
      {"median", "min", "max", "Mvertex-substeps/s", "peak RSS MiB", result.memory_per_run ? "run +MiB" : ""})};
  for (const Row& r : result.rows) {
    if (!r.error.empty()) {
      times.push_back(with_key(key(r), {"failed: " + r.error}));
      continue;
    }
    times.push_back(with_key(key(r), {number(r.ms_median()), number(r.ms_min()), number(r.ms_max()),
                                      number(1e-6 * r.vertex_substeps_per_s()), number(r.memory.peak_rss_mib),
                                      r.memory.growth_mib ? "+" + number(*r.memory.growth_mib) : ""}));
  }
  print_table(times, kKeyHeader.size());

  std::printf("\nSplit per frame: ms (%% of frame + metrics):\n");
  std::vector<std::vector<std::string>> split{
      with_key(kKeyHeader, {"predict", "constraints", "contact search", "response", "metrics", "other"})};
  for (const Row& r : result.rows) {
    if (!r.error.empty()) continue;
    const auto f = r.split();
    if (!f) {
      split.push_back(with_key(key(r), {"n/a (no drape phases)"}));
      continue;
    }
    auto cell = [&](double ms) {
      char percent[32];
      std::snprintf(percent, sizeof percent, " (%.1f%%)", f->percent(ms));
      return number(ms) + percent;
    };
    split.push_back(with_key(key(r), {cell(f->predict), cell(f->constraints), cell(f->search), cell(f->response),
                                      cell(f->metrics), cell(f->other)}));
  }
  print_table(split, kKeyHeader.size());

  // Each other response beside proposed's run of the same scene, N and thread limit.
  std::vector<std::vector<std::string>> responses{with_key(kKeyHeader, {"ms", "proposed ms", "/ proposed"})};
  for (const Row& r : result.rows) {
    const Row* proposed = bench::proposed_beside(result, r);
    if (!proposed) continue;
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.2f", r.ms_median() / proposed->ms_median());
    responses.push_back(with_key(key(r), {number(r.ms_median()), number(proposed->ms_median()), ratio}));
  }
  if (responses.size() > 1) {
    std::printf("\nAgainst proposed (median ms per frame, the same scene, N and thread limit):\n");
    print_table(responses, kKeyHeader.size());
  }

  // --vs bullet: each drape row beside Bullet's run of the same scene, N and thread limit.
  std::vector<std::vector<std::string>> versus{
      with_key(kKeyHeader, {"drape ms", "Bullet ms", "Bullet / drape", "max_penetration drape", "Bullet"})};
  for (const Row& r : result.rows) {
    if (!r.error.empty() || r.config->engine != "drape") continue;
    for (const Row& b : result.rows) {
      if (!b.error.empty() || b.config->engine != "bullet" || !bench::same_case(*b.config, *r.config)) continue;
      char ratio[32];
      std::snprintf(ratio, sizeof ratio, "%.2f", b.ms_median() / r.ms_median());
      versus.push_back(with_key(key(r), {number(r.ms_median()), number(b.ms_median()), ratio,
                                         number(static_cast<double>(r.metrics.max_penetration)),
                                         number(static_cast<double>(b.metrics.max_penetration))}));
    }
  }
  if (versus.size() > 1) {
    std::printf("\nAgainst Bullet (median ms per frame, the same scene, N and thread limit; Bullet runs on one thread):\n");
    print_table(versus, kKeyHeader.size());
  }

  std::printf(
      "\nContact search per substep (element-solid pairs; of the searched, those that descended; descent "
      "iterations per searched one; faces held as tips), and the METRICS.md figures (m):\n");
  std::vector<std::vector<std::string>> quality{
      with_key(kKeyHeader, {"culled", "searched", "in contact", "descended", "descent its", "tips", "jitter_rms",
                            "max_penetration", "max_strain"})};
  for (const Row& r : result.rows) {
    if (!r.error.empty()) continue;
    std::vector<std::string> search(6, "n/a");
    if (const auto s = r.search_per_substep())
      search = {number(s->culled),    number(s->searched),           number(s->in_contact),
                number(s->descended), number(s->mean_descent_iterations), number(s->tips)};
    search.insert(search.end(), {number(r.metrics.jitter_rms), number(static_cast<double>(r.metrics.max_penetration)),
                                 number(static_cast<double>(r.metrics.max_strain))});
    quality.push_back(with_key(key(r), search));
  }
  print_table(quality, kKeyHeader.size());
  const auto short_run = std::find_if(result.rows.begin(), result.rows.end(), [](const Row& r) {
    const io::Scene& scene = r.config->scene;
    return scene.frames * static_cast<double>(scene.step.dt) < scene.metrics.window_begin;
  });
  if (short_run != result.rows.end()) {
    const io::Scene& scene = short_run->config->scene;
    std::printf(
        "  (%s: the runs end at t = %g s, before the metrics window begins at %g s: jitter_rms has no sample and "
        "max_strain stays 0; leave out --frames to run each scene's duration)\n",
        scene.name.c_str(), scene.frames * static_cast<double>(scene.step.dt), scene.metrics.window_begin);
  }

  if (result.overhead.empty()) return;
  std::printf(
      "\nResponse overhead: baseline and proposed on the same contact set (proposed at frame %d), each timed\n"
      "alone on the same velocities, interleaved; median us of apply_response, and of the whole response step\n"
      "(gather_corrections + apply_response, the split's 'response'):\n",
      result.overhead.front().frame);
  std::vector<std::vector<std::string>> overhead{{"scene", "N", "threads", "vertices in contact", "apply: baseline",
                                                  "proposed", "ratio", "step: baseline", "proposed", "ratio"}};
  auto timing = [](const bench::ResponseTiming& t) {
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.3f", t.ratio());
    return std::vector<std::string>{number(1e-3 * t.baseline_ns), number(1e-3 * t.proposed_ns), ratio};
  };
  for (const bench::ResponseOverhead& o : result.overhead) {
    std::vector<std::string> row{o.scene, std::to_string(o.n), std::to_string(o.threads), std::to_string(o.corrected)};
    if (!o.error.empty()) {
      row.push_back("failed: " + o.error);
    } else {
      for (const auto& t : {o.apply, o.step}) {
        const std::vector<std::string> cells = timing(t);
        row.insert(row.end(), cells.begin(), cells.end());
      }
    }
    overhead.push_back(std::move(row));
  }
  print_table(overhead, 1);
}

int bench_command(const BenchArgs& a) {
  bench::BenchPlan plan;
  try {
    const unsigned cores = static_cast<unsigned>(tbb::info::default_concurrency());
    for (int threads : a.options.threads)
      if (static_cast<unsigned>(threads) > cores)
        throw std::invalid_argument("--threads: " + std::to_string(threads) + " is more than the " +
                                    std::to_string(cores) + " cores drape can use here");
    bench::BenchOptions options = a.options;
    options.vs_bullet = a.vs == "bullet";
    plan = bench::plan_bench(options);
    if (!a.json_file.empty()) check_json_writable(a.json_file);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape bench: %s\n", e.what());
    return kExitBadInput;
  }
  ProgressBar progress(stderr, !a.quiet);
  const bench::BenchResult result = bench::run_bench(plan, [&](int done, int total) { progress.update(done, total); });
  progress.finish();
  if (!a.quiet) print_result(plan, result);
  int code = result.failed() ? kExitFailure : kExitSuccess;
  if (!a.json_file.empty()) {
    try {
      io::write_file_atomic(a.json_file, bench::bench_json(plan, result).dump(2) + "\n");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drape bench: %s\n", e.what());
      code = kExitFailure;
    }
  }
  if (result.failed()) std::fprintf(stderr, "drape bench: some configurations failed (see the table)\n");
  return code;
}

}  // namespace

void add_bench_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Time scenes at several N and thread counts: ms per frame, phases, memory, contacts, quality");
  cmd->footer(
      "Every figure is measured over the whole runs, none is estimated: ms per frame over every frame of every\n"
      "run (the metric computation excluded, as METRICS.md defines ms_per_frame); vertex-substeps per second as\n"
      "vertices x substeps x frames over the frames' summed wall time; the phase split from the stepper's clocks.\n"
      "Peak RSS is the resident memory of the whole drape process at its peak during a configuration's runs (the\n"
      "kernel's peak is reset before each run), 'run +MiB' how far a run raised it: the simulation's own\n"
      "footprint. The response overhead times apply_response alone, baseline and proposed on one contact set.\n"
      "The strain guard is off (the stretch is the max_strain column); --set guards.max_strain=X turns it on.\n"
      "A cloth of fewer than " + std::to_string(Stepper::kParallelVertices) +
      " vertices runs its substeps on one thread whatever the thread count (faster there):\n"
      "its rows for more threads time that, and the metrics' loops on every thread allowed.");
  cmd->add_option("--scenes", args->options.scenes, "Scene names (in " + bench::scenes_dir().string() + ") or files")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--n", args->options.n, "Cloth resolutions N (N x N vertices)")
      ->delimiter(',')
      ->check(number_from(2, false))
      ->capture_default_str();
  cmd->add_option("--threads,-j", args->options.threads, "Worker thread counts")
      ->delimiter(',')
      ->check(number_from(1, false))
      ->capture_default_str();
  std::vector<std::string> methods;
  for (ResponseMethod m : all_response_methods()) methods.emplace_back(to_string(m));
  cmd->add_option("--method,-m", args->options.methods, "Contact responses (baseline, proposed, stable)")
      ->delimiter(',')
      ->check(CLI::IsMember(methods))
      ->capture_default_str();
  cmd->add_option("--frames", args->options.frames, "Frames per run (default: each scene's duration)")
      ->check(number_from(1, false));
  cmd->add_option("--repeat", args->options.repeat, "Runs of each configuration, round robin over them")
      ->check(number_from(1, false))
      ->capture_default_str();
  cmd->add_option("--set", args->options.overrides, "Override a field of every scene: KEY=VALUE (docs/scenes.md)")
      ->type_name("KEY=VALUE");
  cmd->add_option("--json", args->json_file, "Also write the figures, with the METRICS.md names, to FILE")
      ->type_name("FILE");
  cmd->add_option("--vs", args->vs, "Also run every configuration with another engine")
      ->check(CLI::IsMember({"bullet"}));
  cmd->add_flag("--quiet,-q", args->quiet, "No progress bar and no tables (with --json)");
  cmd->final_callback([args, &exit_code] { exit_code = bench_command(*args); });
}

}  // namespace drape::cli
