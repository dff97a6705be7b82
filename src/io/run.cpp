#include <drape/io/mesh_io.hpp>
#include <drape/io/run.hpp>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>

namespace drape::io {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

/// A float as the shortest decimal that reads back to it (0.01f is written 0.01, not 0.0099999998).
double decimal(float v) {
  char text[32];
  for (int digits = 1; digits < 9; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, static_cast<double>(v));
    if (std::strtof(text, nullptr) == v) return std::strtod(text, nullptr);
  }
  return static_cast<double>(v);
}

nlohmann::json optional_json(const std::optional<float>& v) { return v ? nlohmann::json(decimal(*v)) : nlohmann::json(); }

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

std::string metrics_csv(const std::vector<SubstepMetrics>& rows) {
  std::string out = "t,mean_displacement,centre_y,contacts,penetration,contact_normal_rms,downhill\n";
  char line[200];
  for (const SubstepMetrics& r : rows) {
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
  return out;
}

/// Index of the first non-finite position or velocity, if any.
std::optional<std::size_t> first_non_finite(const ClothState& s) {
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!s.x[i].allFinite() || !s.v[i].allFinite()) return i;
  return std::nullopt;
}

std::string frame_name(int frame, MeshFormat format) {
  char name[32];
  std::snprintf(name, sizeof name, "%05d.%s", frame, format == MeshFormat::Ply ? "ply" : "obj");
  return name;
}

}  // namespace

void prepare_output_dir(const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw RunError(dir.string() + ": exists and is not a directory");
    if (!force && !fs::is_empty(dir, ec))
      throw RunError(dir.string() + ": output directory is not empty (use --force to overwrite)");
    if (force) fs::remove_all(dir / "frames", ec);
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

RunResult run_scene(const Scene& scene, const RunOptions& options) {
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

  const bool writing = !options.out_dir.empty();
  const MeshFormat format = scene.output.format == "ply" ? MeshFormat::Ply : MeshFormat::Obj;
  const fs::path frames_dir = options.out_dir / "frames";
  auto write_frame = [&](int frame) {
    if (frame % scene.output.every != 0) return;
    if (writing) write_mesh(frames_dir / frame_name(frame, format), format, state.x, topology.triangles);
    if (options.on_output_frame) options.on_output_frame(frame, state);
  };
  if (writing) write_file_atomic(options.out_dir / "scene.json", scene.document.dump(2) + "\n");
  write_frame(0);

  RunResult result;
  result.threads = static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  result.substeps.reserve(static_cast<std::size_t>(scene.frames) * static_cast<std::size_t>(scene.step.substeps));
  std::vector<double> frame_ms;
  frame_ms.reserve(static_cast<std::size_t>(scene.frames));
  const double h = scene.step.substep_dt();
  std::size_t substep_index = 0;
  for (int frame = 1; frame <= scene.frames; ++frame) {
    double frame_s = 0.0;
    for (int k = 0; k < scene.step.substeps; ++k) {
      const auto t0 = Clock::now();
      stepper.substep(state);
      frame_s += std::chrono::duration<double>(Clock::now() - t0).count();
      const SubstepStats& st = stepper.last_substep();
      result.predict_s += st.predict_s;
      result.constraints_s += st.constraints_s;
      result.search_s += st.search_s;
      result.response_s += st.response_s;
      result.search.elements += st.search.elements;
      result.search.culled += st.search.culled;
      result.search.searched += st.search.searched;
      result.search.in_contact += st.search.in_contact;
      result.search.descent_iterations += st.search.descent_iterations;
      ++substep_index;
      result.substeps.push_back(recorder.record(static_cast<double>(substep_index) * h, state, st.corrected_vertices));
    }
    frame_ms.push_back(1e3 * frame_s);
    if (const auto bad = first_non_finite(state)) {
      std::ostringstream msg;
      msg << scene.source << ": the simulation became non-finite at frame " << frame << " (t = " << frame * static_cast<double>(scene.step.dt)
          << " s), vertex " << *bad << "; try more substeps or a larger compliance";
      throw RunError(msg.str());
    }
    write_frame(frame);
    result.frames = frame;
    if (options.on_frame) options.on_frame(frame, scene.frames);
  }

  result.metrics = recorder.summary();
  if (!frame_ms.empty()) {
    std::vector<double> sorted = frame_ms;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    result.ms_per_frame = sorted[sorted.size() / 2];
  }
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
      {"threads", result.threads},
      {"frames", result.frames},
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
      {"contact_search_per_substep",
       {{"elements", static_cast<double>(result.search.elements) / substeps_run},
        {"culled", static_cast<double>(result.search.culled) / substeps_run},
        {"searched", static_cast<double>(result.search.searched) / substeps_run},
        {"in_contact", static_cast<double>(result.search.in_contact) / substeps_run},
        {"mean_descent_iterations",
         result.search.searched ? static_cast<double>(result.search.descent_iterations) /
                                      static_cast<double>(result.search.searched)
                                : 0.0}}}};
  result.wall_s = std::chrono::duration<double>(Clock::now() - run_start).count();
  result.summary["wall_time_s"] = result.wall_s;
  if (writing) {
    write_file_atomic(options.out_dir / "metrics.csv", metrics_csv(result.substeps));
    write_file_atomic(options.out_dir / "summary.json", result.summary.dump(2) + "\n");
  }
  return result;
}

}  // namespace drape::io
