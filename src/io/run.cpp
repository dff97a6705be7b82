#include <drape/io/mesh_io.hpp>
#include <drape/io/run.hpp>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <sstream>

namespace drape::io {
namespace fs = std::filesystem;

double decimal(float v) {
  char text[32];
  for (int digits = 1; digits < 9; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, static_cast<double>(v));
    if (std::strtof(text, nullptr) == v) return std::strtod(text, nullptr);
  }
  return static_cast<double>(v);
}

double upper_median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

namespace {

using Clock = std::chrono::steady_clock;

nlohmann::json optional_json(const std::optional<float>& v) { return v ? nlohmann::json(decimal(*v)) : nlohmann::json(); }

constexpr std::string_view kCsvHeader = "t,mean_displacement,centre_y,contacts,penetration,contact_normal_rms,downhill\n";

void append_csv_row(std::string& out, const SubstepMetrics& r) {
  char line[200];
  std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%zu,%.9g,%.9g,", r.t, r.mean_displacement, r.centre_y, r.contacts,
                r.penetration, r.contact_normal_rms);
  out += line;
  // Empty where the scene has no downhill direction.
  if (r.downhill) {
    std::snprintf(line, sizeof line, "%.9g", *r.downhill);
    out += line;
  }
  out += '\n';
}

std::string frame_name(int frame, MeshFormat format) {
  char name[32];
  std::snprintf(name, sizeof name, "%05d.%s", frame, format == MeshFormat::Ply ? "ply" : "obj");
  return name;
}

}  // namespace

nlohmann::json metrics_json(const MetricsSummary& m, double ms_per_frame) {
  return {{"ms_per_frame", ms_per_frame},
          {"max_penetration", decimal(m.max_penetration)},
          {"jitter_rms", optional_json(m.jitter_rms)},
          {"normal_std", optional_json(m.normal_std)},
          {"normal_speed_rms", optional_json(m.normal_speed_rms)},
          {"slide_accel", optional_json(m.slide_accel)},
          {"slide_accel_expected", optional_json(m.slide_accel_expected)},
          {"slide_accel_ratio", optional_json(m.slide_accel_ratio)},
          {"max_strain", decimal(m.max_strain)},
          {"jitter_samples", m.jitter_samples},
          {"steady_contact_vertices", m.steady_contact_vertices}};
}

void prepare_output_dir(const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw RunError(dir.string() + ": exists and is not a directory");
    if (!force && !fs::is_empty(dir, ec))
      throw RunError(dir.string() + ": output directory is not empty (use --force to overwrite)");
    if (force) {
      fs::remove_all(dir / "frames", ec);
      fs::remove(dir / "checkpoint.bin", ec);  // an earlier run's state is not this one's
    }
  }
  fs::create_directories(dir / "frames", ec);
  if (ec) throw RunError(dir.string() + ": cannot create the output directory: " + ec.message());
  // Probe once, so an unwritable folder is refused before any simulation time is spent.
  const fs::path probe = dir / ".drape-write-test";
  if (std::FILE* f = std::fopen(probe.c_str(), "w")) {
    std::fclose(f);
    fs::remove(probe, ec);
  } else {
    throw RunError(dir.string() + ": output directory is not writable");
  }
}

void StateGuard::check(const ClothState& s, int frame, float dt, const std::string& source) {
  auto fail = [&](std::size_t vertex, const std::string& what, const std::string& hint) {
    std::ostringstream msg;
    msg << source << ": " << what << " at frame " << frame << " (t = " << frame * static_cast<double>(dt)
        << " s), vertex " << vertex << "; " << hint;
    throw RunError(msg.str());
  };
  std::size_t fastest = 0;
  float top_speed = 0.0f;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!s.x[i].allFinite() || !s.v[i].allFinite())
      fail(i, "the simulation became non-finite", "try more substeps or a larger compliance");
    const float speed = s.v[i].norm();
    if (speed > top_speed) {
      top_speed = speed;
      fastest = i;
    }
  }
  if (top_speed > guards_.max_speed) {
    std::ostringstream what;
    what << "a vertex moves at " << top_speed << " m/s, faster than guards.max_speed (" << guards_.max_speed << " m/s),";
    fail(fastest, what.str(), "try more substeps or a smaller time step (or raise guards.max_speed)");
  }
  const auto [strain, strained] = max_strain(topology_.stretch, s.x);
  strain_growth = strain > guards_.max_strain && strain > last_strain ? strain_growth + 1 : 0;
  last_strain = strain;
  if (strain_growth >= kStrainGrowthFrames) {
    std::ostringstream what;
    what << "the stretch error keeps growing (strain " << strain << ", above guards.max_strain " << guards_.max_strain
         << ", grew " << strain_growth << " frames in a row)";
    // The hierarchy holds fine grids that one pass per substep cannot (sphere at N = 128).
    fail(strained, what.str(),
         hierarchy_would_help_ ? "try \"hierarchy_levels\": 16, more iterations or substeps (or raise guards.max_strain)"
                               : "try more iterations or substeps (or raise guards.max_strain)");
  }
}

namespace {

/// The files of a run directory as the run loop writes them; does nothing without a directory.
class RunDirectory {
 public:
  RunDirectory(const Scene& scene, const fs::path& dir, const Checkpoint* resume)
      : dir_(dir), format_(scene.output.format == "ply" ? MeshFormat::Ply : MeshFormat::Obj), every_(scene.output.every) {
    if (dir_.empty()) return;
    const fs::path csv = dir_ / "metrics.csv";
    if (resume) {
      // The rows after the checkpoint are simulated again: cut them off first.
      std::error_code ec;
      const std::uintmax_t size = fs::file_size(csv, ec);
      if (ec || size < resume->csv_bytes)
        throw RunError(csv.string() + ": missing or shorter than at the checkpoint (frame " +
                       std::to_string(resume->frame) + "); cannot resume");
      fs::resize_file(csv, resume->csv_bytes);
      csv_bytes_ = resume->csv_bytes;
    } else {
      write_file_atomic(dir_ / "scene.json", scene_json(scene));
      write_file_atomic(csv, kCsvHeader);
      csv_bytes_ = kCsvHeader.size();
    }
    csv_.reset(std::fopen(csv.c_str(), "ab"));
    if (!csv_) throw RunError("cannot append to " + csv.string());
  }

  /// The text of DIR/scene.json, whose hash a checkpoint keeps.
  static std::string scene_json(const Scene& scene) { return scene.document.dump(2) + "\n"; }

  void frame(int frame, const ClothState& state, const ClothTopology& topology) const {
    if (!dir_.empty() && frame % every_ == 0)
      write_mesh(dir_ / "frames" / frame_name(frame, format_), format_, state.x, topology.triangles);
  }

  /// One frame's rows in one write, flushed: the file grows by whole frames.
  void rows(const std::vector<SubstepMetrics>& rows) {
    if (dir_.empty()) return;
    std::string text;
    for (const SubstepMetrics& r : rows) append_csv_row(text, r);
    if (std::fwrite(text.data(), 1, text.size(), csv_.get()) != text.size() || std::fflush(csv_.get()) != 0)
      throw RunError("cannot write " + (dir_ / "metrics.csv").string());
    csv_bytes_ += text.size();
  }
  std::uint64_t csv_bytes() const { return csv_bytes_; }

  void checkpoint(const Checkpoint& c) const {
    if (!dir_.empty()) write_checkpoint(dir_ / "checkpoint.bin", c);
  }

  void finish(const nlohmann::json& summary, bool complete) const {
    if (dir_.empty()) return;
    write_file_atomic(dir_ / "summary.json", summary.dump(2) + "\n");
    std::error_code ignored;  // a finished run has nothing left to resume
    if (complete) fs::remove(dir_ / "checkpoint.bin", ignored);
  }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  fs::path dir_;
  MeshFormat format_;
  int every_;
  std::unique_ptr<std::FILE, FileCloser> csv_;
  std::uint64_t csv_bytes_ = 0;
};

void add(SearchStats& total, const SearchStats& s) {
  total.elements += s.elements;
  total.culled += s.culled;
  total.searched += s.searched;
  total.in_contact += s.in_contact;
  total.descent_iterations += s.descent_iterations;
  total.descended += s.descended;
  total.tips += s.tips;
}

}  // namespace

SearchPerSubstep per_substep(const SearchStats& total, double substeps) {
  auto per = [&](std::size_t n) { return static_cast<double>(n) / substeps; };
  return {per(total.elements), per(total.culled),  per(total.searched), per(total.in_contact),
          per(total.descended), per(total.tips),
          total.searched ? static_cast<double>(total.descent_iterations) / static_cast<double>(total.searched) : 0.0};
}

nlohmann::json to_json(const SearchPerSubstep& s) {
  return {{"elements", s.elements},   {"culled", s.culled}, {"searched", s.searched},
          {"in_contact", s.in_contact}, {"descended", s.descended}, {"tips", s.tips},
          {"mean_descent_iterations", s.mean_descent_iterations}};
}

RunResult run_scene(const Scene& scene, const RunOptions& options, const Checkpoint* resume) {
  const auto run_start = Clock::now();
  std::optional<tbb::global_control> thread_limit;
  if (options.threads > 0)
    thread_limit.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(options.threads));

  const ClothTopology topology = build_topology(scene.cloth);
  ClothState state = make_state(scene.cloth, scene.mass, scene.pins);
  release(state, scene.initial_velocity, scene.step);
  Stepper stepper(topology, scene.solids, scene.step);
  MetricsRecorder recorder(topology, stepper.solids(), scene.step.gravity, scene.metrics);
  recorder.start(state);
  StateGuard guard(topology, scene.guards, &scene.step);

  RunResult result;
  result.threads = static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  if (resume) {
    state.x = resume->x;
    state.v = resume->v;
    stepper.resume(state, resume->stepper);
    recorder.restore(resume->metrics);
    guard.last_strain = resume->last_strain;
    guard.strain_growth = resume->strain_growth;
    result.frames = resume->frame;
    result.predict_s = resume->predict_s;
    result.constraints_s = resume->constraints_s;
    result.search_s = resume->search_s;
    result.response_s = resume->response_s;
    result.search = resume->search;
  }
  RunDirectory out(scene, options.out_dir, resume);
  // Each kept frame goes to the run directory and to the caller's hook (drape run --render).
  auto output_frame = [&](int frame) {
    out.frame(frame, state, topology);
    if (options.on_output_frame && frame % scene.output.every == 0) options.on_output_frame(frame, state);
  };
  if (!resume) output_frame(0);
  const std::uint64_t scene_hash =
      resume ? resume->scene_hash : options.out_dir.empty() ? 0 : content_hash(RunDirectory::scene_json(scene));

  auto checkpoint = [&] {
    Checkpoint c;
    c.frame = result.frames;
    c.x = state.x;
    c.v = state.v;
    c.stepper = stepper.carry();
    c.metrics = recorder.progress();
    c.last_strain = guard.last_strain;
    c.strain_growth = guard.strain_growth;
    c.csv_bytes = out.csv_bytes();
    c.predict_s = result.predict_s;
    c.constraints_s = result.constraints_s;
    c.search_s = result.search_s;
    c.response_s = result.response_s;
    c.search = result.search;
    c.scene_hash = scene_hash;
    c.source = scene.source;
    std::error_code ec;  // an empty base (the built-in scene) stays empty: the working directory
    c.base_dir = scene.base_dir.empty() ? std::string() : fs::absolute(scene.base_dir, ec).string();
    out.checkpoint(c);
  };

  result.frame_ms.reserve(static_cast<std::size_t>(std::max(0, scene.frames - result.frames)));
  std::vector<SubstepMetrics> rows;
  rows.reserve(static_cast<std::size_t>(scene.step.substeps));
  const double h = scene.step.substep_dt();
  auto substep_index = static_cast<std::size_t>(result.frames) * static_cast<std::size_t>(scene.step.substeps);
  for (int frame = result.frames + 1; frame <= scene.frames; ++frame) {
    double frame_s = 0.0;
    rows.clear();
    for (int k = 0; k < scene.step.substeps; ++k) {
      const auto t0 = Clock::now();
      stepper.substep(state);
      frame_s += std::chrono::duration<double>(Clock::now() - t0).count();
      const SubstepStats& st = stepper.last_substep();
      result.predict_s += st.predict_s;
      result.constraints_s += st.constraints_s;
      result.search_s += st.search_s;
      result.response_s += st.response_s;
      add(result.search, st.search);
      ++substep_index;
      const auto m0 = Clock::now();
      rows.push_back(recorder.record(static_cast<double>(substep_index) * h, state, st.corrected_vertices));
      result.metrics_s += std::chrono::duration<double>(Clock::now() - m0).count();
    }
    result.frame_ms.push_back(1e3 * frame_s);
    // Checked before anything of this frame is written, so no output ever holds a NaN.
    guard.check(state, frame, scene.step.dt, scene.source);
    output_frame(frame);
    out.rows(rows);
    if (options.keep_substeps) result.substeps.insert(result.substeps.end(), rows.begin(), rows.end());
    result.frames = frame;
    if (options.on_frame) options.on_frame(frame, scene.frames);
    result.interrupted = options.stop && options.stop->load() && frame < scene.frames;
    const bool due = options.checkpoint_every > 0 && frame % options.checkpoint_every == 0 && frame < scene.frames;
    if (result.interrupted || due) checkpoint();
    if (result.interrupted) break;
  }

  result.metrics = recorder.summary();
  result.ms_per_frame = upper_median(result.frame_ms);
  const double substeps_run = std::max<double>(1.0, static_cast<double>(substep_index));
  result.summary = {
      {"drape_version", DRAPE_VERSION},
      {"scene", scene.name},
      {"source", scene.source},
      {"method", std::string(to_string(scene.step.method))},
      {"N", scene.cloth.grid_columns},
      {"vertices", topology.vertex_count},
      {"triangles", topology.triangles.size()},
      {"dt", decimal(scene.step.dt)},
      {"substeps", scene.step.substeps},
      {"iterations", scene.step.iterations},
      {"hierarchy_levels", stepper.hierarchy().levels.size()},
      {"hierarchy_support", decimal(scene.step.hierarchy_support_in_use())},
      {"tip_depth", decimal(scene.step.tip_depth_in_use())},
      {"damping", decimal(scene.step.damping_in_use())},
      {"threads", result.threads},
      {"frames", result.frames},
      {"interrupted", result.interrupted},
      {"simulated_s", result.frames * static_cast<double>(scene.step.dt)},
      {"metrics", metrics_json(result.metrics, result.ms_per_frame)},
      {"metrics_config",
       {{"penetration_after", scene.metrics.penetration_after},
        {"window", {scene.metrics.window_begin, scene.metrics.window_end}},
        {"contact_band", decimal(scene.metrics.contact_band)}}},
      {"time_s",
       {{"predict", result.predict_s},
        {"constraints", result.constraints_s},
        {"contact_search", result.search_s},
        {"response", result.response_s}}},
      {"contact_search_per_substep", to_json(per_substep(result.search, substeps_run))}};
  result.wall_s = std::chrono::duration<double>(Clock::now() - run_start).count();
  result.summary["wall_time_s"] = result.wall_s;
  out.finish(result.summary, !result.interrupted);
  return result;
}

}  // namespace drape::io
