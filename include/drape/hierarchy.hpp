#pragma once
// Hierarchical position based dynamics (Mueller 2008, "Hierarchical Position Based Dynamics", VRIPHYS)
// for grid cloths: the coarse scales of the stretch solve.
//
// One Gauss-Seidel pass over the edges moves a correction about one edge per colour, so the support
// of a long hanging or wrapped sheet reaches its far vertices only over many substeps, and meanwhile
// the sheet stretches (a 64 x 64 curtain hanging from its top row: 22 %). The hierarchy solves the
// same inextensibility on coarser grids first. Level l keeps every 2^l-th row and column and the
// last ones (l = 1 .. L, the coarsest first); its particles are those fine vertices, with the masses
// of their fine shares, and its constraints only resist stretching:
//   - sides: |x_i - x_j| <= rest along the coarse rows and columns;
//   - shear: across both diagonals of each coarse cell, |diagonal| <= the hypotenuse of the cell's
//     sides, at their rest lengths or their current ones where those are longer (project_cells).
// Any two points of an inextensible sheet are at most their rest distance apart, so these never
// fight the fine constraints, and bending (which shortens them) is free. After level l is
// projected, the vertices of level l - 1 that it lacks move by the bilinear interpolation of their
// level-l parents' displacement (the prolongation), so the neighbourhood follows each coarse
// correction; the last level's children are all the other fine vertices.
//
// Only grids (ClothTopology::grid_columns x grid_rows, triangulated and flat at rest as make_grid
// builds them) have the hierarchy: for a general mesh build_hierarchy returns no levels and the
// plain solver runs.
//
// Masses are compared with the state's at every solve and weighed again where they changed (a
// viewer's grab pins a vertex live; `stable`'s support, support_inverse_masses in
// contact_projection.hpp, changes them at every substep): a coarse particle weighs its own mass plus
// its children's weighted masses, and is pinned where it or a child is; pinned vertices never move. Built once, with every scratch array, so a solve allocates
// nothing. A hierarchy whose finest level has fewer than 2,800 particles (a grid under about 105 x
// 105) is solved on the calling thread, level by level, each colour in turn: its loops are too short
// to share. A larger one is cut into strips of rows and the seams between them (plan() in
// hierarchy.cpp): the strips' constraints share no particle, so two threads solve the strips side
// by side and then the seams, a phase each per pass; the same plan on any thread count, so the same
// result.
#include <drape/cloth.hpp>
#include <drape/parallel.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace drape {

struct HierarchyLevel {
  int stride = 2;               ///< 2^l: the level keeps the rows and columns that are its multiples, and the last
  std::vector<Index> vertices;  ///< its particles (fine vertex indices), row by row
  ConstraintGroup sides;        ///< unilateral, between fine vertex indices, coloured
  /// The coarse cells: corners (r, c), (r, c + w), (r + h, c + w), (r + h, c) and rest sides along
  /// the rows (a) and the columns (b). Cells of one colour share no corner.
  struct Cell {
    std::array<Index, 4> corners;
    float a, b;
    /// The squared diagonal bound at the rest sides, rounded as the projection rounds it: no
    /// diagonal shorter than this is projected, whatever the sides are now.
    float least_diagonal2;
  };
  std::vector<Cell> cells;
  std::vector<std::size_t> cell_offsets;  ///< colour c is [offsets[c], offsets[c+1])
  /// Prolongation to the next finer level: its vertices that this level lacks, each with up to four
  /// parents of this level and their weights (unused slots have weight 0).
  struct Child {
    Index vertex;
    std::array<Index, 4> parents;
    std::array<float, 4> weights;
  };
  std::vector<Child> children;
  /// For the masses: each particle's children (their fine vertex indices) and weights, compressed
  /// rows over `vertices`.
  std::vector<std::size_t> child_offsets;
  std::vector<std::pair<Index, float>> child_entries;
};

struct Hierarchy {
  std::vector<HierarchyLevel> levels;  ///< levels[0] has stride 2, the last is the coarsest
  bool empty() const { return levels.empty(); }
};

/// The coarse levels of a grid topology: at most `max_levels`, and only while the coarse grid keeps
/// at least `min_points` vertices in both directions. None for a cloth that is not such a grid.
Hierarchy build_hierarchy(const ClothTopology& topology, int max_levels, int min_points = 4);

/// A hierarchy with the scratch of its solve, allocated once.
class HierarchySolver {
 public:
  HierarchySolver() = default;
  HierarchySolver(const ClothTopology& topology, int max_levels, int iterations_per_level);

  /// The levels it solves: build_hierarchy's, each colour of a shared one ordered by its strips.
  const Hierarchy& hierarchy() const { return hierarchy_; }
  bool empty() const { return hierarchy_.empty(); }

  /// Projects the coarse levels on p, coarsest first, each `iterations_per_level` times, and carries
  /// every level's corrections down to the fine vertices. Nothing when empty.
  void solve(std::span<Vec3> p, std::span<const float> inv_mass);

  /// One loop of the solve over a range [begin, end) of one of its arrays: the particles whose
  /// start positions it records (starts()), or level `level`'s particles (their weights), sides,
  /// cells or children (their prolongation).
  struct Task {
    enum class Kind : std::uint8_t { Start, Weights, Sides, Cells, Prolong } kind;
    std::uint32_t level, begin, end;
  };
  /// The solve's plan (for its tests): phases, run one after another, of pieces that share no
  /// particle, each a run of tasks that one thread does in order.
  std::size_t phase_count() const { return phase_pieces_.empty() ? 0 : phase_pieces_.size() - 1; }
  std::vector<std::span<const Task>> pieces(std::size_t phase) const {
    std::vector<std::span<const Task>> out;
    for (std::uint32_t q = phase_pieces_[phase]; q != phase_pieces_[phase + 1]; ++q)
      out.push_back(std::span(tasks_).subspan(piece_tasks_[q], piece_tasks_[q + 1] - piece_tasks_[q]));
    return out;
  }
  std::span<const Index> starts() const { return starts_; }

 private:
  Hierarchy hierarchy_;
  int iterations_ = 1;
  std::vector<std::vector<float>> inv_mass_;  ///< per level, by particle (as its `vertices`)
  std::vector<float> mass_;                   ///< masses of the level being weighed, by fine vertex
  std::vector<float> weighed_;                ///< the fine inverse masses inv_mass_ was weighed from
  void weigh(std::span<const float> inv_mass);
  std::vector<float> w_;                      ///< inverse masses of the level being projected, by fine vertex
  std::vector<Vec3> start_;                   ///< p at the start of the solve, by fine vertex
  std::vector<Task> tasks_;
  std::vector<std::uint32_t> piece_tasks_;   ///< piece q is tasks_[piece_tasks_[q], piece_tasks_[q + 1])
  std::vector<std::uint32_t> phase_pieces_;  ///< phase k is pieces [phase_pieces_[k], phase_pieces_[k + 1])
  std::vector<Index> starts_;
  void plan(const ClothTopology& topology);
  void run(const Task& task, std::span<Vec3> p, std::span<const float> inv_mass);
  std::vector<PhaseCounters> counters_;
  PhaseShares shares_;
};

}  // namespace drape
