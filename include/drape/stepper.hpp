#pragma once
// Algorithm 1 of the paper: one frame of dt is n substeps of dt_s = dt / n, each
//   1. v += g dt_s; p = x + v dt_s              predict (pinned vertices stay)
//   2. project the cloth constraints on p      XPBD stretch + bending, `iterations` passes
//      (with the hierarchy: coarse levels, bending, then the stretch hierarchy_iterations times)
//   3. v = (p - x) / dt_s; x = p               PBD velocity update
//   4. collision handling                       contact search on x, response on v
// Moving solids are placed at the substep's end time before step 4, where x now is.
//
// The `stable` response adds, inside step 2 after the cloth constraints, the faces the previous
// substep's search found over a tip of a solid (a part sharper than the triangles, between their
// vertices), then the vertex contacts it found within a speculative margin, both projected on p with
// position-level friction, so the substep ends with the cloth outside the solids. Step 4 then runs
// as for `proposed`: it catches whatever the margin missed, and the other faces and the edges.
//
// The hierarchy (hierarchy.hpp, on by default for `stable`) starts each pass with the coarse
// levels of the stretch constraints, coarsest first, then projects the bending before the fine
// stretch, so each pass ends as inextensible as the stretch can make it.
//
// With damping (damping.hpp, on by default for `stable`), step 1 first draws the velocities
// toward the cloth's rigid motion: v = v_rigid + exp(-rate dt_s) (v - v_rigid).
//
// Velocities are substep velocities (x advances by v dt_s), so a release at velocity v0 stores
// v0 - g dt_s / 2, the leapfrog start: then a free fall is exact, x0 + v0 t + g t^2 / 2 at every substep.
#include <drape/constraints.hpp>
#include <drape/contact_projection.hpp>
#include <drape/contact_response.hpp>
#include <drape/contact_search.hpp>
#include <drape/damping.hpp>
#include <drape/hierarchy.hpp>
#include <drape/parallel.hpp>

#include <vector>

namespace drape {

struct StepSettings {
  float dt = 0.01f;  ///< frame time step (s)
  int substeps = 5;
  int iterations = 1;                 ///< constraint passes per substep
  Vec3 gravity = Vec3(0.0f, -9.81f, 0.0f);
  float stretch_compliance = 0.0f;    ///< m/N; 0 is inextensible
  float bend_compliance = 1e-3f;      ///< m/N of the cross-edge distance constraints
  /// Coarse levels of the hierarchical stretch solve (hierarchy.hpp): 0 is off, k > 0 at most k
  /// levels, kHierarchyAuto every level the grid has for `stable` and none for the paper's two.
  /// Grid cloths only: a mesh cloth runs the plain solver whatever this says.
  int hierarchy_levels = kHierarchyAuto;
  int hierarchy_iterations = 2;       ///< with the hierarchy: passes over each coarse level and the fine stretch
  /// Rate (1/s) at which the cloth's deformation velocities decay toward its rigid motion
  /// (damping.hpp); kDampingAuto is kStableDamping for `stable` and 0 for the paper's two.
  float damping = kDampingAuto;
  /// How many times its mass a vertex resting on a solid weighs in the hierarchy's coarse levels
  /// (support_inverse_masses, contact_projection.hpp); 1 is its own mass. kSupportAuto is
  /// kStableSupport for `stable` and 1 for the paper's two.
  float hierarchy_support = kSupportAuto;
  /// How much deeper (m) than its corners' field interpolated there a face's deepest point must lie
  /// for `stable` to hold the face off the solid inside the solve: a tip of the solid, sharper than
  /// the triangles (project_tip_contacts, contact_projection.hpp); 0 holds none. kTipDepthAuto is
  /// kStableTipDepth thicknesses. The paper's two responses hold no tips whatever this says.
  float tip_depth = kTipDepthAuto;
  ResponseMethod method = ResponseMethod::Proposed;
  ContactSettings contact;
  float substep_dt() const { return dt / static_cast<float>(substeps); }
  static constexpr int kHierarchyAuto = -1;
  static constexpr int kHierarchyAll = 16;  ///< more levels than any grid has (a level halves it)
  static constexpr float kDampingAuto = -1.0f;
  static constexpr float kStableDamping = 10.0f;
  static constexpr float kSupportAuto = -1.0f;
  static constexpr float kStableSupport = 5.0f;
  static constexpr float kTipDepthAuto = -1.0f;
  static constexpr float kStableTipDepth = 0.5f;  ///< in contact thicknesses
  /// damping with kDampingAuto resolved for the method.
  float damping_in_use() const {
    if (damping != kDampingAuto) return damping;
    return method == ResponseMethod::Stable ? kStableDamping : 0.0f;
  }
  /// hierarchy_support with kSupportAuto resolved for the method.
  float hierarchy_support_in_use() const {
    if (hierarchy_support != kSupportAuto) return hierarchy_support;
    return method == ResponseMethod::Stable ? kStableSupport : 1.0f;
  }
  /// tip_depth with kTipDepthAuto resolved for the method (0 for the paper's two).
  float tip_depth_in_use() const {
    if (method != ResponseMethod::Stable) return 0.0f;
    return tip_depth == kTipDepthAuto ? kStableTipDepth * contact.thickness : tip_depth;
  }
  /// hierarchy_levels with kHierarchyAuto resolved for the method.
  int hierarchy_levels_in_use() const {
    if (hierarchy_levels != kHierarchyAuto) return hierarchy_levels;
    return method == ResponseMethod::Stable ? kHierarchyAll : 0;
  }
};

/// Sets the velocities of a state released at velocity v0 (see the leapfrog note above).
void release(ClothState& state, const Vec3& v0, const StepSettings& settings);

/// What a substep leaves to the next besides the cloth's state: the clock, which places moving
/// solids, and the speculative margin of the last search, whose vertex contacts the `stable`
/// response projects in the next solve. With the state, all a stopped run needs to go on to the
/// same bits (Stepper::resume).
struct StepperCarry {
  double time = 0.0;
  float vertex_margin = 0.0f;
  std::vector<float> previous_clearance;  ///< the search's before the last (the support's, below)
  DescentStarts descent_starts;           ///< where the last search's descents started from
};

/// Wall time and work of the last substep, by phase (the Speed issue's split).
struct SubstepStats {
  double predict_s = 0, constraints_s = 0, search_s = 0, response_s = 0;
  SearchStats search;
  std::size_t corrected_vertices = 0;
};

class Stepper {
 public:
  Stepper(const ClothTopology& topology, std::vector<Solid> solids, StepSettings settings);

  /// One substep. A cloth of fewer than kParallelVertices vertices runs it on the calling thread
  /// alone, whatever the thread limit: the results are the same on any number of threads, and
  /// there waking and joining the other threads at each of the substep's loops costs more than
  /// they take over. drape bench, sphere, 2 cores, ms per frame alone / on both: N = 32 0.46 / 0.78,
  /// N = 48 (2304 vertices) 1.22 / 1.36, N = 64 (4096) 2.28 / 2.09, N = 128 10.1 / 7.1. Except its
  /// contact search, once the last one descended on kSharedDescents elements or more (a mesh's
  /// level set): a microsecond or so each, most of such a frame, shared by all the threads allowed.
  void substep(ClothState& state);
  void frame(ClothState& state);  ///< `substeps` substeps
  static constexpr std::size_t kParallelVertices = 3072;
  /// The bunny's landed sheet at N = 32 descends on about 1,700 elements per search (its frame on
  /// two threads 0.53-0.55 times as long shared); the table's box on about 200, where sharing
  /// each search cost more than it saved.
  static constexpr std::size_t kSharedDescents = 1024;

  /// What the next substep takes from the last one, besides `state` (for checkpoints).
  StepperCarry carry() const { return {time_, vertex_margin_, previous_clearance_, previous_starts_}; }
  /// Takes a new stepper to where the one that returned `carry` stood, its cloth at `state`: the
  /// clock and the solids' placements then, and the last search done again on state.x (the
  /// response since changed only velocities), so the next substep is the one it would have run.
  void resume(const ClothState& state, const StepperCarry& carry);

  const StepSettings& settings() const { return settings_; }
  StepSettings& settings() { return settings_; }
  /// The solids placed at time(): their frames and velocities of the last substep.
  const std::vector<Solid>& solids() const { return solids_; }
  /// Changes a solid's Coulomb coefficient from the next substep on (a viewer's live tuning; the
  /// placements stay the stepper's, driven by the motions).
  void set_friction(std::size_t solid, float friction) { solids_.at(solid).friction = friction; }
  /// Moves a solid's placement at rest by `offset` (world, from where the scene put it), in even
  /// steps over the next frame's substeps: the solid moves kinematically, so contacts see the
  /// velocity of the move (a viewer's drag). Its motion, if any, goes on from the moved placement.
  void drag_solid(std::size_t solid, const Vec3& offset);
  /// Where drag_solid has taken a solid's placement at rest so far.
  const Vec3& solid_drag(std::size_t solid) const { return drags_.at(solid).offset; }
  double time() const { return time_; }  ///< simulated time (s): substeps run times dt_s
  const ClothTopology& topology() const { return topology_; }
  const SubstepStats& last_substep() const { return stats_; }
  /// The coarse levels in use (none when off or for a mesh cloth).
  const Hierarchy& hierarchy() const { return hierarchy_.hierarchy(); }
  /// The corrections of the last substep (for overlays and tests).
  std::span<const VertexCorrection> corrections() const { return corrections_; }
  /// The contacts of the last substep's search (for overlays and tests).
  const ContactSet& contacts() const { return contacts_; }

 private:
  const ClothTopology& topology_;
  std::vector<Solid> solids_;
  std::vector<Transform> rest_;  ///< the solids' placements as given, which their motions offset
  struct Drag {
    Vec3 offset = Vec3::Zero(), target = Vec3::Zero();
    int substeps_left = 0;  ///< until offset reaches target; the solid is re-placed once more at 0
    bool placed = true;     ///< false while the last step's velocity still stands
  };
  std::vector<Drag> drags_;
  void place_solids();
  StepSettings settings_;
  double time_ = 0.0;
  // Scratch reused by every substep: allocated once here.
  std::vector<float> stretch_lambda_, bend_lambda_;
  std::vector<GroupPass> passes_;  ///< the cloth constraints' passes of one solve
  PassScratch pass_scratch_;       ///< where they project
  std::vector<float> supported_inv_mass_;  ///< the hierarchy's inverse masses with the solids' support
  std::vector<float> previous_clearance_;  ///< ContactSet::clearance of the search before the last
  DescentStarts previous_starts_;          ///< ContactSet::starts of the search before the last: the last one's warm starts
  ContactSet contacts_;
  std::vector<VertexCorrection> corrections_;
  VertexMasses damping_masses_;  ///< the damping's weights, kept while the inverse masses stay
  HierarchySolver hierarchy_;  ///< rebuilt only when the levels or iterations in use change (a viewer's)
  int hierarchy_levels_ = 0, hierarchy_iterations_ = 0;
  void update_hierarchy();
  float speculative_margin(const ClothState& state) const;
  float vertex_margin_ = 0.0f;  ///< of the last search
  void search_contacts(const ClothState& state);  ///< step 4's search, with vertex_margin_
  void advance(ClothState& state);  ///< the substep, on whatever threads the caller allows
  Arena alone_{Arena::CallingThreadOnly};  ///< where a small cloth's substeps run
  Arena shared_{Arena::EveryThread};       ///< where a small cloth's search by descent runs
  std::size_t caller_threads_ = 1;         ///< the threads the caller of substep() allows
  bool runs_alone() const { return topology_.vertex_count < kParallelVertices; }
  SubstepStats stats_;
};

}  // namespace drape
