// Level sets of mesh solids with OpenVDB: building, .vdb files, the cache, and the conversion to
// the core's brick sampler (drape::LevelSetGrid).
#include <drape/io/level_set.hpp>

#include <drape/io/mesh_io.hpp>

#include <openvdb/openvdb.h>
#include <openvdb/tools/ChangeBackground.h>
#include <openvdb/tools/MeshToVolume.h>

#include <chrono>
#include <cstdlib>
#include <limits>
#include <mutex>

namespace drape::io {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

/// The core's sampler from an OpenVDB grid: one brick per leaf node, plus constant bricks for the
/// interior tiles (grids from elsewhere may keep their interior as tiles; drape's have none).
std::shared_ptr<const LevelSetGrid> to_sampler(const openvdb::FloatGrid& grid) {
  using Brick = LevelSetGrid::Brick;
  constexpr int n = LevelSetGrid::kSide;
  const openvdb::FloatGrid::ConstAccessor accessor = grid.getConstAccessor();  // this call's own
  std::vector<Brick> bricks;
  auto add = [&](const openvdb::Coord& origin) {
    Brick& b = bricks.emplace_back();
    b.origin = LevelSetGrid::Coord(origin.x(), origin.y(), origin.z());
    std::size_t k = 0;
    for (int z = 0; z < n; ++z)
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) b.samples[k++] = accessor.getValue(origin.offsetBy(x, y, z));
  };
  const auto& tree = grid.tree();
  for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) add(leaf->origin());
  auto tile = tree.cbeginValueAll();
  tile.setMaxDepth(tile.getLeafDepth() - 1);  // tiles only, not the voxels of the leaves
  constexpr int cells = LevelSetGrid::kCells;
  for (; tile; ++tile) {
    if (!(*tile < 0.0f)) continue;
    const openvdb::CoordBBox box = tile.getBoundingBox();
    for (int z = box.min().z(); z <= box.max().z(); z += cells)
      for (int y = box.min().y(); y <= box.max().y(); y += cells)
        for (int x = box.min().x(); x <= box.max().x(); x += cells) add(openvdb::Coord(x, y, z));
  }
  const auto voxel = static_cast<float>(grid.voxelSize()[0]);
  // Inactive values beyond the band hold the background; the sampler's plateau must not exceed
  // the true distance there, so it stays a voxel short of it.
  const float band = std::max(0.0f, grid.background() - voxel);
  return std::make_shared<const LevelSetGrid>(voxel, band, bricks);
}

LevelSetResult result_of(const openvdb::FloatGrid& grid, Clock::time_point start) {
  LevelSetResult r;
  r.level_set.grid = to_sampler(grid);
  r.active_voxels = grid.activeVoxelCount();
  r.vdb_bytes = grid.memUsage();
  r.sampler_bytes = r.level_set.grid->memory_bytes();
  r.build_seconds = seconds_since(start);
  return r;
}

/// Writes atomically (a temporary file in the same folder, then a rename).
void write_vdb(const openvdb::FloatGrid::Ptr& grid, const std::filesystem::path& file) {
  const std::filesystem::path temp = temporary_path(file);
  try {
    openvdb::io::File out(temp.string());
    out.write({grid});
    out.close();
    std::filesystem::rename(temp, file);
  } catch (const std::exception& e) {
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw MeshError("cannot write " + file.string() + ": " + e.what());
  }
}

openvdb::FloatGrid::Ptr build_grid(const SolidMesh& mesh, const LevelSetSpec& spec) {
  initialize_openvdb();
  const auto transform = openvdb::math::Transform::createLinearTransform(static_cast<double>(spec.voxel));
  std::vector<openvdb::Vec3s> points;
  points.reserve(mesh.positions.size());
  for (const Vec3& p : mesh.positions) points.emplace_back(p.x(), p.y(), p.z());
  std::vector<openvdb::Vec3I> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const Triangle& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
  const std::vector<openvdb::Vec4I> no_quads;
  openvdb::FloatGrid::Ptr grid;
  if (spec.sign == SignMode::Signed) {
    // The whole interior gets distances (an unbounded interior band): a vertex pushed deep into
    // the solid still sees how far it is and which way is out.
    grid = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(
        *transform, points, triangles, no_quads, spec.band_voxels, std::numeric_limits<float>::max());
  } else {
    grid = openvdb::tools::meshToUnsignedDistanceField<openvdb::FloatGrid>(*transform, points, triangles, no_quads,
                                                                           spec.band_voxels);
    // A shell of the given thickness around the surface: phi = distance - thickness / 2.
    const float half = 0.5f * spec.thickness;
    for (auto it = grid->tree().beginValueAll(); it; ++it) it.setValue(*it - half);
    openvdb::tools::changeBackground(grid->tree(), grid->background() - half);
  }
  grid->setName("phi");
  return grid;
}

/// FNV-1a, 64 bit: the cache key of the triangles, positions and spec a level set is built from.
struct Hasher {
  std::uint64_t h = 14695981039346656037ull;
  void bytes(const void* data, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) h = (h ^ static_cast<const unsigned char*>(data)[i]) * 1099511628211ull;
  }
  template <class T>
  void value(const T& v) { bytes(&v, sizeof v); }
};

/// Bump when the builder changes what it makes, so stale cache entries are not read.
constexpr std::uint32_t kCacheVersion = 1;

std::string cache_key(const SolidMesh& mesh, const LevelSetSpec& spec) {
  Hasher hash;
  hash.value(kCacheVersion);
  hash.value(spec.voxel);
  hash.value(spec.band_voxels);
  hash.value(spec.sign);
  hash.value(spec.thickness);
  hash.value(mesh.positions.size());
  hash.bytes(mesh.positions.data(), mesh.positions.size() * sizeof(Vec3));
  hash.value(mesh.triangles.size());
  hash.bytes(mesh.triangles.data(), mesh.triangles.size() * sizeof(Triangle));
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash.h));
  return text;
}

}  // namespace

LevelSetResult build_level_set(const SolidMesh& mesh, const LevelSetSpec& spec, const std::filesystem::path& vdb_out) {
  const auto start = Clock::now();
  const openvdb::FloatGrid::Ptr grid = build_grid(mesh, spec);
  LevelSetResult r = result_of(*grid, start);
  if (!vdb_out.empty()) write_vdb(grid, vdb_out);
  return r;
}

LevelSetResult read_level_set(const std::filesystem::path& vdb_file) {
  const auto start = Clock::now();
  initialize_openvdb();
  auto fail = [&](const std::string& message) -> LevelSetResult { throw MeshError(vdb_file.string() + ": " + message); };
  std::error_code ec;
  if (!std::filesystem::is_regular_file(vdb_file, ec)) return fail("no such file");
  openvdb::FloatGrid::Ptr grid;
  try {
    openvdb::io::File file(vdb_file.string());
    file.open();
    for (auto name = file.beginName(); name != file.endName() && !grid; ++name)
      grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(name.gridName()));
    file.close();
  } catch (const std::exception& e) {
    return fail(std::string("cannot read the level set: ") + e.what());
  }
  if (!grid) return fail("has no float grid");
  // The sampler puts grid point ijk at voxel * ijk: only a uniform scale is supported.
  const openvdb::math::Transform& t = grid->transform();
  const openvdb::Vec3d origin = t.indexToWorld(openvdb::Vec3d(0.0)), step = t.indexToWorld(openvdb::Vec3d(1.0));
  const double voxel = grid->voxelSize()[0];
  if (!t.isLinear() || !t.hasUniformScale() || origin.length() > 1e-9 * voxel ||
      (step - openvdb::Vec3d(voxel)).length() > 1e-9 * voxel)
    return fail("its transform is not a uniform voxel scale (rotated or offset grids are not supported)");
  return result_of(*grid, start);
}

LevelSetResult cached_level_set(const SolidMesh& mesh, const LevelSetSpec& spec, const std::filesystem::path& cache_dir) {
  if (cache_dir.empty()) return build_level_set(mesh, spec);
  const std::filesystem::path file = cache_dir / (cache_key(mesh, spec) + ".vdb");
  std::error_code ec;
  if (std::filesystem::is_regular_file(file, ec)) {
    try {
      LevelSetResult r = read_level_set(file);
      r.from_cache = true;
      r.cache_file = file;
      return r;
    } catch (const MeshError&) {
      // A damaged entry is rebuilt and replaced below.
    }
  }
  const auto start = Clock::now();
  const openvdb::FloatGrid::Ptr grid = build_grid(mesh, spec);
  LevelSetResult r = result_of(*grid, start);
  std::filesystem::create_directories(cache_dir, ec);
  try {
    write_vdb(grid, file);
    r.cache_file = file;
  } catch (const MeshError&) {
    // An unwritable cache only costs the next run the build.
  }
  return r;
}

std::filesystem::path default_cache_dir() {
  if (const char* dir = std::getenv("DRAPE_CACHE_DIR")) return dir;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return std::filesystem::path(xdg) / "drape";
  if (const char* home = std::getenv("HOME"); home && *home) return std::filesystem::path(home) / ".cache" / "drape";
  return {};
}

}  // namespace drape::io
