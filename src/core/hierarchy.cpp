#include <drape/hierarchy.hpp>

#include <drape/parallel.hpp>

#include "lanes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <unordered_map>

namespace drape {
namespace {

std::uint64_t edge_key(Index a, Index b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

/// A level's coordinates on one axis of n vertices: the multiples of stride, and n - 1.
std::vector<int> axis(int n, int stride) {
  std::vector<int> at;
  for (int k = 0; k < n; k += stride) at.push_back(k);
  if (at.back() != n - 1) at.push_back(n - 1);
  return at;
}

/// Parents of coordinate k of the finer level on the coarse axis: itself, or the two coarse
/// coordinates around it with linear weights.
struct AxisParents {
  std::size_t count;
  std::array<int, 2> at;
  std::array<float, 2> weight;
};
AxisParents axis_parents(int k, const std::vector<int>& coarse) {
  const auto above = std::lower_bound(coarse.begin(), coarse.end(), k);
  if (*above == k) return {1, {k, k}, {1.0f, 0.0f}};
  const int hi = *above, lo = *(above - 1);
  const float t = static_cast<float>(k - lo) / static_cast<float>(hi - lo);
  return {2, {lo, hi}, {1.0f - t, t}};
}

/// The weighing's pieces (particles): a coarse level's are a few dozen, cheaper on this thread than
/// waking the others.
constexpr std::size_t kGrain = 256;
/// A hierarchy whose finest level has fewer particles is solved on the calling thread alone: its
/// loops are too short to share. Shared colour by colour, the particles moved between the cores'
/// caches from loop to loop; `stable`'s constraint phase on two threads took 1.28 times as long at
/// N = 64 (1,089 particles), 1.18 at N = 96 (2,401), and 0.94 at N = 112 (3,249) as solved alone
/// (2026-12-15). Shared by strips (plan()), N = 64 took 0.99-1.02 times as long: no gain either.
constexpr std::size_t kSharedParticles = 2800;

/// |p_a - p_b| <= rest, by inverse masses w_a and w_b, four pairs at once (lanes.hpp); nothing for a
/// pair that is closer, or that no mass moves. Each lane's operations are those of the scalar
/// projection, in its order: d = p_a - p_b, length = sqrt(d.d), correction
/// ((length - rest) / (length (w_a + w_b))) d, p_a -= w_a correction, p_b += w_b correction.
inline void project_unilateral(lanes::V3& pa, lanes::V3& pb, lanes::F4 wa, lanes::F4 wb, lanes::F4 rest) {
  using namespace lanes;
  const F4 sum = wa + wb;
  const V3 d = pa - pb;
  const F4 length2 = dot(d, d);
  const M4 apply = (sum != splat(0.0f)) & ~(length2 <= rest * rest);
  const F4 length = lanes::sqrt(length2);
  const V3 correction = ((length - rest) / (length * sum)) * d;
  pa = select(apply, pa - wa * correction, pa);
  pb = select(apply, pb + wb * correction, pb);
}

/// The `count` (1 to 4) side constraints from `first`, of one colour (no two share a particle),
/// projected at once. A short group repeats its last constraint in the spare lanes, which then
/// write the same values to the same particles.
void project_sides(const DistanceConstraint* first, std::size_t count, std::span<Vec3> p,
                   std::span<const float> inv_mass) {
  using namespace lanes;
  Index a[4], b[4];
  F4 rest;
  for (std::size_t l = 0; l < 4; ++l) {
    const DistanceConstraint& c = first[std::min(l, count - 1)];
    a[l] = c.a;
    b[l] = c.b;
    rest[l] = c.rest;
  }
  V3 pa = V3::gather(p.data(), a), pb = V3::gather(p.data(), b);
  const V3 d = pa - pb;
  // No side of the group stretched: on the sphere's landed sheet 44% of the groups (70-75% of the sides).
  if (all(dot(d, d) <= rest * rest)) return;
  project_unilateral(pa, pb, F4{inv_mass[a[0]], inv_mass[a[1]], inv_mass[a[2]], inv_mass[a[3]]},
                     F4{inv_mass[b[0]], inv_mass[b[1]], inv_mass[b[2]], inv_mass[b[3]]}, rest);
  for (int l = 0; l < 4; ++l) {
    p[a[l]] = pa.lane(l);
    p[b[l]] = pb.lane(l);
  }
}

/// The diagonal bound's square for sides a and b, in the projection's operations: the sides it
/// takes are never shorter than the rest ones and each operation is monotonic, so no diagonal
/// within this is projected (Cell::least_diagonal2).
float least_diagonal2(float a, float b) {
  const float diagonal = std::sqrt(a * a + b * b);
  return diagonal * diagonal;
}

/// Shear of a coarse cell: both diagonals at most the hypotenuse of its sides, taken at their rest
/// lengths or, where a pair of opposite sides is longer now, at their current mean length. Stretch
/// is the side constraints' work: a diagonal bounded by the rest sides alone would also shorten the
/// other sides to make up for a stretched one, and compress the fine sheet (which then buckles).
/// Four cells of one colour at once (lanes.hpp): a cell is bound by its seven square roots, which
/// take two instructions here where they took eight. A short group repeats a cell in its spare
/// lanes, which then write the same values to the same corners. Each lane's operations are those
/// of the scalar form, in its order: max(a, (|q1 - q0| + |q2 - q3|) / 2), max(b, (|q3 - q0| +
/// |q2 - q1|) / 2), diagonal = sqrt(a^2 + b^2), then project_unilateral(q0, q2) and (q1, q3).
void project_cells(const HierarchyLevel::Cell* const (&cells)[4], std::span<Vec3> p, std::span<const float> inv_mass) {
  using namespace lanes;
  Index q[4][4];  // q[corner][lane]
  for (int l = 0; l < 4; ++l)
    for (int k = 0; k < 4; ++k) q[k][l] = cells[l]->corners[static_cast<std::size_t>(k)];
  V3 corner[4];
  for (int k = 0; k < 4; ++k) corner[k] = V3::gather(p.data(), q[k]);
  // No cell of the group sheared past its rest diagonal: nothing moves (the same as below). On the
  // sphere's landed sheet 12-18% of the groups (40-55% of the cells).
  const F4 least = {cells[0]->least_diagonal2, cells[1]->least_diagonal2, cells[2]->least_diagonal2,
                    cells[3]->least_diagonal2};
  const V3 d02 = corner[0] - corner[2], d13 = corner[1] - corner[3];
  if (all((dot(d02, d02) <= least) & (dot(d13, d13) <= least))) return;
  F4 w[4];
  for (int k = 0; k < 4; ++k) w[k] = F4{inv_mass[q[k][0]], inv_mass[q[k][1]], inv_mass[q[k][2]], inv_mass[q[k][3]]};
  auto norm = [](const V3& d) { return lanes::sqrt(dot(d, d)); };
  auto at_least = [](F4 rest, F4 now) { return select(rest < now, now, rest); };  // std::max(rest, now)
  const F4 half = splat(0.5f);
  const F4 a = at_least(F4{cells[0]->a, cells[1]->a, cells[2]->a, cells[3]->a},
                        half * (norm(corner[1] - corner[0]) + norm(corner[2] - corner[3])));
  const F4 b = at_least(F4{cells[0]->b, cells[1]->b, cells[2]->b, cells[3]->b},
                        half * (norm(corner[3] - corner[0]) + norm(corner[2] - corner[1])));
  const F4 diagonal = lanes::sqrt(a * a + b * b);
  project_unilateral(corner[0], corner[2], w[0], w[2], diagonal);
  project_unilateral(corner[1], corner[3], w[1], w[3], diagonal);
  for (int k = 0; k < 4; ++k)
    for (int l = 0; l < 4; ++l) p[q[k][l]] = corner[k].lane(l);
}

}  // namespace

Hierarchy build_hierarchy(const ClothTopology& topology, int max_levels, int min_points) {
  const int nc = topology.grid_columns, nr = topology.grid_rows;
  if (max_levels <= 0 || nc <= 0 || nr <= 0 ||
      static_cast<std::size_t>(nc) * static_cast<std::size_t>(nr) != topology.vertex_count)
    return {};
  std::unordered_map<std::uint64_t, float> rest;
  rest.reserve(topology.edges.size());
  for (std::size_t e = 0; e < topology.edges.size(); ++e)
    rest.emplace(edge_key(topology.edges[e][0], topology.edges[e][1]), topology.edge_rest[e]);
  auto id = [nc](int r, int c) { return static_cast<Index>(r * nc + c); };

  // The rest length of a straight run of n fine edges from (r, c) in steps of (dr, dc). Rows,
  // columns and, from vertices of even r + c, both diagonals are runs of make_grid's edges; a
  // missing edge means another triangulation, which gets no hierarchy.
  bool grid = true;
  auto run = [&](int r, int c, int dr, int dc, int n) {
    float length = 0.0f;
    for (int t = 0; t < n; ++t) {
      const auto it = rest.find(edge_key(id(r + t * dr, c + t * dc), id(r + (t + 1) * dr, c + (t + 1) * dc)));
      if (it == rest.end()) {
        grid = false;
        return 0.0f;
      }
      length += it->second;
    }
    return length;
  };

  Hierarchy h;
  for (int level = 1; level <= max_levels; ++level) {
    const int stride = 1 << level;
    const std::vector<int> rows = axis(nr, stride), cols = axis(nc, stride);
    if (static_cast<int>(rows.size()) < min_points || static_cast<int>(cols.size()) < min_points) break;
    const std::vector<int> finer_rows = axis(nr, stride / 2), finer_cols = axis(nc, stride / 2);
    HierarchyLevel L;
    L.stride = stride;
    for (int r : rows)
      for (int c : cols) L.vertices.push_back(id(r, c));

    // Unilateral constraints along the coarse rows and columns; the cells for the shear. A cell is a
    // rectangle of the flat rest sheet: where it is square, its diagonals are straight runs of fine
    // edges as long as the hypotenuse of its sides, which checks that the rest sheet is that grid.
    std::vector<DistanceConstraint> sides;
    std::array<std::vector<HierarchyLevel::Cell>, 4> cells;  // by the parity of the cell's row and column
    for (std::size_t i = 0; i < rows.size(); ++i) {
      for (std::size_t j = 0; j < cols.size(); ++j) {
        const int r = rows[i], c = cols[j];
        const bool right = j + 1 < cols.size(), down = i + 1 < rows.size();
        const int w = right ? cols[j + 1] - c : 0, d = down ? rows[i + 1] - r : 0;
        const float a = right ? run(r, c, 0, 1, w) : 0.0f, b = down ? run(r, c, 1, 0, d) : 0.0f;
        if (right) sides.push_back({id(r, c), id(r, c + w), a});
        if (down) sides.push_back({id(r, c), id(r + d, c), b});
        if (!right || !down) continue;
        if (w == stride && d == stride) {
          const float diagonal = std::sqrt(a * a + b * b);
          const float main = run(r, c, 1, 1, w), anti = run(r, c + w, 1, -1, w);
          if (std::abs(main - diagonal) > 1e-4f * diagonal || std::abs(anti - diagonal) > 1e-4f * diagonal) grid = false;
        }
        cells[2 * (i % 2) + j % 2].push_back(
            {{id(r, c), id(r, c + w), id(r + d, c + w), id(r + d, c)}, a, b, least_diagonal2(a, b)});
      }
    }
    if (!grid) return {};
    L.sides = colour_constraints(std::move(sides), topology.vertex_count);
    L.cell_offsets.assign(1, 0);
    for (const auto& colour : cells) {
      L.cells.insert(L.cells.end(), colour.begin(), colour.end());
      L.cell_offsets.push_back(L.cells.size());
    }

    // The finer level's vertices this one lacks, with their bilinear parents.
    std::unordered_map<Index, std::size_t> particle;  // fine index -> position in L.vertices
    for (std::size_t k = 0; k < L.vertices.size(); ++k) particle.emplace(L.vertices[k], k);
    std::vector<std::vector<std::pair<Index, float>>> shares(L.vertices.size());
    for (int r : finer_rows) {
      for (int c : finer_cols) {
        const AxisParents pr = axis_parents(r, rows), pc = axis_parents(c, cols);
        if (pr.count == 1 && pc.count == 1) continue;  // a particle of this level
        HierarchyLevel::Child child{id(r, c), {}, {}};
        std::size_t n = 0;
        for (std::size_t i = 0; i < pr.count; ++i)
          for (std::size_t j = 0; j < pc.count; ++j, ++n) {
            child.parents[n] = id(pr.at[i], pc.at[j]);
            child.weights[n] = pr.weight[i] * pc.weight[j];
          }
        for (; n < 4; ++n) {
          child.parents[n] = child.vertex;
          child.weights[n] = 0.0f;
        }
        for (std::size_t k = 0; k < 4; ++k)
          if (child.weights[k] > 0.0f)
            shares[particle.at(child.parents[k])].push_back({child.vertex, child.weights[k]});
        L.children.push_back(child);
      }
    }
    L.child_offsets.assign(1, 0);
    for (const auto& row : shares) {
      L.child_entries.insert(L.child_entries.end(), row.begin(), row.end());
      L.child_offsets.push_back(L.child_entries.size());
    }
    h.levels.push_back(std::move(L));
  }
  return h;
}

HierarchySolver::HierarchySolver(const ClothTopology& topology, int max_levels, int iterations_per_level)
    : hierarchy_(build_hierarchy(topology, max_levels)), iterations_(iterations_per_level) {
  if (hierarchy_.empty()) return;
  for (const HierarchyLevel& L : hierarchy_.levels) inv_mass_.emplace_back(L.vertices.size(), 0.0f);
  mass_.assign(topology.vertex_count, 0.0f);
  w_.assign(topology.vertex_count, 0.0f);
  start_.assign(topology.vertex_count, Vec3::Zero());
  plan(topology);
}

void HierarchySolver::plan(const ClothTopology& topology) {
  // The sheet's rows fall into strips between seam rows `spacing` apart (a power of two): strip s
  // owns the rows after seam s - 1 up to and including seam s, the last strip those after the last
  // seam. A level of stride at most spacing / 4 has every seam among its rows, and its constraints,
  // at most a stride high, touch at most one seam each. Those that touch none lie inside one strip
  // and share no particle with another strip's; those of one seam reach a stride either side of it
  // at most, and share none with another seam's. So a pass over such a level is two phases: the
  // strips side by side, each its constraints colour by colour, then the seams. A strip also
  // records the start positions, sets the weights and carries the coarser level's corrections
  // down for the particles of its rows, before any constraint of the level touches them. The
  // coarser levels, a few hundred particles, run as one piece. At N = 128 that is 10 phases where
  // one per colour took 111, and each thread keeps its own rows from one level to the next.
  using Kind = Task::Kind;
  const auto& levels = hierarchy_.levels;
  const int columns = topology.grid_columns, rows = topology.grid_rows;
  // Some eight strips, so that two threads share them evenly whatever their cores' speeds; none
  // where the calling thread solves alone (kSharedParticles): every level is then one piece.
  const bool shared = levels.front().vertices.size() >= kSharedParticles;
  int spacing = 4;
  while (12 * spacing <= rows) spacing *= 2;
  const int seams = shared ? (rows - 2) / spacing : 0, strips = seams + 1;
  std::size_t whole = 0;  // the finest level that runs as one piece; the finer ones run by strips
  while (shared && whole < levels.size() && 4 * levels[whole].stride <= spacing) ++whole;

  auto row_of = [&](Index v) { return static_cast<int>(v) / columns; };
  auto strip_of = [&](int row) { return std::min(row == 0 ? 0 : (row - 1) / spacing, strips - 1); };
  // The group of a constraint over rows low .. high: strip s as s, seam k (row (k + 1) spacing) as
  // strips + k.
  auto group_of = [&](int low, int high) {
    const int seam = high / spacing;
    return seam >= 1 && seam <= seams && seam * spacing >= low ? strips + seam - 1 : strip_of(low);
  };
  auto side_group = [&](const DistanceConstraint& c) {
    return group_of(std::min(row_of(c.a), row_of(c.b)), std::max(row_of(c.a), row_of(c.b)));
  };
  auto cell_group = [&](const HierarchyLevel::Cell& c) { return group_of(row_of(c.corners[0]), row_of(c.corners[2])); };
  // Each colour of the levels by strips ordered by group (in its order within a group), so that a
  // group's share of a colour is one range. The solve takes the sides one by one, not in quads.
  for (std::size_t l = 0; l < whole; ++l) {
    HierarchyLevel& L = hierarchy_.levels[l];
    auto by_group = [](auto first, std::size_t begin, std::size_t end, auto&& group) {
      std::stable_sort(first + static_cast<std::ptrdiff_t>(begin), first + static_cast<std::ptrdiff_t>(end),
                       [&](const auto& x, const auto& y) { return group(x) < group(y); });
    };
    for (std::size_t c = 0; c < L.sides.colour_count(); ++c)
      by_group(L.sides.constraints.begin(), L.sides.colour_offsets[c], L.sides.colour_offsets[c + 1], side_group);
    for (std::size_t c = 0; c + 1 < L.cell_offsets.size(); ++c)
      by_group(L.cells.begin(), L.cell_offsets[c], L.cell_offsets[c + 1], cell_group);
    L.sides.quads.clear();
    L.sides.quad_offsets.clear();
    L.sides.rests.clear();
  }

  piece_tasks_.assign(1, 0);
  phase_pieces_.assign(1, 0);
  auto add = [&](Kind kind, std::size_t level, std::size_t begin, std::size_t end) {
    if (begin != end)
      tasks_.push_back({kind, static_cast<std::uint32_t>(level), static_cast<std::uint32_t>(begin),
                        static_cast<std::uint32_t>(end)});
  };
  auto end_piece = [&] {
    if (tasks_.size() != piece_tasks_.back()) piece_tasks_.push_back(static_cast<std::uint32_t>(tasks_.size()));
  };
  auto end_phase = [&] {
    if (piece_tasks_.size() - 1 != phase_pieces_.back())
      phase_pieces_.push_back(static_cast<std::uint32_t>(piece_tasks_.size() - 1));
  };
  // The indices of the entries [begin, end) from `first`, ordered by key(entry), whose key is `value`.
  auto with_key = [](auto first, std::size_t begin, std::size_t end, auto&& key, int value) {
    const auto from = first + static_cast<std::ptrdiff_t>(begin), to = first + static_cast<std::ptrdiff_t>(end);
    const auto low = std::partition_point(from, to, [&](const auto& x) { return key(x) < value; });
    const auto high = std::partition_point(low, to, [&](const auto& x) { return key(x) == value; });
    return std::pair(static_cast<std::size_t>(low - first), static_cast<std::size_t>(high - first));
  };
  // The range of a level's particles or children (row by row) in the rows of strip s.
  auto in_strip = [&](const auto& entries, auto&& vertex_of, int s) {
    return with_key(entries.begin(), 0, entries.size(), [&](const auto& x) { return strip_of(row_of(vertex_of(x))); }, s);
  };
  auto particles_of = [&](std::size_t l, int s) { return in_strip(levels[l].vertices, [](Index v) { return v; }, s); };
  auto children_of = [&](std::size_t l, int s) {
    return in_strip(levels[l].children, [](const HierarchyLevel::Child& c) { return c.vertex; }, s);
  };
  // A pass over level l's constraints of one group (every one on the coarser levels), colour by colour.
  auto pass = [&](std::size_t l, int group) {
    const HierarchyLevel& L = levels[l];
    auto share = [&](const auto& entries, std::size_t begin, std::size_t end, auto&& group_of_entry) {
      return l >= whole ? std::pair(begin, end) : with_key(entries.begin(), begin, end, group_of_entry, group);
    };
    for (std::size_t c = 0; c < L.sides.colour_count(); ++c) {
      const auto [b, e] = share(L.sides.constraints, L.sides.colour_offsets[c], L.sides.colour_offsets[c + 1], side_group);
      add(Kind::Sides, l, b, e);
    }
    for (std::size_t c = 0; c + 1 < L.cell_offsets.size(); ++c) {
      const auto [b, e] = share(L.cells, L.cell_offsets[c], L.cell_offsets[c + 1], cell_group);
      add(Kind::Cells, l, b, e);
    }
  };

  // The coarser levels, coarsest first, as one piece: their particles' start positions, then per
  // level its weights, its passes and the prolongation to the next (alone, to the fine vertices).
  if (whole < levels.size()) {
    add(Kind::Start, 0, 0, levels[whole].vertices.size());
    starts_ = levels[whole].vertices;
    for (std::size_t l = levels.size(); l-- > whole;) {
      add(Kind::Weights, l, 0, levels[l].vertices.size());
      for (int it = 0; it < iterations_; ++it) pass(l, 0);
      if (l > whole || whole == 0) add(Kind::Prolong, l, 0, levels[l].children.size());
    }
    end_piece();
    end_phase();
  }
  // The finer levels by strips, then by seams, each pass; the first of them starts the particles
  // the coarser levels lack.
  const std::span<const Index> started =
      whole < levels.size() ? std::span<const Index>(levels[whole].vertices) : std::span<const Index>();
  for (std::size_t l = whole; l-- > 0;) {
    for (int it = 0; it < iterations_; ++it) {
      for (int s = 0; s < strips; ++s) {
        if (it == 0) {
          if (l + 1 == whole) {
            const auto [b, e] = particles_of(0, s);
            const std::size_t first = starts_.size();
            const auto& all = levels[0].vertices;
            std::copy_if(all.begin() + static_cast<std::ptrdiff_t>(b), all.begin() + static_cast<std::ptrdiff_t>(e),
                         std::back_inserter(starts_),
                         [&](Index v) { return !std::binary_search(started.begin(), started.end(), v); });
            add(Kind::Start, 0, first, starts_.size());
          }
          if (l + 1 < levels.size()) {
            const auto [b, e] = children_of(l + 1, s);
            add(Kind::Prolong, l + 1, b, e);
          }
          const auto [b, e] = particles_of(l, s);
          add(Kind::Weights, l, b, e);
        }
        pass(l, s);
        end_piece();
      }
      end_phase();
      for (int k = 0; k < seams; ++k) {
        pass(l, strips + k);
        end_piece();
      }
      end_phase();
    }
  }
  // The fine vertices the levels lack take the finest level's corrections, strip by strip.
  for (int s = 0; whole > 0 && s < strips; ++s) {
    const auto [b, e] = children_of(0, s);
    add(Kind::Prolong, 0, b, e);
    end_piece();
  }
  end_phase();
  counters_ = std::vector<PhaseCounters>(phase_count());
}

void HierarchySolver::weigh(std::span<const float> inv_mass) {
  // 1 / 0 is infinite: a pinned vertex weighs infinitely much, and 1 / infinity = 0 pins the coarse
  // particle it is a share of, so neither loop needs a branch for it (under `stable`'s support the
  // masses change at every solve).
  parallel_chunks<Split::Even>(0, inv_mass.size(), kGrain, [&](const ChunkRange& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) mass_[i] = 1.0f / inv_mass[i];
  });
  for (std::size_t l = 0; l < hierarchy_.levels.size(); ++l) {
    const HierarchyLevel& L = hierarchy_.levels[l];
    parallel_each<Split::Even>(0, L.vertices.size(), kGrain, [&](std::size_t k) {
      const Index j = L.vertices[k];
      float m = mass_[j];
      for (std::size_t e = L.child_offsets[k]; e != L.child_offsets[k + 1]; ++e)
        m += L.child_entries[e].second * mass_[L.child_entries[e].first];
      mass_[j] = m;
      inv_mass_[l][k] = 1.0f / m;
    });
  }
  weighed_.assign(inv_mass.begin(), inv_mass.end());
}

void HierarchySolver::solve(std::span<Vec3> p, std::span<const float> inv_mass) {
  if (hierarchy_.empty()) return;
  const auto& levels = hierarchy_.levels;

  // Masses, finest first: a particle's own mass plus its children's shares (infinite where pinned).
  // mass_ holds the finer level's masses; level l writes only its particles and reads only their
  // children, which it lacks, so the update is in place. Weighed again only when the masses
  // changed since the last solve (a viewer's grab pins a vertex live): the comparison costs a
  // tenth of the weighing.
  if (!std::equal(inv_mass.begin(), inv_mass.end(), weighed_.begin(), weighed_.end())) weigh(inv_mass);

  auto range_of = [&](std::size_t k) { return ChunkRange(phase_pieces_[k], phase_pieces_[k + 1], 1); };
  auto run_pieces = [&](std::size_t, const ChunkRange& pieces) {
    for (std::size_t q = pieces.begin(); q != pieces.end(); ++q)
      for (std::uint32_t t = piece_tasks_[q]; t != piece_tasks_[q + 1]; ++t) run(tasks_[t], p, inv_mass);
  };
  if (levels.front().vertices.size() < kSharedParticles) return serial_phases(counters_.size(), range_of, run_pieces);
  parallel_phases(std::span(counters_), shares_, 1, range_of, run_pieces);
}

void HierarchySolver::run(const Task& task, std::span<Vec3> p, std::span<const float> inv_mass) {
  const HierarchyLevel& L = hierarchy_.levels[task.level];
  const std::span<const float> w = w_;
  const std::size_t begin = task.begin, end = task.end;
  switch (task.kind) {
    case Task::Kind::Start:
      for (std::size_t j = begin; j != end; ++j) start_[starts_[j]] = p[starts_[j]];
      break;
    case Task::Kind::Weights:
      for (std::size_t j = begin; j != end; ++j) w_[L.vertices[j]] = inv_mass_[task.level][j];
      break;
    case Task::Kind::Sides:
      for (std::size_t j = begin; j < end; j += 4)
        project_sides(&L.sides.constraints[j], std::min<std::size_t>(4, end - j), p, w);
      break;
    case Task::Kind::Cells:
      for (std::size_t j = begin; j < end; j += 4) {
        auto cell = [&](std::size_t q) { return &L.cells[std::min(j + q, end - 1)]; };
        project_cells({cell(0), cell(1), cell(2), cell(3)}, p, w);
      }
      break;
    case Task::Kind::Prolong:
      // The children have not moved since the solve began: they take their parents' displacement.
      for (std::size_t j = begin; j != end; ++j) {
        const HierarchyLevel::Child& child = L.children[j];
        if (inv_mass[child.vertex] == 0.0f) continue;
        Vec3 d = Vec3::Zero();
        for (std::size_t q = 0; q < 4; ++q)
          if (child.weights[q] > 0.0f) d += child.weights[q] * (p[child.parents[q]] - start_[child.parents[q]]);
        p[child.vertex] += d;
      }
      break;
  }
}

}  // namespace drape
