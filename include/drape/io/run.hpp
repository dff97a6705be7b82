#pragma once
// Running a scene: the stepper, the metrics recorder and the run directory
//   DIR/frames/00000.obj ...   one mesh per written frame (frame 0 is the initial state)
//   DIR/metrics.csv            one row per substep (SubstepMetrics, in its order), appended frame by frame
//   DIR/summary.json           settings, every METRICS.md metric, timings; "interrupted"
//   DIR/scene.json             the scene as run (after --set overrides)
//   DIR/checkpoint.bin         the state at the last checkpoint, while the run is unfinished
// Every file but metrics.csv is written atomically (a temporary file, then a rename); metrics.csv
// grows by whole frames and a resumed run cuts it back to its checkpoint first.
#include <drape/io/scene.hpp>
#include <drape/metrics.hpp>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace drape::io {

/// A run that cannot start (output directory, checkpoint) or that went wrong (non-finite state,
/// a guard of the scene tripped).
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunOptions {
  std::filesystem::path out_dir;  ///< empty: write nothing (tests, benchmarks)
  bool force = false;             ///< allow a non-empty out_dir (its drape outputs are replaced)
  int threads = 0;                ///< 0: all cores
  int checkpoint_every = 10;      ///< frames between checkpoints; 0: only when stopped
  bool keep_substeps = true;      ///< keep every metrics row in RunResult::substeps (memory grows with the run)
  /// When it becomes true (a signal handler may set it), the run finishes the frame it is in,
  /// writes a checkpoint and summary.json with "interrupted": true, and returns.
  const std::atomic<bool>* stop = nullptr;
  /// Called after every frame with (frames done, frames in all); not timed.
  std::function<void(int, int)> on_frame;
  /// Called with (frame, state) for every frame the output keeps (frame 0 and each
  /// output.every-th), whether or not out_dir is set; not timed. `drape run --render` draws here.
  std::function<void(int, const ClothState&)> on_output_frame;
};

/// The contact search's counters per substep of a run, from its totals (summary.json's
/// `contact_search_per_substep`, and `drape bench`'s).
struct SearchPerSubstep {
  double elements = 0, culled = 0, searched = 0, in_contact = 0, descended = 0, tips = 0;
  double mean_descent_iterations = 0;  ///< per searched element
};
SearchPerSubstep per_substep(const SearchStats& total, double substeps);
/// Its JSON object, with the names above.
nlohmann::json to_json(const SearchPerSubstep& s);

struct RunResult {
  MetricsSummary metrics;
  double ms_per_frame = 0;  ///< median frame wall time of this invocation, metrics excluded (METRICS.md)
  double wall_s = 0;        ///< this invocation, writing included
  int frames = 0;           ///< frames done, counting those before a resume
  int threads = 0;
  bool interrupted = false; ///< stopped by RunOptions::stop before the last frame
  double predict_s = 0, constraints_s = 0, search_s = 0, response_s = 0;  ///< summed over the run
  double metrics_s = 0;                 ///< MetricsRecorder time of this invocation (outside the frame times)
  std::vector<double> frame_ms;         ///< this invocation's frame wall times, metrics excluded
  SearchStats search;                   ///< summed over the run
  std::vector<SubstepMetrics> substeps; ///< this invocation's rows of metrics.csv, if kept
  nlohmann::json summary;               ///< the content of summary.json
};

/// The state of an unfinished run after a whole frame: what DIR/checkpoint.bin holds.
struct Checkpoint {
  int frame = 0;  ///< frames done
  std::vector<Vec3> x, v;
  StepperCarry stepper;  ///< the stepper's own carry-over (clock, last search's margin)
  MetricsRecorder::Progress metrics;
  float last_strain = 0.0f;  ///< the strain guard's history (StateGuard)
  int strain_growth = 0;
  std::uint64_t csv_bytes = 0;  ///< length of metrics.csv after this frame
  double predict_s = 0, constraints_s = 0, search_s = 0, response_s = 0;
  SearchStats search;
  std::uint64_t scene_hash = 0;  ///< of DIR/scene.json, so an edited scene is not resumed
  std::string source;            ///< Scene::source and base_dir, to read scene.json as the original
  std::string base_dir;
};

/// Writes a checkpoint atomically: a versioned binary file in the host's byte order (a checkpoint
/// resumes on the machine that wrote it, or one like it).
void write_checkpoint(const std::filesystem::path& file, const Checkpoint& checkpoint);
/// Reads a checkpoint; throws RunError when it is missing, of another version, truncated or corrupt.
Checkpoint read_checkpoint(const std::filesystem::path& file);
/// FNV-1a of a text (the scene.json a checkpoint belongs to).
std::uint64_t content_hash(std::string_view text);

/// A float as the shortest decimal that reads back to it (0.01f is written 0.01, not 0.0099999998).
double decimal(float v);

/// The upper median (0 when empty): METRICS.md's ms_per_frame is that of the frame times.
double upper_median(std::vector<double> values);

/// The "metrics" object of summary.json: ms_per_frame and every METRICS.md metric of a summary
/// (null where it has no samples). Other engines' runs (drape::bullet) are reported with it too.
nlohmann::json metrics_json(const MetricsSummary& metrics, double ms_per_frame);

/// Refuses an output directory that exists, is not empty and force is off, or that cannot be created.
void prepare_output_dir(const std::filesystem::path& dir, bool force);

/// Runs the scene for scene.frames frames, or from `resume` on (its frames already done). Throws
/// RunError when the state stops being finite or trips a guard (naming the frame and vertex); the
/// files written up to then stay, and none holds a NaN.
RunResult run_scene(const Scene& scene, const RunOptions& options, const Checkpoint* resume = nullptr);

/// What `drape run --resume DIR` continues: the scene of DIR/scene.json and DIR/checkpoint.bin.
struct ResumePoint {
  Scene scene;
  Checkpoint checkpoint;
};
/// Reads and checks a run directory to resume; throws RunError (or SceneError) saying what is wrong.
ResumePoint prepare_resume(const std::filesystem::path& dir);

/// Checks a state after each frame against the scene's guards. Cheap (one pass over vertices and
/// edges), so it runs every frame, outside the stepper.
class StateGuard {
 public:
  /// `step`: the settings of the drape stepper that advances the state, so that a growing strain
  /// names the remedies it has not in use (the hierarchy, for a grid cloth without it); nullptr
  /// for another engine's state.
  StateGuard(const ClothTopology& topology, const Guards& guards, const StepSettings* step)
      : topology_(topology), guards_(guards), hierarchy_would_help_(step && topology.grid_columns > 0 &&
                                                                    step->hierarchy_levels_in_use() == 0) {}
  /// Throws RunError "SOURCE: ... at frame F (t = T s), vertex I ..." when a vertex is not finite,
  /// moves faster than guards.max_speed, or the largest edge strain is above guards.max_strain and
  /// has grown for kStrainGrowthFrames frames in a row.
  void check(const ClothState& state, int frame, float dt, const std::string& source);
  float last_strain = 0.0f;  ///< largest strain at the last check
  int strain_growth = 0;     ///< frames in a row it grew while above the limit

 private:
  const ClothTopology& topology_;
  Guards guards_;
  bool hierarchy_would_help_;
};

}  // namespace drape::io
