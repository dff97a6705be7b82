#pragma once
// Validation and safe repair of meshes read from files, for every reader (cloth and solids): a file
// is refused with one line (MeshError) or repaired with a warning that says what was changed.
#include <drape/cloth.hpp>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace drape::io {

/// Coordinates beyond this magnitude are refused: float32 has no millimetres left there, and the
/// squared lengths and areas the topology builder computes lose all precision.
inline constexpr double kMaxCoordinate = 1e6;

/// Checks the text of an OBJ file before it is parsed, naming the line of the first fault: binary
/// data, an empty file, a vertex without three finite coordinates (the parser would read "nan" or
/// a missing coordinate as 0 without a word), a face with fewer than three or more than 255
/// corners (the parser silently drops the first and wraps the count of the second), a last line
/// cut short (a truncated file).
void check_obj_text(const std::filesystem::path& file, std::string_view text);

/// Checks a triangle mesh and applies the repairs that cannot change its shape, each reported by a
/// line in `warnings` (when given):
///   - refused: no faces, non-finite or huge coordinates, indices of missing vertices, an edge
///     shared by more than two triangles (non-manifold);
///   - repaired: vertices at exactly the same position are welded into the first of them (later
///     vertex indices shift down), zero-area triangles and repeated triangles are dropped.
/// `file` names the mesh in messages.
ClothMesh check_mesh(ClothMesh mesh, const std::filesystem::path& file, std::vector<std::string>* warnings = nullptr);

}  // namespace drape::io
