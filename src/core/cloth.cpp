#include <drape/cloth.hpp>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <stdexcept>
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

}  // namespace

ConstraintGroup colour_constraints(std::vector<DistanceConstraint> constraints, std::size_t vertex_count) {
  std::vector<std::vector<bool>> used(vertex_count);  // used[v][c]: colour c touches vertex v
  std::vector<std::size_t> colour_of(constraints.size());
  std::size_t colours = 0;
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    auto& ua = used[constraints[k].a];
    auto& ub = used[constraints[k].b];
    std::size_t c = 0;
    while ((c < ua.size() && ua[c]) || (c < ub.size() && ub[c])) ++c;
    for (auto* u : {&ua, &ub}) {
      if (u->size() <= c) u->resize(c + 1, false);
      (*u)[c] = true;
    }
    colour_of[k] = c;
    colours = std::max(colours, c + 1);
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
