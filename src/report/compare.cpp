#include <drape/report/compare.hpp>

#include <drape/contact_response.hpp>
#include <drape/io/mesh_io.hpp>
#include <drape/io/run.hpp>
#include <drape/io/run_dir.hpp>
#include <drape/render/offscreen.hpp>
#include <drape/report/render_run.hpp>

#include "document.hpp"
#include "process.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <exception>
#include <fstream>
#include <mutex>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace drape::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// The times of the paper's stills (Fig. 6, 8, 9), in seconds.
constexpr double kStillTimes[] = {0.25, 0.5, 1.0, 2.0, 3.0};
constexpr int kPlotWidth = 800, kPlotHeight = 450;  // pixels of every plot (tools/plot_compare.py)
constexpr float kPenetrationBound = 1e-3f;           // m: "bounded" in the claims, a tenth of the contact band
constexpr double kSlideTolerance = 0.02;             // |slide_accel_ratio - 1| that counts as "sliding kept"
constexpr double kOverheadTolerance = 1.10;          // response cost ratio that counts as "negligible"

std::string format(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}
std::string format(const std::optional<float>& v) { return v ? format(static_cast<double>(*v)) : "n/a"; }
std::optional<double> ratio(std::optional<double> a, std::optional<double> b) {
  if (!a || !b || *b == 0.0) return std::nullopt;
  return *a / *b;
}
std::string format_ratio(std::optional<double> r) { return r ? format(*r) : "n/a"; }
std::optional<double> widen(const std::optional<float>& v) {
  return v ? std::optional<double>(static_cast<double>(*v)) : std::nullopt;
}

/// The frames of the still times that a run of `frames` frames of `dt` reaches (the last frame if none).
std::vector<int> still_frames(int frames, float dt) {
  std::vector<int> out;
  for (double t : kStillTimes) {
    const int f = static_cast<int>(std::lround(t / static_cast<double>(dt)));
    if (f >= 1 && f <= frames && (out.empty() || out.back() != f)) out.push_back(f);
  }
  if (out.empty()) out.push_back(frames);
  return out;
}

/// The KEY=VALUE overrides that set a swept value.
std::vector<std::string> sweep_overrides(const Sweep& sweep, const std::string& value, std::size_t solids) {
  if (sweep.key == "substeps") return {"substeps=" + value};
  if (sweep.key == "n") return {"cloth.resolution=" + value};
  if (sweep.key == "mu") {
    std::vector<std::string> out;
    for (std::size_t k = 0; k < solids; ++k) out.push_back("solids." + std::to_string(k) + ".friction=" + value);
    return out;
  }
  return {sweep.key + "=" + value};
}

/// Runs the responses of one variant with their frames interleaved: each run does one frame, then
/// hands the turn to the next, so every method's frames are timed under the same machine state
/// (caches, clock, other load) and ms_per_frame is comparable. Only one run computes at a time.
class Turnstile {
 public:
  explicit Turnstile(std::size_t n) : active_(n, true) {}
  void wait(std::size_t i) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return turn_ == i; });
  }
  void pass(std::size_t i) {
    {
      std::lock_guard lock(mutex_);
      turn_ = next(i);
    }
    changed_.notify_all();
  }
  void leave(std::size_t i) {
    {
      std::lock_guard lock(mutex_);
      active_[i] = false;
      if (turn_ == i) turn_ = next(i);
    }
    changed_.notify_all();
  }

 private:
  std::size_t next(std::size_t i) const {
    for (std::size_t k = 1; k <= active_.size(); ++k)
      if (active_[(i + k) % active_.size()]) return (i + k) % active_.size();
    return i;
  }
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<bool> active_;
  std::size_t turn_ = 0;
};

std::vector<io::RunResult> run_interleaved(const PlannedVariant& variant, int threads) {
  const std::size_t n = variant.runs.size();
  std::vector<io::RunResult> results(n);
  std::vector<std::exception_ptr> errors(n);
  Turnstile turnstile(n);
  std::vector<std::thread> workers;
  for (std::size_t i = 0; i < n; ++i) {
    workers.emplace_back([&, i] {
      turnstile.wait(i);
      try {
        io::prepare_output_dir(variant.runs[i].dir, true);
        io::RunOptions options;
        options.out_dir = variant.runs[i].dir;
        options.force = true;
        options.threads = threads;
        options.on_frame = [&](int, int) {
          turnstile.pass(i);
          turnstile.wait(i);
        };
        results[i] = io::run_scene(variant.runs[i].scene, options);
      } catch (...) {
        errors[i] = std::current_exception();
      }
      turnstile.leave(i);
    });
  }
  for (std::thread& w : workers) w.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return results;
}

/// A run's numbers as the report shows them.
struct Outcome {
  std::string method;
  io::RunResult result;
  const io::Scene* scene = nullptr;
  double per_frame(double seconds) const { return 1e3 * seconds / std::max(1, result.frames); }
  /// The response's own cost: its time over the vertex corrections it applied (a response that
  /// keeps more vertices in contact does more work, which is not overhead).
  /// None when the response corrected no vertex (stable's contacts in the solve can hold them all).
  std::optional<double> response_ns_per_correction() const {
    std::size_t corrections = 0;
    for (const SubstepMetrics& r : result.substeps) corrections += r.contacts;
    if (corrections == 0) return std::nullopt;
    return 1e9 * result.response_s / static_cast<double>(corrections);
  }
  double window_mean(float SubstepMetrics::*field) const {
    double sum = 0;
    int count = 0;
    for (const SubstepMetrics& r : result.substeps)
      if (r.t >= scene->metrics.window_begin && r.t <= scene->metrics.window_end) {
        sum += static_cast<double>(r.*field);
        ++count;
      }
    return count ? sum / count : 0.0;
  }
};

struct SceneOutcome {
  const PlannedScene* plan = nullptr;
  std::vector<Outcome> main;
  std::vector<std::vector<Outcome>> sweep;  ///< per swept value
  std::vector<std::pair<fs::path, std::string>> plots;  ///< image, caption
  fs::path stills;
  std::vector<double> still_times;
};

std::vector<Outcome> outcomes(const PlannedVariant& variant, std::vector<io::RunResult> results) {
  std::vector<Outcome> out;
  for (std::size_t i = 0; i < results.size(); ++i)
    out.push_back({variant.runs[i].method, std::move(results[i]), &variant.runs[i].scene});
  return out;
}

/// A table row: a label, a unit, each method's value, then each other method's ratio to the first.
std::vector<std::string> row(const std::string& label, const std::string& unit, const std::vector<Outcome>& o,
                             const std::function<std::optional<double>(const Outcome&)>& value) {
  std::vector<std::string> r{label, unit};
  for (const Outcome& x : o) {
    const auto v = value(x);
    r.push_back(v ? format(*v) : "n/a");
  }
  for (std::size_t k = 1; k < o.size(); ++k) r.push_back(format_ratio(ratio(value(o[k]), value(o[0]))));
  return r;
}

std::vector<std::string> header(const std::string& first, const std::vector<Outcome>& o) {
  std::vector<std::string> h{first, "unit"};
  for (const Outcome& x : o) h.push_back(x.method);
  for (std::size_t k = 1; k < o.size(); ++k) h.push_back(o[k].method + " / " + o[0].method);
  return h;
}

void metrics_table(Document& doc, const std::vector<Outcome>& o) {
  using Value = std::function<std::optional<double>(const Outcome&)>;
  const std::vector<std::tuple<std::string, std::string, Value>> metrics = {
      {"`ms_per_frame`", "ms", [](const Outcome& x) { return std::optional<double>(x.result.ms_per_frame); }},
      {"`max_penetration`", "m", [](const Outcome& x) { return std::optional<double>(x.result.metrics.max_penetration); }},
      {"`jitter_rms`", "m per substep", [](const Outcome& x) { return widen(x.result.metrics.jitter_rms); }},
      {"`normal_std`", "m", [](const Outcome& x) { return widen(x.result.metrics.normal_std); }},
      {"`normal_speed_rms`", "m/s", [](const Outcome& x) { return widen(x.result.metrics.normal_speed_rms); }},
      {"`slide_accel`", "m/s^2", [](const Outcome& x) { return widen(x.result.metrics.slide_accel); }},
      {"`slide_accel_ratio`", "1", [](const Outcome& x) { return widen(x.result.metrics.slide_accel_ratio); }},
      {"`max_strain`", "1", [](const Outcome& x) { return std::optional<double>(x.result.metrics.max_strain); }},
      {"`mean_displacement` (window mean)", "m",
       [](const Outcome& x) { return std::optional<double>(x.window_mean(&SubstepMetrics::mean_displacement)); }},
      {"`centre_y` (window mean)", "m",
       [](const Outcome& x) { return std::optional<double>(x.window_mean(&SubstepMetrics::centre_y)); }},
  };
  std::vector<std::vector<std::string>> rows{header("metric", o)};
  for (const auto& [label, unit, value] : metrics) rows.push_back(row(label, unit, o, value));
  doc.table(std::move(rows));
}

void cost_table(Document& doc, const std::vector<Outcome>& o) {
  using Value = std::function<std::optional<double>(const Outcome&)>;
  auto d = [](double v) { return std::optional<double>(v); };
  const std::vector<std::tuple<std::string, std::string, Value>> costs = {
      {"frame (median, interleaved)", "ms", [&](const Outcome& x) { return d(x.result.ms_per_frame); }},
      {"contact response", "ms", [&](const Outcome& x) { return d(x.per_frame(x.result.response_s)); }},
      {"contact response per corrected vertex", "ns", [](const Outcome& x) { return x.response_ns_per_correction(); }},
      {"contact search", "ms", [&](const Outcome& x) { return d(x.per_frame(x.result.search_s)); }},
      {"constraints", "ms", [&](const Outcome& x) { return d(x.per_frame(x.result.constraints_s)); }},
      {"constraint passes", "1",
       [&](const Outcome& x) { return d(x.scene->step.iterations * x.scene->step.substeps); }},
      {"contact searches (elements searched)", "1",
       [&](const Outcome& x) {
         return d(static_cast<double>(x.result.search.searched) / std::max(1, x.result.frames));
       }},
      {"descent iterations per search", "1",
       [&](const Outcome& x) {
         return d(x.result.search.searched ? static_cast<double>(x.result.search.descent_iterations) /
                                                 static_cast<double>(x.result.search.searched)
                                           : 0.0);
       }},
  };
  std::vector<std::vector<std::string>> rows{header("per frame", o)};
  for (const auto& [label, unit, value] : costs) rows.push_back(row(label, unit, o, value));
  doc.table(std::move(rows));
}

/// Reads back which python3/matplotlib there is, or why plotting is off (exit 3 of the script).
fs::path plot_script() {
  if (const char* env = std::getenv("DRAPE_PLOT_SCRIPT")) return env;
  if (fs::exists(DRAPE_PLOT_SCRIPT)) return DRAPE_PLOT_SCRIPT;
  return DRAPE_INSTALLED_PLOT_SCRIPT;
}

std::string machine_description(int threads) {
  std::string cpu = "unknown CPU";
  if (std::ifstream in("/proc/cpuinfo"); in)
    for (std::string line; std::getline(in, line);)
      if (line.rfind("model name", 0) == 0) {
        cpu = line.substr(line.find(':') + 2);
        break;
      }
  std::string os = "unknown OS";
  if (std::ifstream in("/etc/os-release"); in)
    for (std::string line; std::getline(in, line);)
      if (line.rfind("PRETTY_NAME=", 0) == 0) {
        os = line.substr(12);
        os.erase(std::remove(os.begin(), os.end(), '"'), os.end());
      }
  const unsigned cores = std::thread::hardware_concurrency();
  return cpu + ", " + std::to_string(cores) + " hardware threads, " + os + ", " + __VERSION__ + "; " +
         (threads > 0 ? std::to_string(threads) : std::string("all")) + " worker threads";
}

std::string settings_line(const io::Scene& s) {
  std::ostringstream out;
  out << "`" << s.source << "`: N = " << s.cloth.grid_columns << " (" << s.cloth.positions.size() << " vertices), dt = "
      << s.step.dt << " s, " << s.step.substeps << " substeps, " << s.step.iterations << " constraint pass(es), "
      << s.frames << " frames (" << s.frames * static_cast<double>(s.step.dt) << " s); metrics window ["
      << s.metrics.window_begin << ", " << s.metrics.window_end << "] s, contact band " << s.metrics.contact_band
      << " m, penetration counted from t = " << s.metrics.penetration_after << " s.";
  return out.str();
}

/// The paper's claims, judged on every scene for every method other than the first (the baseline).
void claims(Document& doc, const std::vector<SceneOutcome>& scenes) {
  doc.heading(2, "The paper's claims, measured");
  doc.paragraph("Each claim is judged per scene by a fixed rule, so the verdicts are reproducible: *less trembling* "
                "when `jitter_rms` is below the baseline's; *penetration bounded* when `max_penetration` stays under " +
                format(static_cast<double>(kPenetrationBound)) + " m; *sliding kept* when `slide_accel_ratio` is within " +
                format(kSlideTolerance) + " of 1 (incline scenes); *negligible overhead* when the response costs at most " +
                format(kOverheadTolerance) + " times the baseline's per corrected vertex (timings interleaved in one " +
                "process; the whole frame's ratio is shown too: it also counts the contacts each response keeps).");
  std::vector<std::vector<std::string>> rows{{"scene", "method", "less trembling (jitter ratio)",
                                              "penetration bounded (max m)", "sliding kept (ratio)",
                                              "negligible overhead (response cost ratio)"}};
  auto verdict = [](bool ok, const std::string& value) { return std::string(ok ? "holds" : "**does not hold**") + " (" + value + ")"; };
  for (const SceneOutcome& s : scenes) {
    const Outcome& base = s.main.front();
    for (std::size_t k = 1; k < s.main.size(); ++k) {
      const Outcome& m = s.main[k];
      const auto jr = ratio(widen(m.result.metrics.jitter_rms), widen(base.result.metrics.jitter_rms));
      const std::string trembling = jr ? verdict(*jr < 1.0, format(*jr)) : "n/a (no contact in the window)";
      const float pen = m.result.metrics.max_penetration;
      const std::string penetration = verdict(pen < kPenetrationBound, format(static_cast<double>(pen)));
      const auto& sr = m.result.metrics.slide_accel_ratio;
      const std::string sliding =
          sr ? verdict(std::abs(static_cast<double>(*sr) - 1.0) <= kSlideTolerance, format(sr)) : "n/a";
      const double fr = m.result.ms_per_frame / std::max(base.result.ms_per_frame, 1e-12);
      const auto rr = ratio(m.response_ns_per_correction(), base.response_ns_per_correction());
      const std::string overhead =
          rr ? verdict(*rr <= kOverheadTolerance, format(*rr) + " per corrected vertex; whole frame " + format(fr))
             : "n/a (the response corrected no vertex; whole frame " + format(fr) + ")";
      rows.push_back({s.plan->name, m.method, trembling, penetration, sliding, overhead});
    }
  }
  doc.table(std::move(rows));
}

void scene_section(Document& doc, const SceneOutcome& s, const std::function<fs::path(const fs::path&)>& image) {
  const PlannedScene& p = *s.plan;
  doc.heading(2, p.name);
  if (!p.main.runs.front().scene.description.empty()) doc.paragraph(p.main.runs.front().scene.description);
  doc.paragraph(settings_line(p.main.runs.front().scene));
  doc.heading(3, "Metrics (METRICS.md)");
  metrics_table(doc, s.main);
  doc.heading(3, "Cost per frame");
  cost_table(doc, s.main);
  for (const auto& [file, caption] : s.plots) doc.image(image(file), caption);
  if (!s.stills.empty()) {
    std::string times;
    for (double t : s.still_times) times += (times.empty() ? "" : ", ") + format(t);
    std::string methods;
    for (const Outcome& o : s.main) methods += (methods.empty() ? "" : ", ") + o.method;
    doc.image(image(s.stills), p.name + ": rendered stills, columns left to right " + methods + ", rows t = " + times +
                                   " s (front of the cloth orange, back blue)");
  }
  if (p.sweep) {
    doc.heading(3, "Sweep of `" + p.sweep->key + "`");
    std::vector<std::vector<std::string>> rows{{p.sweep->key, "method", "`jitter_rms`", "`max_penetration`",
                                                "`normal_std`", "`max_strain`", "`slide_accel_ratio`", "`ms_per_frame`"}};
    for (std::size_t v = 0; v < s.sweep.size(); ++v)
      for (const Outcome& o : s.sweep[v]) {
        const MetricsSummary& m = o.result.metrics;
        rows.push_back({p.sweep->values[v], o.method, format(m.jitter_rms), format(static_cast<double>(m.max_penetration)),
                        format(m.normal_std), format(static_cast<double>(m.max_strain)), format(m.slide_accel_ratio),
                        format(o.result.ms_per_frame)});
      }
    doc.table(std::move(rows));
  }
}

/// The stills of a scene: rows are the still times, columns the methods. Each row shares one
/// camera, framed on all the methods' cloths at that time.
void render_stills(SceneOutcome& s, int width, int height) {
  const PlannedScene& p = *s.plan;
  std::vector<io::RunDirectory> runs;
  RunExtent extent;
  for (const PlannedRun& r : p.main.runs) {
    runs.push_back(io::open_run_directory(r.dir));
    const RunExtent e = run_extent(runs.back());
    extent.start.extend(e.start);
    extent.travel.extend(e.travel);
  }
  render::OffscreenScene scene(p.main.runs.front().scene.solids, extent.start, extent.travel, width, height);
  std::vector<render::Image> images;
  const io::Scene& first = p.main.runs.front().scene;
  for (int f : still_frames(first.frames, first.step.dt)) {
    s.still_times.push_back(f * static_cast<double>(first.step.dt));
    std::vector<ClothMesh> meshes;
    render::Aabb focus;
    for (const io::RunDirectory& run : runs) {
      const auto frame = std::find_if(run.frames.begin(), run.frames.end(), [&](const io::RunFrame& x) { return x.index == f; });
      if (frame == run.frames.end()) throw std::runtime_error(run.dir.string() + ": frame " + std::to_string(f) + " was not written");
      meshes.push_back(io::read_mesh(frame->file));
      focus.extend(render::bounds_of(meshes.back().positions));
    }
    for (const ClothMesh& mesh : meshes) images.push_back(scene.render(mesh.positions, mesh.triangles, focus));
  }
  s.stills = p.dir / "stills.png";
  render::write_png(s.stills, render::tile(images, static_cast<int>(runs.size()), 4, 0xffffffffu));
}

json manifest(const std::vector<SceneOutcome>& scenes) {
  json m = {{"plot_size", {kPlotWidth, kPlotHeight}}, {"scenes", json::array()}};
  for (const SceneOutcome& s : scenes) {
    const PlannedScene& p = *s.plan;
    json runs = json::object();
    for (const PlannedRun& r : p.main.runs) runs[r.method] = r.dir.string();
    const io::Scene& first = p.main.runs.front().scene;
    json entry = {{"name", p.name},
                  {"runs", runs},
                  {"methods", json::array()},
                  {"window", {first.metrics.window_begin, first.metrics.window_end}},
                  {"plots",
                   {{"centre_y", (p.dir / "centre_y.png").string()},
                    {"mean_displacement", (p.dir / "mean_displacement.png").string()},
                    {"contact_normal", (p.dir / "contact_normal.png").string()}}}};
    for (const PlannedRun& r : p.main.runs) entry["methods"].push_back(r.method);
    if (first.metrics.slide_direction) {
      entry["plots"]["downhill"] = (p.dir / "downhill.png").string();
      entry["slide_window"] = {first.metrics.slide_begin, first.metrics.slide_end};
    }
    if (p.sweep) {
      json values = json::array();
      for (const PlannedVariant& v : p.sweep_variants) {
        json vr = json::object();
        for (const PlannedRun& r : v.runs) vr[r.method] = r.dir.string();
        values.push_back({{"value", v.value}, {"runs", vr}});
      }
      entry["sweep"] = {{"key", p.sweep->key}, {"values", values}, {"plot", (p.dir / ("sweep-" + p.sweep->key + ".png")).string()}};
    }
    m["scenes"].push_back(entry);
  }
  return m;
}

/// The plots each scene gets, in report order, with their captions.
std::vector<std::pair<fs::path, std::string>> plot_list(const PlannedScene& p) {
  std::vector<std::pair<fs::path, std::string>> out = {
      {p.dir / "centre_y.png", p.name + ": `centre_y` over time, the vertex nearest the sheet's centre (Fig. 5)"},
      {p.dir / "mean_displacement.png", p.name + ": `mean_displacement` per substep, log scale (Fig. 7)"},
      {p.dir / "contact_normal.png",
       p.name + ": normal displacement of the vertices in contact per substep (RMS of the change of phi), over the metrics window"}};
  if (p.main.runs.front().scene.metrics.slide_direction)
    out.push_back({p.dir / "downhill.png", p.name + ": downhill travel of the centroid against g (sin θ − μ cos θ) t² / 2 (Fig. 8)"});
  if (p.sweep)
    out.push_back({p.dir / ("sweep-" + p.sweep->key + ".png"), p.name + ": each metric against `" + p.sweep->key + "`"});
  return out;
}

}  // namespace

Sweep parse_sweep(std::string_view text) {
  const std::size_t eq = text.find('=');
  const std::string usage = "--sweep " + std::string(text) + ": expected KEY=V1,V2,... (KEY substeps, n, mu or a scene field)";
  if (eq == std::string_view::npos || eq == 0) throw std::invalid_argument(usage);
  Sweep sweep{std::string(text.substr(0, eq)), {}};
  std::stringstream values{std::string(text.substr(eq + 1))};
  for (std::string v; std::getline(values, v, ',');) {
    if (v.empty()) throw std::invalid_argument(usage + "; an empty value");
    sweep.values.push_back(v);
  }
  if (sweep.values.empty()) throw std::invalid_argument(usage + "; no values");
  if (std::set<std::string>(sweep.values.begin(), sweep.values.end()).size() != sweep.values.size())
    throw std::invalid_argument("--sweep " + std::string(text) + ": a value is repeated");
  return sweep;
}

std::vector<fs::path> paper_scenes(const fs::path& scenes_dir) {
  std::vector<fs::path> out;
  for (const char* name : {"plane", "incline", "incline_friction", "sphere", "table"}) {
    const fs::path file = scenes_dir / (std::string(name) + ".json");
    if (!fs::is_regular_file(file))
      throw std::invalid_argument(file.string() + ": missing (run `drape compare --paper` from the repository root)");
    out.push_back(file);
  }
  if (fs::is_regular_file(scenes_dir / "mesh.json")) out.push_back(scenes_dir / "mesh.json");
  return out;
}

ComparePlan plan_compare(const CompareOptions& options) {
  if (options.scenes.empty()) throw std::invalid_argument("no scene to compare (give SCENE files or --paper)");
  ComparePlan plan{options, {}};
  std::vector<std::string> common;
  if (options.n) common.push_back("cloth.resolution=" + std::to_string(*options.n));
  if (options.substeps) common.push_back("substeps=" + std::to_string(*options.substeps));
  if (options.frames) common.insert(common.end(), {"duration=null", "frames=" + std::to_string(*options.frames)});
  std::set<std::string> names;
  for (const fs::path& file : options.scenes) {
    const io::Scene base = io::load_scene(file, common);
    if (!names.insert(base.name).second) throw std::invalid_argument(file.string() + ": a second scene named '" + base.name + "'");
    PlannedScene scene{base.name, file, options.out_dir / base.name, {}, std::nullopt, {}};
    // Main runs keep the frames of the stills (binary PLY); sweep runs only their first and last.
    const std::vector<int> stills = still_frames(base.frames, base.step.dt);
    const int every = std::accumulate(stills.begin(), stills.end(), 0, [](int a, int b) { return std::gcd(a, b); });
    auto variant = [&](const std::vector<std::string>& extra, const std::string& value, const fs::path& dir, int keep_every) {
      PlannedVariant v{value, {}};
      for (ResponseMethod m : all_response_methods()) {
        std::vector<std::string> overrides = common;
        overrides.insert(overrides.end(), extra.begin(), extra.end());
        overrides.push_back("method=\"" + std::string(to_string(m)) + "\"");
        overrides.push_back("output.format=\"ply\"");
        io::Scene s = io::load_scene(file, overrides, &base);  // its solids, unless the variant changes them
        s.output.every = keep_every > 0 ? keep_every : s.frames;
        s.document["output"]["every"] = s.output.every;
        v.runs.push_back({std::string(to_string(m)), std::move(s), dir / std::string(to_string(m))});
      }
      return v;
    };
    scene.main = variant({}, "", scene.dir, every);
    if (options.sweep && (options.sweep_scene.empty() || options.sweep_scene == base.name)) {
      scene.sweep = options.sweep;
      for (const std::string& value : options.sweep->values)
        scene.sweep_variants.push_back(variant(sweep_overrides(*options.sweep, value, base.solids.size()), value,
                                               scene.dir / ("sweep-" + options.sweep->key) / value, 0));
    }
    plan.scenes.push_back(std::move(scene));
  }
  return plan;
}

CompareResult run_compare(const ComparePlan& plan) {
  const CompareOptions& o = plan.options;
  auto log = [&](const std::string& line) {
    if (o.log) o.log(line);
  };
  std::vector<SceneOutcome> scenes;
  for (const PlannedScene& p : plan.scenes) {
    const auto start = std::chrono::steady_clock::now();
    SceneOutcome s;
    s.plan = &p;
    s.main = outcomes(p.main, run_interleaved(p.main, o.threads));
    for (const PlannedVariant& v : p.sweep_variants) s.sweep.push_back(outcomes(v, run_interleaved(v, o.threads)));
    render_stills(s, o.still_width, o.still_height);
    s.plots = plot_list(p);
    log(p.name + ": " + std::to_string(p.main.runs.size() * (1 + p.sweep_variants.size())) + " runs and stills in " +
        format(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()) + " s");
    scenes.push_back(std::move(s));
  }

  CompareResult result;
  const fs::path manifest_file = o.out_dir / "plots.json";
  io::write_file_atomic(manifest_file, manifest(scenes).dump(2) + "\n");
  // The python3 in PATH may be another installation (pyenv, a venv) than the one Debian's
  // python3-matplotlib went into, so the system interpreter is the fallback.
  int code = -1;
  for (const char* python : {"python3", "/usr/bin/python3"}) {
    code = run_process({python, plot_script().string(), manifest_file.string()});
    if (code != -1 && code != 3) break;
  }
  if (code == -1 || code == 3) {
    result.plot_note = "plots skipped: python3-matplotlib is missing (scripts/setup.sh installs it)";
    for (SceneOutcome& s : scenes) s.plots.clear();
    log(result.plot_note);
  } else if (code != 0) {
    throw std::runtime_error(plot_script().string() + ": plotting failed (exit " + std::to_string(code) + ")");
  } else {
    result.plotted = true;
    for (const SceneOutcome& s : scenes)
      for (const auto& plot : s.plots)
        if (!fs::exists(plot.first)) throw std::runtime_error(plot.first.string() + ": the plot script did not write it");
  }

  std::string renderer;
  {
    // The renderer's name, for the record (the stills' context is gone by now).
    render::HeadlessContext context;
    renderer = context.description();
  }
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  auto write = [&](const fs::path& md, const fs::path& html, const std::function<fs::path(const fs::path&)>& image) {
    Document doc;
    doc.heading(1, o.paper_doc.empty() ? "drape compare" : "Reproducing Kim, Stable SDF-Based Collision Handling");
    doc.paragraph(std::string("Made ") + date + " by drape " + DRAPE_VERSION + " on " + machine_description(o.threads) +
                  ". Stills rendered with " + renderer + ".");
    std::string methods;
    for (ResponseMethod m : all_response_methods()) methods += (methods.empty() ? "`" : ", `") + std::string(to_string(m)) + "`";
    doc.paragraph("Responses " + methods + ", each run with identical settings; ratios are against `" +
                  std::string(to_string(all_response_methods().front())) +
                  "`. The frames of the responses are interleaved in one process, so their `ms_per_frame` share the "
                  "machine's state. Metrics as defined in METRICS.md.");
    if (!result.plot_note.empty()) doc.paragraph(result.plot_note + ".");
    claims(doc, scenes);
    for (const SceneOutcome& s : scenes) scene_section(doc, s, image);
    doc.write_markdown(md);
    if (!html.empty()) doc.write_html(html, "drape compare");
  };
  result.report_md = o.out_dir / "report.md";
  result.report_html = o.out_dir / "report.html";
  write(result.report_md, result.report_html, [](const fs::path& f) { return f; });
  if (!o.paper_doc.empty()) {
    // The images beside the document, named by scene, so the repository holds a few small files.
    const fs::path images = o.paper_doc.parent_path() / o.paper_doc.stem();
    fs::remove_all(images);
    fs::create_directories(images);
    write(o.paper_doc, {}, [&](const fs::path& f) {
      const fs::path copy = images / (f.parent_path().filename().string() + "-" + f.filename().string());
      fs::copy_file(f, copy, fs::copy_options::overwrite_existing);
      return copy;
    });
  }
  return result;
}

}  // namespace drape::report
