#include <drape/io/mesh_io.hpp>

#include <drape/io/mesh_check.hpp>

#include <tiny_obj_loader.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>
#include <system_error>
#include <vector>

namespace drape::io {

namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& message) {
  throw MeshError(file.string() + ": " + message);
}

std::string read_text(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    fail(file, std::filesystem::exists(file, ec) ? "not a regular file" : "no such file");
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file, "cannot open the file");
  std::ostringstream text;  // an empty file leaves text failed, and then has no faces
  text << in.rdbuf();
  return std::move(text).str();
}

/// tinyobjloader's messages span several lines; a MeshError is one line.
std::string one_line(std::string_view text) {
  std::string out;
  for (char c : text) {
    const bool space = c == '\n' || c == '\r' || c == '\t' || c == ' ';
    if (space && (out.empty() || out.back() == ' ')) continue;
    out += space ? ' ' : c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

void append_number(std::string& out, auto value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

/// Shortest round-trip decimal form (std::to_chars), so a mesh read back is bit-identical.
std::string obj_text(std::span<const Vec3> positions, std::span<const Triangle> triangles) {
  std::string out;
  out.reserve(positions.size() * 32 + triangles.size() * 24);
  for (const Vec3& p : positions) {
    out += 'v';
    for (int axis = 0; axis < 3; ++axis) {
      out += ' ';
      append_number(out, p[axis]);
    }
    out += '\n';
  }
  for (const Triangle& t : triangles) {
    out += 'f';
    for (Index i : t) {
      out += ' ';
      append_number(out, std::uint64_t{i} + 1);
    }
    out += '\n';
  }
  return out;
}

/// Bytes are emitted least significant first whatever the host's byte order.
void append_le32(std::string& out, std::uint32_t bits) {
  for (int shift = 0; shift < 32; shift += 8) out += static_cast<char>((bits >> shift) & 0xffu);
}

std::string ply_bytes(std::span<const Vec3> positions, std::span<const Triangle> triangles) {
  std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(positions.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                    std::to_string(triangles.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + positions.size() * 12 + triangles.size() * 13);
  for (const Vec3& p : positions) {
    for (int axis = 0; axis < 3; ++axis) {
      std::uint32_t bits = 0;
      std::memcpy(&bits, &p[axis], sizeof bits);
      append_le32(out, bits);
    }
  }
  for (const Triangle& t : triangles) {
    out += static_cast<char>(3);
    for (Index i : t) append_le32(out, i);
  }
  return out;
}

}  // namespace

ClothMesh read_obj(const std::filesystem::path& file, std::vector<std::string>* warnings) {
  const std::string text = read_text(file);
  check_obj_text(file, text);

  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string parser_warnings, errors;
  std::istringstream in(text);
  // Polygons are kept whole (triangulate = false) and fanned below once their indices are checked:
  // tinyobjloader's own triangulation reads the corner positions before anything validated them.
  // No material reader: a cloth needs no materials, and a missing .mtl must not fail the mesh.
  if (!tinyobj::LoadObj(&attrib, &shapes, &materials, &parser_warnings, &errors, &in, nullptr, false))
    fail(file, one_line(errors.empty() ? "cannot parse the file" : errors));

  ClothMesh mesh;
  mesh.positions.reserve(attrib.vertices.size() / 3);
  for (std::size_t i = 0; i + 2 < attrib.vertices.size(); i += 3)
    mesh.positions.emplace_back(attrib.vertices[i], attrib.vertices[i + 1], attrib.vertices[i + 2]);

  const auto vertex_count = static_cast<long long>(mesh.positions.size());
  std::size_t face_number = 0;
  for (const tinyobj::shape_t& shape : shapes) {
    std::size_t offset = 0;
    for (const unsigned char corners : shape.mesh.num_face_vertices) {
      ++face_number;
      std::vector<Index> face;
      for (std::size_t k = 0; k < corners; ++k) {
        const long long v = shape.mesh.indices[offset + k].vertex_index;
        if (v < 0 || v >= vertex_count)
          fail(file, "face " + std::to_string(face_number) + ": vertex index " + std::to_string(v + 1) +
                         " is out of range (the file has " + std::to_string(vertex_count) + " vertices)");
        face.push_back(static_cast<Index>(v));
      }
      offset += corners;
      for (std::size_t k = 1; k + 1 < face.size(); ++k) mesh.triangles.push_back({face[0], face[k], face[k + 1]});
    }
  }
  return check_mesh(std::move(mesh), file, warnings);
}

void write_mesh(const std::filesystem::path& file, MeshFormat format, std::span<const Vec3> positions,
                std::span<const Triangle> triangles) {
  write_file_atomic(file, format == MeshFormat::Obj ? obj_text(positions, triangles) : ply_bytes(positions, triangles));
}

std::filesystem::path temporary_path(const std::filesystem::path& file) {
  std::filesystem::path temp = file;
  temp += ".tmp-" + std::to_string(::getpid());
  return temp;
}

void check_writable(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw std::runtime_error("cannot write " + file.string() + ": it is a directory");
  const std::filesystem::path temp = temporary_path(file);
  std::FILE* f = std::fopen(temp.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + file.string() + ": " + std::strerror(errno));
  std::fclose(f);
  std::filesystem::remove(temp, ec);
}

void write_file_atomic(const std::filesystem::path& file, std::string_view text) {
  const std::filesystem::path temp = temporary_path(file);
  auto fail_write = [&](const std::string& reason) {
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw std::runtime_error("cannot write " + file.string() + ": " + reason);
  };
  errno = 0;
  std::ofstream out(temp, std::ios::binary | std::ios::trunc);
  if (!out) fail_write(errno != 0 ? std::strerror(errno) : "cannot create " + temp.string());
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.flush();
  out.close();
  if (!out) fail_write("writing " + temp.string() + " failed");
  std::error_code ec;
  std::filesystem::rename(temp, file, ec);
  if (ec) fail_write(ec.message());
}

}  // namespace drape::io
