#pragma once
// Running a scene: the stepper, the metrics recorder and the run directory
//   DIR/frames/00000.obj ...   one mesh per written frame (frame 0 is the initial state)
//   DIR/metrics.csv            one row per substep (SubstepMetrics, in its order)
//   DIR/summary.json           settings, every METRICS.md metric, timings
//   DIR/scene.json             the scene as run (after --set overrides)
#include <drape/io/scene.hpp>
#include <drape/metrics.hpp>

#include <filesystem>
#include <functional>
#include <stdexcept>

namespace drape::io {

/// A run that cannot start (output directory) or that went wrong (non-finite state).
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunOptions {
  std::filesystem::path out_dir;  ///< empty: write nothing (tests, benchmarks)
  bool force = false;             ///< allow a non-empty out_dir (its drape outputs are replaced)
  int threads = 0;                ///< 0: all cores
  /// Called after every frame with (frames done, frames in all); not timed.
  std::function<void(int, int)> on_frame;
  /// Called with (frame, state) for every frame the output keeps (frame 0 and each
  /// output.every-th), whether or not out_dir is set; not timed. `drape run --render` draws here.
  std::function<void(int, const ClothState&)> on_output_frame;
};

struct RunResult {
  MetricsSummary metrics;
  double ms_per_frame = 0;  ///< median frame wall time, metrics excluded (METRICS.md)
  double wall_s = 0;        ///< whole run, writing included
  int frames = 0;
  int threads = 0;
  double predict_s = 0, constraints_s = 0, search_s = 0, response_s = 0;  ///< summed over the run
  SearchStats search;                   ///< summed over the run
  std::vector<SubstepMetrics> substeps; ///< the rows of metrics.csv
  nlohmann::json summary;               ///< the content of summary.json
};

/// Refuses an output directory that exists, is not empty and force is off, or that cannot be created.
void prepare_output_dir(const std::filesystem::path& dir, bool force);

/// Runs the scene for scene.frames frames. Throws RunError when the state stops being finite
/// (naming the frame and vertex); the files written up to then stay.
RunResult run_scene(const Scene& scene, const RunOptions& options);

}  // namespace drape::io
