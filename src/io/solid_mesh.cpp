// Solid meshes: reading with Assimp, welding, open edges and hole capping.
#include <drape/io/level_set.hpp>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>
#include <unordered_map>

namespace drape::io {

namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& message) {
  throw MeshError(file.string() + ": " + message);
}

/// The bit patterns of a position, -0 folded onto +0: the welding key.
struct PositionKey {
  std::uint32_t x, y, z;
  bool operator==(const PositionKey&) const = default;
};
struct PositionHash {
  std::size_t operator()(const PositionKey& k) const {
    return (std::size_t{k.x} * 73856093u) ^ (std::size_t{k.y} * 19349663u) ^ (std::size_t{k.z} * 83492791u);
  }
};
PositionKey key_of(const Vec3& p) {
  return {std::bit_cast<std::uint32_t>(p.x() + 0.0f), std::bit_cast<std::uint32_t>(p.y() + 0.0f),
          std::bit_cast<std::uint32_t>(p.z() + 0.0f)};
}

/// A boundary half-edge a -> b: the triangle beside it runs a -> b, nothing runs b -> a.
struct HalfEdge {
  Index a, b;
};

std::vector<HalfEdge> boundary(const SolidMesh& mesh) {
  struct Entry {
    Index low, high;
    HalfEdge directed;
  };
  std::vector<Entry> entries;
  entries.reserve(mesh.triangles.size() * 3);
  for (const Triangle& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      const Index a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      entries.push_back({std::min(a, b), std::max(a, b), {a, b}});
    }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& p, const Entry& q) { return std::tie(p.low, p.high) < std::tie(q.low, q.high); });
  std::vector<HalfEdge> open;
  for (std::size_t i = 0; i < entries.size();) {
    std::size_t j = i;
    while (j < entries.size() && entries[j].low == entries[i].low && entries[j].high == entries[i].high) ++j;
    if (j - i == 1) open.push_back(entries[i].directed);
    i = j;
  }
  return open;
}

/// Union-find over vertices: the holes are the connected components of the boundary edges.
struct Components {
  std::vector<Index> parent;
  explicit Components(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), Index{0}); }
  Index find(Index v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  }
  void join(Index a, Index b) { parent[find(a)] = find(b); }
};

}  // namespace

SolidMesh read_solid_mesh(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    fail(file, std::filesystem::exists(file, ec) ? "not a regular file" : "no such file");
  Assimp::Importer importer;
  // Points and lines are no surface: drop them rather than fail on mixed files.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(file.string(), aiProcess_Triangulate | aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (!scene) fail(file, std::string("cannot read the mesh: ") + importer.GetErrorString());

  SolidMesh mesh;
  std::unordered_map<PositionKey, Index, PositionHash> welded;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& part = *scene->mMeshes[m];
    std::vector<Index> index(part.mNumVertices);
    for (unsigned v = 0; v < part.mNumVertices; ++v) {
      const Vec3 p(part.mVertices[v].x, part.mVertices[v].y, part.mVertices[v].z);
      if (!p.allFinite()) fail(file, "vertex " + std::to_string(v + 1) + " has a non-finite coordinate");
      const auto [it, added] = welded.try_emplace(key_of(p), static_cast<Index>(mesh.positions.size()));
      if (added) mesh.positions.push_back(p);
      index[v] = it->second;
    }
    for (unsigned f = 0; f < part.mNumFaces; ++f) {
      const aiFace& face = part.mFaces[f];
      if (face.mNumIndices != 3) continue;
      const Triangle t{index[face.mIndices[0]], index[face.mIndices[1]], index[face.mIndices[2]]};
      if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) mesh.triangles.push_back(t);
    }
  }
  if (mesh.triangles.empty()) fail(file, "no faces");
  return mesh;
}

OpenEdges open_edges(const SolidMesh& mesh) {
  const std::vector<HalfEdge> open = boundary(mesh);
  Components components(mesh.positions.size());
  for (const HalfEdge& e : open) components.join(e.a, e.b);
  std::vector<Index> roots;
  for (const HalfEdge& e : open) roots.push_back(components.find(e.a));
  std::sort(roots.begin(), roots.end());
  return {open.size(), static_cast<std::size_t>(std::unique(roots.begin(), roots.end()) - roots.begin())};
}

std::size_t fill_holes(SolidMesh& mesh) {
  const std::vector<HalfEdge> open = boundary(mesh);
  Components components(mesh.positions.size());
  for (const HalfEdge& e : open) components.join(e.a, e.b);
  // One centre vertex per hole, at the mean of its boundary vertices (each counted once).
  std::unordered_map<Index, Index> centre_of;  // component root -> centre vertex
  std::unordered_map<Index, std::pair<Vec3, int>> sums;
  std::vector<Index> seen;
  for (const HalfEdge& e : open) seen.push_back(e.a);
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  for (Index v : seen) {
    auto& [sum, count] = sums.try_emplace(components.find(v), Vec3::Zero(), 0).first->second;
    sum += mesh.positions[v];
    ++count;
  }
  for (const auto& [root, sum_count] : sums) {
    centre_of[root] = static_cast<Index>(mesh.positions.size());
    mesh.positions.push_back(sum_count.first / static_cast<float>(sum_count.second));
  }
  // The cap runs b -> a along each boundary half-edge a -> b, matching its neighbour's orientation.
  for (const HalfEdge& e : open) mesh.triangles.push_back({e.b, e.a, centre_of[components.find(e.a)]});
  return sums.size();
}

std::string check_closed(SolidMesh& mesh, const std::filesystem::path& file, SignMode sign, bool fill) {
  auto count_of = [](std::size_t n, const char* noun) { return std::to_string(n) + " " + noun + (n == 1 ? "" : "s"); };
  std::string note = count_of(mesh.triangles.size(), "triangle");
  const OpenEdges open = open_edges(mesh);
  if (open.edges == 0) return note + ", closed";
  const std::string found = count_of(open.edges, "open edge") + " around " + count_of(open.holes, "hole");
  if (sign == SignMode::Unsigned) return note + ", " + found + " (a thin shell needs no inside)";
  if (!fill) throw OpenMeshError(file.string() + " is not closed: " + found + ", so it has no inside");
  const std::size_t capped = fill_holes(mesh);
  if (const OpenEdges left = open_edges(mesh); left.edges > 0)
    throw OpenMeshError(file.string() + " stays open after capping " + count_of(capped, "hole") + ": " +
                        count_of(left.edges, "open edge") + " left at non-manifold edges");
  return note + ", " + found + ": capped " + count_of(capped, "hole");
}

Bounds bounds_of(std::span<const Vec3> points) {
  Bounds b{Vec3::Constant(std::numeric_limits<float>::max()), Vec3::Constant(std::numeric_limits<float>::lowest())};
  for (const Vec3& p : points) {
    b.lower = b.lower.cwiseMin(p);
    b.upper = b.upper.cwiseMax(p);
  }
  return b;
}

}  // namespace drape::io
