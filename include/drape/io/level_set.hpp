#pragma once
// Mesh solids: triangle meshes read with Assimp (OBJ, PLY, STL, ...), checked for holes, and turned
// into the core's LevelSet with OpenVDB (tools::meshToSignedDistanceField), or read from a .vdb
// file. Built level sets are cached on disk as .vdb files keyed by what they were built from.
// OpenVDB and Assimp stay inside src/io: neither appears in this header.
#include <drape/cloth.hpp>
#include <drape/level_set.hpp>
#include <drape/io/mesh_io.hpp>

#include <filesystem>
#include <optional>
#include <string>

namespace drape::io {

/// A solid's triangle mesh, vertices with equal positions merged (so edges are shared).
struct SolidMesh {
  std::vector<Vec3> positions;
  std::vector<Triangle> triangles;
};

/// Reads a mesh in any format Assimp knows (by content and extension), all its parts merged and
/// triangulated. Throws MeshError (one line naming the file) when it cannot, or has no faces or
/// non-finite coordinates. Triangles that welding makes degenerate are dropped.
SolidMesh read_solid_mesh(const std::filesystem::path& file);

/// Edges of only one triangle, and the holes (connected boundary loops) they form.
struct OpenEdges {
  std::size_t edges = 0;
  std::size_t holes = 0;
};
OpenEdges open_edges(const SolidMesh& mesh);

/// Caps every hole with a fan of triangles around the centroid of its boundary, oriented as the
/// triangles around it, so a scan with small holes becomes closed. Returns the holes capped.
std::size_t fill_holes(SolidMesh& mesh);

enum class SignMode {
  Signed,    ///< a closed surface: negative inside, distances filled through the whole interior
  Unsigned,  ///< a thin shell: phi = distance to the surface - thickness / 2
};

/// A mesh whose inside is undefined (open edges) where a closed one is needed.
class OpenMeshError : public MeshError {
 public:
  using MeshError::MeshError;
};

/// Makes `mesh` ready for its sign mode: an open mesh is refused (OpenMeshError, naming the file
/// and its open edges) when signed, unless `fill` caps its holes; an unsigned shell may be open.
/// Returns a line saying what it found and did ("6144 triangles, closed").
std::string check_closed(SolidMesh& mesh, const std::filesystem::path& file, SignMode sign, bool fill);

/// Axis-aligned bounds of the vertices.
struct Bounds {
  Vec3 lower, upper;
  Vec3 size() const { return upper - lower; }
  Vec3 center() const { return 0.5f * (lower + upper); }
};
Bounds bounds_of(std::span<const Vec3> points);


struct LevelSetSpec {
  float voxel = 0.0f;            ///< voxel size in the mesh's units, > 0
  float band_voxels = 8.0f;      ///< exterior narrow band half width, in voxels (>= 2)
  SignMode sign = SignMode::Signed;
  float thickness = 0.0f;        ///< Unsigned only: the shell's full thickness (> 0)
};

/// A level set with what it took to make.
struct LevelSetResult {
  LevelSet level_set;
  std::size_t active_voxels = 0;  ///< OpenVDB's active voxels (the distances computed)
  std::size_t vdb_bytes = 0;      ///< OpenVDB's memory for the grid
  std::size_t sampler_bytes = 0;  ///< the core sampler's memory (drape::LevelSetGrid)
  double build_seconds = 0.0;     ///< building (or reading) it and converting it for the core
  bool from_cache = false;
  std::filesystem::path cache_file;  ///< where it was found or stored; empty without a cache
};

/// Builds the level set of `mesh` (in its own coordinates). Signed needs a closed mesh: check it
/// with open_edges first. Writes the OpenVDB grid to `vdb_out` when that is not empty.
LevelSetResult build_level_set(const SolidMesh& mesh, const LevelSetSpec& spec,
                               const std::filesystem::path& vdb_out = {});

/// Reads the first float grid of a .vdb file (as `drape sdf` writes it: a uniform voxel scale,
/// no rotation or offset). Throws MeshError naming the file when it cannot.
LevelSetResult read_level_set(const std::filesystem::path& vdb_file);

/// The level set of `mesh` from `cache_dir` when one was built from the same triangles, positions
/// and spec before, otherwise built and stored there (atomically: concurrent runs are safe). An
/// empty cache_dir builds without caching; a cache that cannot be written is skipped.
LevelSetResult cached_level_set(const SolidMesh& mesh, const LevelSetSpec& spec,
                                const std::filesystem::path& cache_dir);

/// $DRAPE_CACHE_DIR when set (empty: no cache), else $XDG_CACHE_HOME/drape, else ~/.cache/drape.
std::filesystem::path default_cache_dir();

}  // namespace drape::io
