#pragma once
// `drape bench`: whole-run measurements of configurations — a scene at a resolution N, a thread
// count, a contact response and an engine (drape's stepper, or Bullet with --vs bullet) — run
// round robin, so that the machine's load falls on every configuration alike. Every figure comes
// from the runs themselves (frame wall times, the stepper's per-phase clocks, the process's
// resident memory), none is estimated.
//
// Two phases, so that bad input is refused before anything runs: plan_bench() resolves and loads
// every scene; run_bench() runs.
#include <drape/contact_search.hpp>
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>
#include <drape/metrics.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace drape::cli::bench {

/// The phases of drape's frames summed over a run (s): predict, constraints, contact search and
/// response are the stepper's (SubstepStats), metrics the MetricsRecorder's.
struct PhaseTimes {
  double predict = 0, constraints = 0, search = 0, response = 0, metrics = 0;
  PhaseTimes& operator+=(const PhaseTimes& o) {
    predict += o.predict;
    constraints += o.constraints;
    search += o.search;
    response += o.response;
    metrics += o.metrics;
    return *this;
  }
};

/// What an engine measured in one whole run of a scene. An engine that does not split its frame
/// into drape's phases (Bullet) leaves phases and search empty.
struct EngineRun {
  std::vector<double> frame_ms;  ///< wall time of every frame (ms), metrics excluded
  std::optional<PhaseTimes> phases;
  std::optional<SearchStats> search;  ///< summed over the run
  MetricsSummary metrics;
};

/// Runs `scene` for scene.frames frames under the thread limit the caller set, calling on_frame
/// after each frame (untimed). Throws io::RunError when the run goes wrong (a guard trips).
using Engine = std::function<EngineRun(const io::Scene& scene, const std::function<void()>& on_frame)>;

/// `drape bench`'s options, with its defaults.
struct BenchOptions {
  std::vector<std::string> scenes{"sphere"};  ///< names in scenes_dir() or paths of scene files
  std::vector<int> n{32, 64, 128};
  std::vector<int> threads{1, 2};
  std::vector<std::string> methods{"proposed"};  ///< contact responses (baseline, proposed, stable)
  std::optional<int> frames;                     ///< empty: each scene's own duration
  int repeat = 3;                                ///< runs of each configuration
  std::vector<std::string> overrides;            ///< --set KEY=VALUE for every scene
  bool vs_bullet = false;                        ///< also run every scene, N and thread count with Bullet
};

/// One configuration: its scene has N, frames and method set.
struct Config {
  std::string engine;  ///< "drape" or "bullet"
  Engine run;
  io::Scene scene;
  int threads = 1;
};

struct BenchPlan {
  std::vector<Config> configs;             ///< in round-robin order
  std::vector<io::Scene> overhead_scenes;  ///< one per scene and N: the response overhead's
  std::vector<int> threads;
  int repeat = 1;
};

/// The folder a scene name resolves to: the source tree's scenes/ in a build tree, the installed
/// share/drape/scenes otherwise.
std::filesystem::path scenes_dir();
/// Resolves and loads every configuration's scene; throws std::invalid_argument (an option) or
/// io::SceneError (a scene) with one line. Runs nothing.
BenchPlan plan_bench(const BenchOptions& options);

/// Resident memory: what the process's peak was while the runs of a configuration went on.
struct Memory {
  double peak_rss_mib = 0;  ///< peak resident set of the whole process during the runs
  /// How far the runs raised it above the resident set they started from (their own footprint);
  /// empty where the kernel does not let the peak be reset, so peak_rss_mib is then the process's
  /// lifetime peak.
  std::optional<double> growth_mib;
};

/// A frame's time by phase (ms per frame, means over the pooled frames): the stepper's four phases
/// and `other` (the rest of the stepper's time) sum to the mean frame time; `metrics` is timed
/// outside the frame; `whole` is their total, of which the report gives percentages.
struct FrameSplit {
  double predict = 0, constraints = 0, search = 0, response = 0, metrics = 0, other = 0, whole = 0;
  double percent(double ms) const { return whole > 0 ? 100.0 * ms / whole : 0.0; }
};

/// A configuration's runs, pooled.
struct Row {
  const Config* config = nullptr;
  int runs = 0;
  std::vector<double> frame_ms;       ///< every frame of every run
  std::optional<PhaseTimes> phases;   ///< summed over every run
  std::optional<SearchStats> search;  ///< of the first run (runs are deterministic)
  MetricsSummary metrics;             ///< of the first run
  Memory memory;
  std::string error;  ///< non-empty: the configuration failed with this reason

  /// The figures derived from the pooled runs.
  int frames() const { return static_cast<int>(frame_ms.size()); }
  double ms_median() const;
  double ms_min() const;
  double ms_max() const;
  double ms_mean() const;
  /// vertices * substeps * frames / the frames' summed wall seconds.
  double vertex_substeps_per_s() const;
  std::optional<FrameSplit> split() const;                     ///< empty without phases
  std::optional<io::SearchPerSubstep> search_per_substep() const;  ///< empty without search counters
};

/// Medians of the two responses' timings on one contact set.
struct ResponseTiming {
  double baseline_ns = 0, proposed_ns = 0;
  int samples = 0;  ///< timings of each response
  double ratio() const { return baseline_ns > 0 ? proposed_ns / baseline_ns : 0.0; }
};

/// proposed vs baseline on one contact set, that of the proposed response after `frame` frames:
/// each response timed alone on a fresh copy of the same velocities, the two interleaved.
struct ResponseOverhead {
  std::string scene;
  int n = 0, threads = 0, frame = 0;
  std::size_t corrected = 0;  ///< vertices in contact
  ResponseTiming apply;       ///< apply_response alone: the only code in which the two differ
  ResponseTiming step;        ///< the stepper's response phase: gather_corrections, then apply_response
  std::string error;          ///< non-empty: the measurement could not be made
};

struct BenchResult {
  std::vector<Row> rows;  ///< one per configuration, in the plan's order
  std::vector<ResponseOverhead> overhead;
  bool memory_per_run = true;  ///< false: peaks are the process's lifetime peaks (see Memory)
  bool failed() const;         ///< a configuration or an overhead measurement failed
};

/// Runs the plan: repeat rounds, each running every configuration that has not failed once, then
/// the response overheads. `on_frame(done, total)` counts frames of the rounds (untimed).
BenchResult run_bench(const BenchPlan& plan, const std::function<void(int, int)>& on_frame);

/// Two configurations of the same scene, N and thread limit (another engine or response beside).
bool same_case(const Config& a, const Config& b);

/// drape's `proposed` run of the same scene, N and thread limit as `row`, when the plan ran it and
/// `row` is another drape response (issue 8 measures `stable`'s cost against it); else nullptr.
const Row* proposed_beside(const BenchResult& result, const Row& row);

/// The result with the METRICS.md names (ms_per_frame, jitter_rms, ...) for every configuration,
/// and, beside `proposed`'s run, ms_per_frame_to_proposed: the ratio of the two medians.
nlohmann::json bench_json(const BenchPlan& plan, const BenchResult& result);

}  // namespace drape::cli::bench
