// Reading back drape's own binary PLY frames (mesh_io.cpp writes them).
#include <drape/io/mesh_io.hpp>

#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

namespace drape::io {
namespace {

std::uint32_t le32(const char* p) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(p[k]);
  return v;
}

}  // namespace

ClothMesh read_ply(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw MeshError(file.string() + ": cannot open the mesh");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t end = bytes.find("end_header\n");
  if (bytes.rfind("ply\n", 0) != 0 || end == std::string::npos) throw MeshError(file.string() + ": not a PLY file");
  const std::string expected_layout =
      "\nproperty float x\nproperty float y\nproperty float z\nelement face ";
  std::istringstream header(bytes.substr(0, end));
  std::string line, format;
  std::size_t vertices = 0, faces = 0;
  while (std::getline(header, line)) {
    if (line.rfind("format ", 0) == 0) format = line;
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoul(line.substr(15));
    if (line.rfind("element face ", 0) == 0) faces = std::stoul(line.substr(13));
  }
  if (format != "format binary_little_endian 1.0" || bytes.find(expected_layout) == std::string::npos ||
      bytes.find("property list uchar int vertex_indices\n") == std::string::npos)
    throw MeshError(file.string() + ": only drape's binary little-endian PLY layout (float xyz, int triangles) is read");
  const std::size_t body = end + std::strlen("end_header\n");
  if (bytes.size() != body + 12 * vertices + 13 * faces) throw MeshError(file.string() + ": truncated PLY");
  ClothMesh mesh;
  mesh.positions.resize(vertices);
  const char* p = bytes.data() + body;
  for (Vec3& x : mesh.positions)
    for (int axis = 0; axis < 3; ++axis, p += 4) {
      const std::uint32_t bits = le32(p);
      std::memcpy(&x[axis], &bits, sizeof bits);
    }
  mesh.triangles.resize(faces);
  for (Triangle& t : mesh.triangles) {
    if (*p++ != 3) throw MeshError(file.string() + ": a face is not a triangle");
    for (Index& i : t) {
      i = le32(p);
      p += 4;
      if (i >= vertices) throw MeshError(file.string() + ": a face index is out of range");
    }
  }
  return mesh;
}

ClothMesh read_mesh(const std::filesystem::path& file) {
  return file.extension() == ".ply" ? read_ply(file) : read_obj(file);
}

}  // namespace drape::io
