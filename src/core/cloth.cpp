#include <drape/cloth.hpp>

#include <algorithm>
#include <cstdint>
#include <map>
#include <numeric>
#include <span>
#include <stdexcept>
#include <tuple>
#include <unordered_map>

namespace drape {

ClothMesh make_grid(const GridSpec& spec) {
  ClothMesh mesh;
  const int nc = spec.columns, nr = spec.rows;
  mesh.grid_columns = nc;
  mesh.grid_rows = nr;
  mesh.positions.reserve(static_cast<std::size_t>(nc) * nr);
  for (int r = 0; r < nr; ++r) {
    for (int c = 0; c < nc; ++c) {
      const Vec3 local((static_cast<float>(c) / static_cast<float>(nc - 1) - 0.5f) * spec.size.x(), 0.0f,
                       (static_cast<float>(r) / static_cast<float>(nr - 1) - 0.5f) * spec.size.y());
      mesh.positions.push_back(spec.center + spec.rotation * local);
    }
  }
  auto id = [nc](int r, int c) { return static_cast<Index>(r * nc + c); };
  mesh.triangles.reserve(2 * static_cast<std::size_t>(nc - 1) * (nr - 1));
  for (int r = 0; r + 1 < nr; ++r) {
    for (int c = 0; c + 1 < nc; ++c) {
      const Index a = id(r, c), b = id(r, c + 1), cc = id(r + 1, c), d = id(r + 1, c + 1);
      // Winding gives the local +y normal; the diagonal alternates like a checkerboard.
      if ((r + c) % 2 == 0) {
        mesh.triangles.push_back({a, cc, d});
        mesh.triangles.push_back({a, d, b});
      } else {
        mesh.triangles.push_back({a, cc, b});
        mesh.triangles.push_back({b, cc, d});
      }
    }
  }
  return mesh;
}

namespace {

std::uint64_t edge_key(Index a, Index b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

/// A constraint's lower and higher end, and the step between them.
Index low(const DistanceConstraint& c) { return std::min(c.a, c.b); }
Index high(const DistanceConstraint& c) { return std::max(c.a, c.b); }
Index step(const DistanceConstraint& c) { return high(c) - low(c); }

/// Orders one colour's constraints for the four-lane pass and appends its quads to `quads`: the
/// constraints ordered by the step between their ends and then by their lower end, so those along
/// a grid row sit side by side; `offset` is the colour's first place in its group.
void arrange_for_lanes(std::span<DistanceConstraint> colour, std::size_t offset, std::size_t vertex_count,
                       std::vector<LaneQuad>& quads) {
  std::stable_sort(colour.begin(), colour.end(), [&](const DistanceConstraint& x, const DistanceConstraint& y) {
    return std::pair(step(x), low(x)) < std::pair(step(y), low(y));
  });
  std::vector<bool> touched(vertex_count, false);
  for (const DistanceConstraint& c : colour) touched[c.a] = touched[c.b] = true;
  // Whether the places of the block of 4 stride vertices from `begin` other than the lanes' (every
  // stride-th from begin and, in a paired block, those stride / 2 after them) are free: no
  // constraint of the colour touches them.
  auto others_free = [&](Index begin, Index stride, bool paired) {
    for (Index k = 0; k < 4 * stride; ++k)
      if (k % stride != 0 && !(paired && k % stride == stride / 2) && touched[begin + k]) return false;
    return true;
  };
  for (std::size_t i = 0; i + 4 <= colour.size();) {
    const Index first = low(colour[i]), second = high(colour[i]);
    const Index stride = low(colour[i + 1]) - first;  // wraps past 4 when lower
    bool steps = stride == 1 || stride == 2 || stride == 4;
    for (Index k = 1; k < 4 && steps; ++k)
      steps = low(colour[i + k]) == first + stride * k && high(colour[i + k]) == second + stride * k;
    bool fits = false, paired = false;
    if (steps && second + 4 * stride <= vertex_count) {
      paired = stride > 1 && second == first + stride / 2;
      fits = paired ? others_free(first, stride, true)
                    : second >= first + 4 * stride && others_free(first, stride, false) &&
                          others_free(second, stride, false);
    }
    if (fits) {
      quads.push_back({static_cast<Index>(offset + i), first, second, static_cast<std::uint8_t>(stride), paired});
      i += 4;
    } else {
      ++i;
    }
  }
}

/// The step classes of a set of constraints: constraints with the same step between their ends
/// (high - low), the same parity of floor(low / step), and the same occurrence of their pair of
/// ends (a pair given twice, as a checkerboard grid's bending gives a third of its pairs, is in two
/// classes). No two constraints of a class share a vertex: two of one step share one only when
/// their lower ends are a step apart, and then floor(low / step) differs by one. Ordered by
/// occurrence, parity, then step, so the Gauss-Seidel order alternates between the directions
/// (all of one direction first held the wrapped sphere less still: Stable.WrappedSheetComesToRest).
/// Empty when the constraints take more than kMaxClasses classes (a mesh that is no grid), where a
/// class colouring would take too many colours.
std::vector<std::vector<std::size_t>> step_classes(const std::vector<DistanceConstraint>& constraints) {
  constexpr std::size_t kMaxClasses = 32;
  std::map<std::tuple<Index, Index, unsigned>, std::vector<std::size_t>> classes;
  std::map<std::pair<Index, Index>, unsigned> seen;
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const DistanceConstraint& c = constraints[k];
    if (step(c) == 0) return {};
    classes[{seen[{low(c), high(c)}]++, (low(c) / step(c)) % 2, step(c)}].push_back(k);
    if (classes.size() > kMaxClasses) return {};
  }
  std::vector<std::vector<std::size_t>> out;
  for (auto& [key, members] : classes) out.push_back(std::move(members));
  return out;
}

}  // namespace

ConstraintGroup colour_constraints(std::vector<DistanceConstraint> constraints, std::size_t vertex_count) {
  std::vector<std::vector<bool>> used(vertex_count);  // used[v][c]: colour c touches vertex v
  std::vector<std::size_t> colour_of(constraints.size());
  std::size_t colours = 0;
  // The lowest colour that none of `vertices` has yet and `allowed` takes, which they then take.
  auto take_colour = [&](std::span<const Index> vertices, auto&& allowed) {
    std::size_t c = 0;
    for (;; ++c) {
      bool free = allowed(c);
      for (Index v : vertices) free = free && !(c < used[v].size() && used[v][c]);
      if (free) break;
    }
    for (Index v : vertices) {
      if (used[v].size() <= c) used[v].resize(c + 1, false);
      used[v][c] = true;
    }
    colours = std::max(colours, c + 1);
    return c;
  };
  const std::vector<std::vector<std::size_t>> classes = step_classes(constraints);
  if (!classes.empty()) {
    // A grid's constraints: whole classes take colours, a colour only classes of one step, so
    // its constraints step through the grid's rows as the four-lane pass wants.
    std::vector<Index> vertices, step_of;  // step_of[c]: the step of colour c's classes
    for (const std::vector<std::size_t>& members : classes) {
      const Index class_step = step(constraints[members.front()]);
      vertices.clear();
      for (std::size_t k : members) vertices.insert(vertices.end(), {constraints[k].a, constraints[k].b});
      const std::size_t c =
          take_colour(vertices, [&](std::size_t k) { return k >= step_of.size() || step_of[k] == class_step; });
      if (c == step_of.size()) step_of.push_back(class_step);
      for (std::size_t k : members) colour_of[k] = c;
    }
  } else {
    for (std::size_t k = 0; k < constraints.size(); ++k) {
      const Index ends[2] = {constraints[k].a, constraints[k].b};
      colour_of[k] = take_colour(ends, [](std::size_t) { return true; });
    }
  }
  std::vector<std::size_t> order(constraints.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return colour_of[i] < colour_of[j]; });

  ConstraintGroup group;
  group.constraints.reserve(constraints.size());
  group.colour_offsets.assign(colours + 1, 0);
  for (std::size_t k : order) {
    group.constraints.push_back(constraints[k]);
    ++group.colour_offsets[colour_of[k] + 1];
  }
  std::partial_sum(group.colour_offsets.begin(), group.colour_offsets.end(), group.colour_offsets.begin());
  group.quad_offsets.push_back(0);
  for (std::size_t c = 0; c < colours; ++c) {
    const std::span<DistanceConstraint> colour(group.constraints.data() + group.colour_offsets[c],
                                               group.colour_offsets[c + 1] - group.colour_offsets[c]);
    arrange_for_lanes(colour, group.colour_offsets[c], vertex_count, group.quads);
    group.quad_offsets.push_back(group.quads.size());
  }
  for (const DistanceConstraint& c : group.constraints) group.rests.push_back(c.rest);
  return group;
}

namespace {

template <std::size_t K>
VertexIncidence incidence(const std::vector<std::array<Index, K>>& elements, std::size_t vertex_count) {
  VertexIncidence inc;
  inc.offsets.assign(vertex_count + 1, 0);
  for (const auto& e : elements)
    for (Index v : e) ++inc.offsets[v + 1];
  std::partial_sum(inc.offsets.begin(), inc.offsets.end(), inc.offsets.begin());
  inc.entries.resize(inc.offsets.back());
  std::vector<std::size_t> fill(inc.offsets.begin(), inc.offsets.end() - 1);
  for (std::size_t e = 0; e < elements.size(); ++e)
    for (std::size_t k = 0; k < K; ++k)
      inc.entries[fill[elements[e][k]]++] = {static_cast<Index>(e), static_cast<Index>(k)};
  return inc;
}

}  // namespace

ClothTopology build_topology(const ClothMesh& mesh) {
  ClothTopology topo;
  topo.vertex_count = mesh.positions.size();
  topo.triangles = mesh.triangles;
  topo.grid_columns = mesh.grid_columns;
  topo.grid_rows = mesh.grid_rows;
  const auto& x = mesh.positions;

  struct EdgeUse {
    Index edge;
    Index opposite;  // vertex of the first triangle opposite this edge
    bool shared = false;
  };
  std::unordered_map<std::uint64_t, EdgeUse> edge_uses;
  edge_uses.reserve(mesh.triangles.size() * 2);
  std::vector<DistanceConstraint> stretch, bending;
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Triangle& t = mesh.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const Index a = t[k], b = t[(k + 1) % 3], opposite = t[(k + 2) % 3];
      auto [it, inserted] = edge_uses.try_emplace(edge_key(a, b), EdgeUse{static_cast<Index>(topo.edges.size()), opposite});
      if (inserted) {
        topo.edges.push_back({std::min(a, b), std::max(a, b)});
        topo.edge_rest.push_back((x[a] - x[b]).norm());
        topo.edge_faces.push_back({static_cast<Index>(f), ClothTopology::kNoFace});
        stretch.push_back({a, b, topo.edge_rest.back()});
      } else if (!it->second.shared) {
        it->second.shared = true;
        topo.edge_faces[it->second.edge][1] = static_cast<Index>(f);
        const Index o = it->second.opposite;
        bending.push_back({o, opposite, (x[o] - x[opposite]).norm()});
      }
    }
  }
  topo.stretch = colour_constraints(std::move(stretch), topo.vertex_count);
  topo.bending = colour_constraints(std::move(bending), topo.vertex_count);
  topo.vertex_faces = incidence(topo.triangles, topo.vertex_count);
  topo.vertex_edges = incidence(topo.edges, topo.vertex_count);

  if (!x.empty()) {
    Vec3 sum = Vec3::Zero();
    for (const Vec3& p : x) sum += p;
    topo.rest_center = sum / static_cast<float>(x.size());
    float best = std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < x.size(); ++i) {
      const float d = (x[i] - topo.rest_center).squaredNorm();
      if (d < best) {
        best = d;
        topo.center_vertex = static_cast<Index>(i);
      }
    }
  }
  return topo;
}

std::vector<float> lumped_masses(const ClothMesh& mesh, const MassSpec& spec) {
  std::vector<float> area(mesh.positions.size(), 0.0f);
  double total_area = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const auto& x = mesh.positions;
    const float a = 0.5f * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm();
    total_area += a;
    for (Index v : t) area[v] += a / 3.0f;
  }
  const double density = spec.kind == MassSpec::Kind::AreaDensity ? spec.value
                         : total_area > 0.0                        ? spec.value / total_area
                                                                   : 0.0;
  std::vector<float> mass(area.size());
  for (std::size_t i = 0; i < area.size(); ++i) mass[i] = static_cast<float>(density * area[i]);
  return mass;
}

ClothState make_state(const ClothMesh& mesh, const MassSpec& mass_spec, const std::vector<Index>& pinned) {
  ClothState s;
  const std::size_t n = mesh.positions.size();
  s.x = mesh.positions;
  s.p = mesh.positions;
  s.v.assign(n, Vec3::Zero());
  const std::vector<float> mass = lumped_masses(mesh, mass_spec);
  s.inv_mass.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.inv_mass[i] = mass[i] > 0.0f ? 1.0f / mass[i] : 0.0f;
  for (Index i : pinned) {
    if (i >= n) throw std::out_of_range("pinned vertex " + std::to_string(i) + " does not exist (the cloth has " +
                                        std::to_string(n) + " vertices)");
    s.inv_mass[i] = 0.0f;
  }
  return s;
}

std::vector<Index> grid_region(const ClothMesh& mesh, const std::string& region) {
  const int nc = mesh.grid_columns, nr = mesh.grid_rows;
  if (nc <= 0 || nr <= 0) throw std::invalid_argument("named pin regions need a grid cloth");
  auto id = [nc](int r, int c) { return static_cast<Index>(r * nc + c); };
  const std::array<Index, 4> corners{id(0, 0), id(0, nc - 1), id(nr - 1, 0), id(nr - 1, nc - 1)};
  if (region == "corners") return {corners.begin(), corners.end()};

  const auto colon = region.find(':');
  const std::string kind = region.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : region.substr(colon + 1);
  auto parse_index = [&](int count) {
    if (arg == "first") return 0;
    if (arg == "last") return count - 1;
    std::size_t used = 0;
    int k = -1;
    try {
      k = std::stoi(arg, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != arg.size() || arg.empty() || k < 0 || k >= count)
      throw std::invalid_argument("'" + region + "': index must be 0.." + std::to_string(count - 1) +
                                  ", 'first' or 'last'");
    return k;
  };
  std::vector<Index> out;
  if (kind == "corner") {
    out.push_back(corners[static_cast<std::size_t>(parse_index(4))]);
  } else if (kind == "row") {
    const int r = parse_index(nr);
    for (int c = 0; c < nc; ++c) out.push_back(id(r, c));
  } else if (kind == "column") {
    const int c = parse_index(nc);
    for (int r = 0; r < nr; ++r) out.push_back(id(r, c));
  } else {
    throw std::invalid_argument("unknown pin region '" + region +
                                "' (expected corners, corner:K, row:K or column:K)");
  }
  return out;
}

}  // namespace drape
