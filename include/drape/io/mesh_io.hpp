#pragma once
// Triangle meshes in and out: OBJ in (tinyobjloader), OBJ and PLY out. Writes are atomic (a
// temporary file in the same folder, then a rename), so a reader never sees half a mesh.
#include <drape/cloth.hpp>

#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace drape::io {

/// A mesh file that cannot be used; what() is one line naming the file (and line, where known).
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads a triangle mesh (polygons are fan-triangulated), checked and repaired by check_obj_text
/// and check_mesh (mesh_check.hpp): throws MeshError on a missing, unreadable or invalid file; the
/// repairs made are described in `warnings` when given.
ClothMesh read_obj(const std::filesystem::path& file, std::vector<std::string>* warnings = nullptr);
/// Reads the binary little-endian PLY that write_mesh writes (float x, y, z; uchar-counted int
/// triangles). Throws MeshError naming the file on any other layout or a truncated file.
ClothMesh read_ply(const std::filesystem::path& file);
/// read_obj or read_ply by the file's extension (.obj, .ply).
ClothMesh read_mesh(const std::filesystem::path& file);

enum class MeshFormat { Obj, Ply };
void write_mesh(const std::filesystem::path& file, MeshFormat format, std::span<const Vec3> positions,
                std::span<const Triangle> triangles);
/// Writes `text` to `file` atomically: to temporary_path(file), then renamed.
void write_file_atomic(const std::filesystem::path& file, std::string_view text);
/// The temporary file in the same folder that an atomic write goes through (unique per process).
std::filesystem::path temporary_path(const std::filesystem::path& file);
/// Whether write_file_atomic could write `file`, tried by creating and removing its temporary file,
/// so that a command refuses an output path before it runs. Throws std::runtime_error naming the file.
void check_writable(const std::filesystem::path& file);

}  // namespace drape::io
