#include <drape/stepper.hpp>

#include <drape/parallel.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace drape {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// Vertices per chunk of the stepper's own loops (a few nanoseconds of work each).
constexpr std::size_t kVertexGrain = 2048;

/// The coordinates of a range of vertices as one array: for the loops whose operations are the same
/// for each coordinate, four coordinates at a time.
Eigen::Map<Eigen::ArrayXf> coordinates(std::vector<Vec3>& of, const ChunkRange& range) {
  return {of[range.begin()].data(), 3 * static_cast<Eigen::Index>(range.size())};
}

}  // namespace

void release(ClothState& state, const Vec3& v0, const StepSettings& settings) {
  const Vec3 start = v0 - 0.5f * settings.substep_dt() * settings.gravity;
  for (std::size_t i = 0; i < state.size(); ++i) state.v[i] = state.inv_mass[i] > 0.0f ? start : Vec3::Zero();
}

Stepper::Stepper(const ClothTopology& topology, std::vector<Solid> solids, StepSettings settings)
    : topology_(topology),
      solids_(std::move(solids)),
      settings_(settings),
      stretch_lambda_(topology.stretch.constraints.size()),
      bend_lambda_(topology.bending.constraints.size()),
      corrections_(topology.vertex_count) {
  update_hierarchy();
  for (Solid& solid : solids_) {
    rest_.push_back(solid.shape.transform);
    place_at(solid, solid.shape.transform, 0.0);
  }
  drags_.resize(solids_.size());
  if (runs_alone()) {  // here, not in the first substep's time
    alone_.prepare();
    shared_.prepare();
  }
}

void Stepper::drag_solid(std::size_t solid, const Vec3& offset) {
  Drag& d = drags_.at(solid);
  d.target = offset;
  d.substeps_left = settings_.substeps;
}

void Stepper::place_solids() {
  const float h = settings_.substep_dt();
  for (std::size_t k = 0; k < solids_.size(); ++k) {
    Drag& d = drags_[k];
    Vec3 drag_velocity = Vec3::Zero();
    if (d.substeps_left > 0) {
      const Vec3 step = (d.target - d.offset) / static_cast<float>(d.substeps_left--);
      d.offset += step;
      drag_velocity = step / h;
      d.placed = false;
    } else if (!d.placed) {
      d.placed = true;  // at rest again: once more, to take the drag's velocity away
    } else if (!solids_[k].motion.moving()) {
      continue;
    }
    Transform rest = rest_[k];
    rest.translation += d.offset;
    place_at(solids_[k], rest, time_);
    solids_[k].velocity.linear += drag_velocity;
  }
}

float Stepper::speculative_margin(const ClothState& s) const {
  // Far enough to catch every element that can reach a solid during the next substep: twice the
  // largest distance a vertex moved in this one, plus what gravity adds.
  const float h = settings_.substep_dt();
  const float fastest = parallel_fold(
      0, s.size(), 4096, 0.0f,
      [&](const ChunkRange& range, float m) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) m = std::max(m, s.v[i].squaredNorm());
        return m;
      },
      [](float a, float b) { return std::max(a, b); });
  return 2.0f * std::sqrt(fastest) * h + settings_.gravity.norm() * h * h;
}

void Stepper::update_hierarchy() {
  const int levels = settings_.hierarchy_levels_in_use();
  if (levels == hierarchy_levels_ && settings_.hierarchy_iterations == hierarchy_iterations_) return;
  hierarchy_levels_ = levels;
  hierarchy_iterations_ = settings_.hierarchy_iterations;
  hierarchy_ = HierarchySolver(topology_, levels, hierarchy_iterations_);
}

void Stepper::substep(ClothState& s) {
  if (runs_alone()) {
    caller_threads_ = threads_allowed();  // the caller's, before the one-thread arena hides them
    alone_.run([&] { advance(s); });
  } else {
    advance(s);
  }
}

void Stepper::advance(ClothState& s) {
  const float h = settings_.substep_dt();
  const Vec3 g = settings_.gravity;
  // Moving solids are placed where they are at the end of the substep: the stable response's
  // contacts inside the solve and the collision handling of step 4 both meet them there.
  time_ += static_cast<double>(h);
  place_solids();
  auto t0 = Clock::now();

  // 1. Predict: v += g dt_s; p = x + v dt_s. Pinned vertices (inverse mass 0) stay where they are.
  // With damping the deformation's part of v decays first (uniform gravity commutes with it).
  // Beside it, the masses the hierarchy weighs the cloth by, with the solids' support as the last
  // two searches found it (none before the first).
  const float rate = settings_.damping_in_use();
  const RigidMotion rigid = rate > 0.0f ? rigid_motion(s.x, s.v, damping_masses_.of(s.inv_mass)) : RigidMotion{};
  const float kept = kept_fraction(rate, h);
  update_hierarchy();
  const float support = settings_.hierarchy_support_in_use();
  const bool supported = support > 1.0f && !hierarchy_.empty() && contacts_.clearance.size() == s.size();
  if (supported) supported_inv_mass_.resize(s.size());  // allocates in the first substep only
  parallel_chunks(0, s.size(), kVertexGrain, [&](const ChunkRange& range) {
    if (rate > 0.0f) damp(s.v, s.x, s.inv_mass, rigid, kept, range.begin(), range.end());
    if (supported)
      support_inverse_masses(s.inv_mass, contacts_.clearance, previous_clearance_, settings_.contact.thickness,
                             support, supported_inv_mass_, range.begin(), range.end());
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      if (s.inv_mass[i] > 0.0f) s.v[i] += h * g;
    coordinates(s.p, range) = coordinates(s.x, range) + h * coordinates(s.v, range);
  });
  stats_.predict_s = seconds_since(t0);

  // 2. Project the cloth constraints on p (XPBD: multipliers restart every substep).
  t0 = Clock::now();
  const bool stable = settings_.method == ResponseMethod::Stable;
  const GroupPass stretch{topology_.stretch, settings_.stretch_compliance, stretch_lambda_},
      bending{topology_.bending, settings_.bend_compliance, bend_lambda_};
  for (const GroupPass& pass : {stretch, bending})
    if (pass.uses_multipliers()) std::fill(pass.lambda.begin(), pass.lambda.end(), 0.0f);
  // Without the hierarchy stretch, then bending; with it the coarse levels, bending, then the fine
  // stretch hierarchy_iterations times, so each pass ends as inextensible as the stretch can make it.
  passes_.clear();  // keeps its capacity: no allocation after the first substep
  if (hierarchy_.empty()) {
    passes_.push_back(stretch);
    passes_.push_back(bending);
  } else {
    passes_.push_back(bending);
    for (int k = 0; k < hierarchy_iterations_; ++k) passes_.push_back(stretch);
  }
  for (int it = 0; it < settings_.iterations; ++it) {
    hierarchy_.solve(s.p, supported ? std::span<const float>(supported_inv_mass_) : s.inv_mass);  // nothing without it
    project_groups(passes_, s.p, s.inv_mass, h, pass_scratch_);
    // Solved last, so the substep ends outside the solids; the solids moved over this substep once.
    // The tips first: their pushes move faces' corners, which the vertices' contacts then take.
    if (stable) {
      project_tip_contacts(s.p, s.x, topology_, s.inv_mass, solids_, settings_.contact, h, contacts_);
      project_vertex_contacts(s.p, s.x, s.inv_mass, solids_, settings_.contact.thickness, it == 0 ? h : 0.0f, h,
                              contacts_);
    }
  }
  stats_.constraints_s = seconds_since(t0);

  // 3. v = (p - x) / dt_s; x = p. Evaluated as v + (p - p_predicted) / dt_s, the same value in exact
  // arithmetic: in float32 the difference of two positions metres from the origin loses ~1e-4 m/s
  // per substep, while the constraint correction alone is small and exact when nothing corrects it.
  // p_predicted is step 1's x + dt_s v again, to the bit (neither changed since): computed, not stored.
  // Over the coordinates as one array: vertex by vertex, the divisions ran one at a time.
  t0 = Clock::now();
  parallel_chunks(0, s.size(), kVertexGrain, [&](const ChunkRange& range) {
    auto x = coordinates(s.x, range), v = coordinates(s.v, range), p = coordinates(s.p, range);
    v += (p - (x + h * v)) / h;
    x = p;
  });
  stats_.predict_s += seconds_since(t0);

  // 4. Collision handling: deepest points of faces, edges and vertices, then the velocity response,
  // against the solids where they are at the end of the substep.
  t0 = Clock::now();
  vertex_margin_ = stable ? speculative_margin(s) : 0.0f;
  std::swap(previous_clearance_, contacts_.clearance);  // the search overwrites the older one
  std::swap(previous_starts_, contacts_.starts);  // the search starts from those and overwrites the older ones
  search_contacts(s);
  stats_.search_s = seconds_since(t0);

  t0 = Clock::now();
  gather_corrections(topology_, contacts_, solids_, corrections_);
  stats_.corrected_vertices = apply_response(settings_.method, h, corrections_, s.v);
  stats_.response_s = seconds_since(t0);
}

void Stepper::search_contacts(const ClothState& s) {
  ContactSettings search = settings_.contact;
  search.vertex_margin = vertex_margin_;
  search.tip_depth = settings_.tip_depth_in_use();
  auto find = [&] {
    find_contacts(topology_, s.x, s.inv_mass, solids_, search, contacts_, stats_.search, &previous_starts_);
  };
  // A small cloth's substep runs on this thread alone (substep()), but where the last search
  // descended on many elements (a microsecond or so each), the next is shared by every thread
  // allowed: the bunny's at N = 32 is most of its frame. Under that, waking the other thread
  // costs more than it takes over (the table's box, a few hundred elements near its edges).
  if (runs_alone() && stats_.search.descended >= kSharedDescents && caller_threads_ > 1)
    shared_.run(find);
  else
    find();
}

void Stepper::resume(const ClothState& state, const StepperCarry& carry) {
  time_ = carry.time;
  vertex_margin_ = carry.vertex_margin;
  previous_clearance_ = carry.previous_clearance;
  previous_starts_ = carry.descent_starts;
  place_solids();
  search_contacts(state);
}

void Stepper::frame(ClothState& state) {
  for (int k = 0; k < settings_.substeps; ++k) substep(state);
}

}  // namespace drape
