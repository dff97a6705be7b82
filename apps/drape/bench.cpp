#include "bench.hpp"

#include <drape/contact_response.hpp>
#ifdef DRAPE_HAVE_BULLET
#include <drape/bullet/bullet_cloth.hpp>
#endif
#include <drape/io/run.hpp>
#include <drape/stepper.hpp>

#include <malloc.h>
#include <sys/resource.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>
#include <optional>
#include <stdexcept>

namespace drape::cli::bench {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// ---- engines

EngineRun run_drape(const io::Scene& scene, const std::function<void()>& on_frame) {
  io::RunOptions options;  // no out_dir: nothing is written; threads: the caller's limit
  options.keep_substeps = false;
  options.on_frame = [&](int, int) { on_frame(); };
  io::RunResult r = io::run_scene(scene, options);
  return {std::move(r.frame_ms), PhaseTimes{r.predict_s, r.constraints_s, r.search_s, r.response_s, r.metrics_s},
          r.search, r.metrics};
}

#ifdef DRAPE_HAVE_BULLET
// Bullet has no drape phase split or contact search counters: phases and search stay empty.
EngineRun run_bullet(const io::Scene& scene, const std::function<void()>& on_frame) {
  bullet::BulletRun r = bullet::run_bullet(scene, on_frame);
  return {std::move(r.frame_ms), std::nullopt, std::nullopt, r.metrics};
}
#endif

// ---- resident memory (Linux /proc)

/// A "Vm...:" line of /proc/self/status in MiB; 0 when it cannot be read.
double status_mib(std::string_view field) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(field, 0) == 0) return std::strtod(line.c_str() + field.size(), nullptr) / 1024.0;
  return 0.0;
}

/// Measures the process's peak resident set over `work`. Freed memory is handed back to the system
/// first and the kernel's peak reset to the current resident set ("5" to clear_refs), so the peak
/// belongs to this work alone and not to a larger configuration that ran before.
template <class F>
Memory measure_memory(F&& work, bool& per_run) {
  malloc_trim(0);
  per_run = static_cast<bool>(std::ofstream("/proc/self/clear_refs") << "5" << std::flush);
  const double start = status_mib("VmRSS:");
  work();
  if (!per_run) {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return {static_cast<double>(usage.ru_maxrss) / 1024.0, std::nullopt};
  }
  const double peak = status_mib("VmHWM:");
  return {peak, std::max(0.0, peak - start)};
}

// ---- the response overhead

constexpr int kWarmupRounds = 20;
constexpr int kMinRounds = 200;
constexpr double kOverheadBudgetS = 0.25;  // per thread count

/// Medians (ns) of step(method, v) for baseline and proposed: each timing starts from a fresh copy
/// of v0 (copied outside the clock), and the two alternate which goes first.
template <class Step>
ResponseTiming time_interleaved(const std::vector<Vec3>& v0, Step&& step) {
  constexpr ResponseMethod methods[] = {ResponseMethod::Baseline, ResponseMethod::Proposed};
  std::array<std::vector<double>, 2> ns;
  std::vector<Vec3> v(v0.size());
  const auto start = Clock::now();
  for (int round = 0; round < kWarmupRounds + kMinRounds || seconds_since(start) < kOverheadBudgetS; ++round) {
    for (int k = 0; k < 2; ++k) {
      const int m = (round + k) % 2;
      std::copy(v0.begin(), v0.end(), v.begin());
      const auto t0 = Clock::now();
      step(methods[m], std::span<Vec3>(v));
      const double elapsed = 1e9 * seconds_since(t0);
      if (round >= kWarmupRounds) ns[m].push_back(elapsed);
    }
  }
  const auto samples = static_cast<int>(ns[0].size());
  return {io::upper_median(std::move(ns[0])), io::upper_median(std::move(ns[1])), samples};
}

/// The scene with the proposed response up to the start of its metrics window (the cloth resting
/// on its solids), then both responses timed on its last contact set at every thread count.
std::vector<ResponseOverhead> measure_overhead(const io::Scene& scene, const std::vector<int>& thread_counts) {
  std::vector<ResponseOverhead> out;
  const int frame = std::max(1, static_cast<int>(std::lround(scene.metrics.window_begin / scene.step.dt)));
  for (int threads : thread_counts) {
    ResponseOverhead& o = out.emplace_back();
    o.scene = scene.name;
    o.n = scene.cloth.grid_columns;
    o.threads = threads;
    o.frame = frame;
  }
  try {
    const ClothTopology topology = build_topology(scene.cloth);
    ClothState state = make_state(scene.cloth, scene.mass, scene.pins);
    release(state, scene.initial_velocity, scene.step);
    Stepper stepper(topology, scene.solids, scene.step);
    io::StateGuard guard(topology, scene.guards, &scene.step);
    {
      const tbb::global_control limit(
          tbb::global_control::max_allowed_parallelism,
          static_cast<std::size_t>(*std::max_element(thread_counts.begin(), thread_counts.end())));
      for (int f = 1; f <= frame; ++f) {
        stepper.frame(state);
        guard.check(state, f, scene.step.dt, scene.source);
      }
    }
    // The last substep's contact set, found again where the stepper found it (the same positions
    // and solid placements give the same contacts).
    ContactSet contacts;
    SearchStats ignored;
    find_contacts(topology, state.x, state.inv_mass, stepper.solids(), scene.step.contact, contacts, ignored);
    std::vector<VertexCorrection> corrections(topology.vertex_count);
    gather_corrections(topology, contacts, stepper.solids(), corrections);
    const auto corrected = static_cast<std::size_t>(std::count_if(
        corrections.begin(), corrections.end(), [](const VertexCorrection& c) { return c.contributions > 0; }));
    const float h = scene.step.substep_dt();
    std::vector<VertexCorrection> scratch(topology.vertex_count);
    for (ResponseOverhead& o : out) {
      o.corrected = corrected;
      if (corrected == 0) {
        o.error = "no vertex in contact at frame " + std::to_string(frame);
        continue;
      }
      const tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                      static_cast<std::size_t>(o.threads));
      o.apply =
          time_interleaved(state.v, [&](ResponseMethod m, std::span<Vec3> v) { apply_response(m, h, corrections, v); });
      o.step = time_interleaved(state.v, [&](ResponseMethod m, std::span<Vec3> v) {
        gather_corrections(topology, contacts, stepper.solids(), scratch);
        apply_response(m, h, scratch, v);
      });
    }
  } catch (const std::exception& e) {
    for (ResponseOverhead& o : out) o.error = e.what();
  }
  return out;
}

// ---- plan

/// A --scenes entry: an existing file, or a name in scenes_dir().
fs::path resolve_scene(const std::string& entry) {
  std::error_code ec;
  if (fs::is_regular_file(entry, ec)) return entry;
  const fs::path named = scenes_dir() / (entry + ".json");
  if (entry.find('/') == std::string::npos && fs::is_regular_file(named, ec)) return named;
  std::vector<std::string> names;
  for (const auto& file : fs::directory_iterator(scenes_dir(), ec))
    if (file.path().extension() == ".json") names.push_back(file.path().stem().string());
  std::sort(names.begin(), names.end());
  std::string list;
  for (const std::string& name : names) list += (list.empty() ? "" : ", ") + name;
  throw std::invalid_argument("--scenes: no scene file or name '" + entry +
                              "' (names: " + (list.empty() ? "none in " + scenes_dir().string() : list) + ")");
}

std::string json_string(const std::string& text) { return nlohmann::json(text).dump(); }

}  // namespace

fs::path scenes_dir() {
  std::error_code ec;
  return fs::is_directory(DRAPE_SCENES_DIR, ec) ? fs::path(DRAPE_SCENES_DIR) : fs::path(DRAPE_INSTALLED_SCENES_DIR);
}

BenchPlan plan_bench(const BenchOptions& o) {
  if (o.vs_bullet) {
#ifndef DRAPE_HAVE_BULLET
    throw std::invalid_argument(
        "--vs bullet: this drape was built without Bullet (install libbullet-dev and reconfigure)");
#endif
  }
  if (o.scenes.empty() || o.n.empty() || o.threads.empty() || o.methods.empty())
    throw std::invalid_argument("--scenes, --n, --threads and --method each need at least one value");
  BenchPlan plan;
  plan.threads = o.threads;
  plan.repeat = o.repeat;
  for (const std::string& entry : o.scenes) {
    const fs::path file = resolve_scene(entry);
    for (int n : o.n) {
      // A benchmark times the scene as given, however far one pass per substep lets the sheet
      // stretch (the sphere at N = 128 passes 100 % while it lands; max_strain reports it): the
      // guard that stops a run whose stretch keeps growing is off unless --set turns it back on.
      // The non-finite and speed guards stay. The bench's own settings come after --set and win.
      std::vector<std::string> common{"guards.max_strain=1e30"};
      common.insert(common.end(), o.overrides.begin(), o.overrides.end());
      common.push_back("cloth.resolution=" + std::to_string(n));
      if (o.frames) common.insert(common.end(), {"duration=null", "frames=" + std::to_string(*o.frames)});
      // The configurations differ only in the method: all share the first one's solids (a
      // mesh's level set read once, not once per configuration).
      std::optional<io::Scene> first;
      auto with_method = [&](const std::string& method) {
        std::vector<std::string> overrides = common;
        overrides.push_back("method=" + json_string(method));
        io::Scene scene = io::load_scene(file, overrides, first ? &*first : nullptr);
        if (!first) first = scene;
        return scene;
      };
      plan.overhead_scenes.push_back(with_method("proposed"));
      for (int threads : o.threads) {
        for (const std::string& method : o.methods)
          plan.configs.push_back({"drape", run_drape, with_method(method), threads});
#ifdef DRAPE_HAVE_BULLET
        // Bullet handles contacts its own way: the scene's response does not apply to it.
        if (o.vs_bullet) plan.configs.push_back({"bullet", run_bullet, with_method("proposed"), threads});
#endif
      }
    }
  }
  return plan;
}

double Row::ms_median() const { return io::upper_median(frame_ms); }
double Row::ms_min() const { return frame_ms.empty() ? 0.0 : *std::min_element(frame_ms.begin(), frame_ms.end()); }
double Row::ms_max() const { return frame_ms.empty() ? 0.0 : *std::max_element(frame_ms.begin(), frame_ms.end()); }
double Row::ms_mean() const {
  return frame_ms.empty()
             ? 0.0
             : std::accumulate(frame_ms.begin(), frame_ms.end(), 0.0) / static_cast<double>(frame_ms.size());
}
double Row::vertex_substeps_per_s() const {
  const double seconds = 1e-3 * std::accumulate(frame_ms.begin(), frame_ms.end(), 0.0);
  const double work =
      static_cast<double>(config->scene.cloth.positions.size()) * config->scene.step.substeps * frames();
  return seconds > 0 ? work / seconds : 0.0;
}

std::optional<FrameSplit> Row::split() const {
  if (!phases) return std::nullopt;
  const double per_frame = 1e3 / std::max(1, frames());
  FrameSplit f{per_frame * phases->predict,
               per_frame * phases->constraints,
               per_frame * phases->search,
               per_frame * phases->response,
               per_frame * phases->metrics,
               0,
               0};
  f.other = ms_mean() - (f.predict + f.constraints + f.search + f.response);
  f.whole = ms_mean() + f.metrics;
  return f;
}

std::optional<io::SearchPerSubstep> Row::search_per_substep() const {
  if (!search) return std::nullopt;
  return io::per_substep(*search, static_cast<double>(config->scene.frames) * config->scene.step.substeps);  // one run's
}

bool BenchResult::failed() const {
  return std::any_of(rows.begin(), rows.end(), [](const Row& r) { return !r.error.empty(); }) ||
         std::any_of(overhead.begin(), overhead.end(), [](const ResponseOverhead& o) { return !o.error.empty(); });
}

BenchResult run_bench(const BenchPlan& plan, const std::function<void(int, int)>& on_frame) {
  BenchResult result;
  for (const Config& c : plan.configs) result.rows.emplace_back().config = &c;
  int total = 0, done = 0;
  for (const Config& c : plan.configs) total += plan.repeat * c.scene.frames;
  for (int round = 0; round < plan.repeat; ++round) {
    for (Row& row : result.rows) {
      const Config& c = *row.config;
      if (!row.error.empty()) continue;  // a failed configuration is not run again
      const int done_before = done;
      try {
        EngineRun run;
        const Memory memory = measure_memory(
            [&] {
              const tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                              static_cast<std::size_t>(c.threads));
              run = c.run(c.scene, [&] { on_frame(++done, total); });
            },
            result.memory_per_run);
        row.memory.peak_rss_mib = std::max(row.memory.peak_rss_mib, memory.peak_rss_mib);
        if (memory.growth_mib)
          row.memory.growth_mib = std::max(row.memory.growth_mib.value_or(0.0), *memory.growth_mib);
        row.frame_ms.insert(row.frame_ms.end(), run.frame_ms.begin(), run.frame_ms.end());
        if (run.phases) (row.phases ? *row.phases : row.phases.emplace()) += *run.phases;
        if (row.runs++ == 0) {
          row.search = run.search;
          row.metrics = run.metrics;
        }
      } catch (const std::exception& e) {
        row.error = e.what();
        done = done_before + c.scene.frames * (plan.repeat - round);  // its remaining runs count as done
        on_frame(done, total);
      }
    }
  }
  for (const io::Scene& scene : plan.overhead_scenes) {
    std::vector<ResponseOverhead> o = measure_overhead(scene, plan.threads);
    result.overhead.insert(result.overhead.end(), o.begin(), o.end());
  }
  return result;
}

bool same_case(const Config& a, const Config& b) {
  return a.scene.name == b.scene.name && a.threads == b.threads &&
         a.scene.cloth.grid_columns == b.scene.cloth.grid_columns;
}

const Row* proposed_beside(const BenchResult& result, const Row& row) {
  const Config& c = *row.config;
  if (!row.error.empty() || c.engine != "drape" || c.scene.step.method == ResponseMethod::Proposed) return nullptr;
  for (const Row& other : result.rows) {
    const Config& o = *other.config;
    if (other.error.empty() && o.engine == "drape" && o.scene.step.method == ResponseMethod::Proposed && same_case(o, c))
      return &other;
  }
  return nullptr;
}

nlohmann::json bench_json(const BenchPlan& plan, const BenchResult& result) {
  using nlohmann::json;
  json runs = json::array();
  for (const Row& r : result.rows) {
    const Config& c = *r.config;
    json row = {{"scene", c.scene.name},
                {"source", c.scene.source},
                {"engine", c.engine},
                {"method", std::string(to_string(c.scene.step.method))},
                {"N", c.scene.cloth.grid_columns},
                {"vertices", c.scene.cloth.positions.size()},
                {"substeps", c.scene.step.substeps},
                {"threads", c.threads},
                {"runs", r.runs},
                {"frames", r.frames()},
                {"status", r.error.empty() ? "ok" : "failed"}};
    if (!r.error.empty()) row["error"] = r.error;
    if (r.runs > 0) {
      row.update(io::metrics_json(r.metrics, r.ms_median()));  // the METRICS.md names, ms_per_frame pooled
      row["ms_per_frame_min"] = r.ms_min();
      row["ms_per_frame_max"] = r.ms_max();
      row["ms_per_frame_mean"] = r.ms_mean();
      if (const Row* proposed = proposed_beside(result, r)) row["ms_per_frame_to_proposed"] = r.ms_median() / proposed->ms_median();
      row["vertex_substeps_per_s"] = r.vertex_substeps_per_s();
      row["peak_rss_mib"] = r.memory.peak_rss_mib;
      row["rss_growth_mib"] = r.memory.growth_mib ? json(*r.memory.growth_mib) : json();
      if (const auto f = r.split()) {
        row["time_ms_per_frame"] = {{"predict", f->predict},       {"constraints", f->constraints},
                                    {"contact_search", f->search}, {"response", f->response},
                                    {"metrics", f->metrics},       {"other", f->other}};
        row["time_percent"] = {{"predict", f->percent(f->predict)},       {"constraints", f->percent(f->constraints)},
                               {"contact_search", f->percent(f->search)}, {"response", f->percent(f->response)},
                               {"metrics", f->percent(f->metrics)},       {"other", f->percent(f->other)}};
      }
      if (const auto s = r.search_per_substep()) row["contact_search_per_substep"] = io::to_json(*s);
    }
    runs.push_back(std::move(row));
  }
  json overhead = json::array();
  for (const ResponseOverhead& o : result.overhead) {
    json row = {{"scene", o.scene},
                {"N", o.n},
                {"threads", o.threads},
                {"frame", o.frame},
                {"corrected_vertices", o.corrected},
                {"status", o.error.empty() ? "ok" : "failed"}};
    auto timing = [](const ResponseTiming& t) {
      return json{
          {"baseline_ns", t.baseline_ns}, {"proposed_ns", t.proposed_ns}, {"ratio", t.ratio()}, {"samples", t.samples}};
    };
    if (o.error.empty()) {
      row["apply_response"] = timing(o.apply);
      row["response_step"] = timing(o.step);
    } else {
      row["error"] = o.error;
    }
    overhead.push_back(std::move(row));
  }
  return {{"drape_version", DRAPE_VERSION},
          {"repeat", plan.repeat},
          {"peak_rss", result.memory_per_run ? "per configuration: the process's peak while its runs went on"
                                             : "the process's lifetime peak (this kernel does not reset it)"},
          {"runs", std::move(runs)},
          {"response_overhead", std::move(overhead)}};
}

}  // namespace drape::cli::bench
