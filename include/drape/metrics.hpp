#pragma once
// The METRICS.md yardstick, computed from states after every substep; it reads states only and
// never touches the stepper's hot path.
// With moving solids, give the recorder the Stepper's solids (Stepper::solids()): phi and grad phi
// are then taken in each solid's frame at that substep and velocities relative to its surface.
#include <drape/cloth.hpp>
#include <drape/sdf.hpp>

#include <optional>
#include <utility>
#include <vector>

namespace drape {

struct MetricsConfig {
  double penetration_after = 0.5;  ///< max_penetration counts t >= this (s)
  double window_begin = 1.5;       ///< jitter / normal_std / normal_speed / strain window (s)
  double window_end = 3.0;
  float contact_band = 0.01f;      ///< phi below this counts as in contact (m)
  double slide_begin = 0.5;        ///< slide_accel fit window (s)
  double slide_end = 1.5;
  std::optional<Vec3> slide_direction;  ///< downhill unit vector d; set for incline scenes
  std::size_t slide_solid = 0;          ///< the solid the sheet slides on (its normal and friction)
};

/// One row of metrics.csv.
struct SubstepMetrics {
  double t = 0;
  float mean_displacement = 0;
  float centre_y = 0;
  std::size_t contacts = 0;   ///< vertices corrected in this substep
  float penetration = 0;      ///< max(0, -phi) over vertices now
  /// RMS of phi(x_i(t_k)) - phi(x_i(t_{k-1})) over the vertices in contact at k and k-1 (the
  /// jitter_rms samples of this one substep, at any t); 0 when none is.
  float contact_normal_rms = 0;
  /// Incline scenes: (centroid - initial centroid) . d, the downhill travel of the sheet.
  std::optional<float> downhill;
};

struct MetricsSummary {
  float max_penetration = 0;
  std::optional<float> jitter_rms, normal_std, normal_speed_rms;  ///< empty: no samples in the window
  std::optional<float> slide_accel, slide_accel_expected, slide_accel_ratio;
  float max_strain = 0;
  std::size_t jitter_samples = 0;
  std::size_t steady_contact_vertices = 0;  ///< vertices in contact at every substep of the window
};

class MetricsRecorder {
 public:
  MetricsRecorder(const ClothTopology& topology, const std::vector<Solid>& solids, const Vec3& gravity,
                  MetricsConfig config);
  /// The state at t = 0, before the first substep.
  void start(const ClothState& state);
  /// The state after the substep ending at time t.
  SubstepMetrics record(double t, const ClothState& state, std::size_t contacts);
  MetricsSummary summary() const;

  /// Everything the recorder accumulated since start(): a checkpoint saves it, so that a resumed
  /// run ends with the same summary, bit for bit, as one that never stopped.
  struct Progress {
    std::vector<Vec3> previous_x;
    std::vector<float> previous_phi;
    // normal_std: per-vertex running mean / M2 (Welford) of phi over the window, and whether the
    // vertex stayed in contact at every substep of it.
    std::vector<double> phi_mean, phi_m2;
    std::vector<char> always_in_contact;
    std::size_t window_samples = 0;
    double jitter_sum_sq = 0, normal_speed_sum_sq = 0;
    std::size_t jitter_count = 0;
    float max_penetration = 0, max_strain = 0;
    Vec3 centroid0 = Vec3::Zero();
    std::vector<double> slide_t, slide_s;
  };
  const Progress& progress() const { return acc_; }
  /// Continues from a saved progress (of a recorder of the same topology and config).
  void restore(Progress progress) { acc_ = std::move(progress); }

 private:
  const ClothTopology& topology_;
  const std::vector<Solid>& solids_;
  Vec3 gravity_;
  MetricsConfig config_;
  Progress acc_;
  std::vector<SolidSample> nearest_;  ///< scratch of record(): the nearest solid of each vertex
};

}  // namespace drape
