// Mesh files: reading OBJ (a real model and the ways a file can be wrong), writing OBJ and PLY,
// and the atomic write that never leaves a half-written or temporary file behind.
#include <drape/io/mesh_check.hpp>
#include <drape/io/mesh_io.hpp>

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using drape::Index;
using drape::Triangle;
using drape::Vec3;
using drape::io::MeshError;
using drape::io::MeshFormat;

class MeshFiles : public drape_test::TempDirTest {
 protected:
  static std::string read(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  std::vector<std::string> listing() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) names.push_back(entry.path().filename().string());
    return names;
  }

  /// The what() of reading `file`, after checking it is one line that starts with the file's name.
  static std::string read_error(const fs::path& file) {
    try {
      drape::io::read_obj(file);
    } catch (const MeshError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(file.string() + ":", 0), 0u) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      return what;
    }
    ADD_FAILURE() << "no MeshError for " << file;
    return {};
  }
};

/// A small tilted sheet with coordinates that need every digit of a float.
drape::ClothMesh sample_mesh() {
  drape::GridSpec spec;
  spec.columns = 5;
  spec.rows = 4;
  spec.size = drape::Vec2(1.0f / 3.0f, 0.7f);
  spec.center = Vec3(0.1f, -2.5e-3f, 12345.678f);
  spec.rotation = drape::axis_angle_degrees(Vec3(1, 2, 3), 37.0f);
  return drape::make_grid(spec);
}

TEST(ReadObj, Spot) {
  const drape::ClothMesh mesh = drape::io::read_obj(fs::path(DRAPE_SHARED_DIR) / "meshes" / "spot.obj");
  EXPECT_EQ(mesh.triangles.size(), 5856u);
  EXPECT_EQ(mesh.positions.size(), 2930u);
  for (const Triangle& t : mesh.triangles)
    for (Index i : t) ASSERT_LT(i, mesh.positions.size());
  Vec3 low = mesh.positions.front(), high = low;
  for (const Vec3& p : mesh.positions) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const Vec3 extent = high - low;  // meshes/README.md: about 0.94 x 1.69 x 1.72
  EXPECT_NEAR(extent.x(), 0.943f, 1e-3f);
  EXPECT_NEAR(extent.y(), 1.690f, 1e-3f);
  EXPECT_NEAR(extent.z(), 1.718f, 1e-3f);
  EXPECT_EQ(mesh.grid_columns, 0);
}

TEST_F(MeshFiles, PolygonsAreFanned) {
  const fs::path file = write("poly.obj",
                              "# a pentagon and a triangle with texture and normal indices\n"
                              "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
                              "f 1/1/1 2/1/1 3/1/1 4/1/1 5/1/1\nf -1 -2 -3\n");
  const drape::ClothMesh mesh = drape::io::read_obj(file);
  EXPECT_EQ(mesh.triangles, (std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {4, 3, 2}}));
}

TEST_F(MeshFiles, ObjRoundTripIsExact) {
  const drape::ClothMesh mesh = sample_mesh();
  const fs::path file = dir_ / "out.obj";
  drape::io::write_mesh(file, MeshFormat::Obj, mesh.positions, mesh.triangles);
  const drape::ClothMesh back = drape::io::read_obj(file);
  EXPECT_EQ(back.positions, mesh.positions);
  EXPECT_EQ(back.triangles, mesh.triangles);
  EXPECT_EQ(read(file).rfind("v ", 0), 0u);
}

TEST_F(MeshFiles, PlyHeaderAndPayload) {
  const drape::ClothMesh mesh = sample_mesh();
  const fs::path file = dir_ / "out.ply";
  drape::io::write_mesh(file, MeshFormat::Ply, mesh.positions, mesh.triangles);
  const std::string bytes = read(file);

  const std::string end_header = "end_header\n";
  const std::size_t header_size = bytes.find(end_header) + end_header.size();
  ASSERT_NE(bytes.find(end_header), std::string::npos);
  std::istringstream header(bytes.substr(0, header_size));
  std::vector<std::string> lines;
  for (std::string line; std::getline(header, line);) lines.push_back(line);
  const std::vector<std::string> expected = {
      "ply",
      "format binary_little_endian 1.0",
      "element vertex " + std::to_string(mesh.positions.size()),
      "property float x",
      "property float y",
      "property float z",
      "element face " + std::to_string(mesh.triangles.size()),
      "property list uchar int vertex_indices",
      "end_header"};
  EXPECT_EQ(lines, expected);

  // Payload: 3 little-endian floats per vertex, then a count byte and 3 ints per face.
  ASSERT_EQ(bytes.size(), header_size + mesh.positions.size() * 12 + mesh.triangles.size() * 13);
  auto le32 = [&](std::size_t at) {
    std::uint32_t bits = 0;
    for (int k = 3; k >= 0; --k) bits = (bits << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(k)]);
    return bits;
  };
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const std::uint32_t bits = le32(header_size + 12 * i + 4 * axis);
      float value = 0;
      std::memcpy(&value, &bits, sizeof value);
      ASSERT_EQ(value, mesh.positions[i][static_cast<Eigen::Index>(axis)]) << "vertex " << i;
    }
  }
  const std::size_t faces = header_size + mesh.positions.size() * 12;
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    ASSERT_EQ(bytes[faces + 13 * f], 3);
    for (std::size_t k = 0; k < 3; ++k) ASSERT_EQ(le32(faces + 13 * f + 1 + 4 * k), mesh.triangles[f][k]);
  }
}

TEST_F(MeshFiles, MissingFile) {
  EXPECT_EQ(read_error(dir_ / "absent.obj"), (dir_ / "absent.obj").string() + ": no such file");
}

TEST_F(MeshFiles, NoFaces) {
  EXPECT_EQ(read_error(write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")),
            (dir_ / "points.obj").string() + ": no faces");
  EXPECT_EQ(read_error(write("empty.obj", "")), (dir_ / "empty.obj").string() + ": the file is empty");
}

TEST_F(MeshFiles, IndexOutOfRange) {
  EXPECT_EQ(read_error(write("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 5\n")),
            (dir_ / "range.obj").string() + ": face 2: vertex index 5 is out of range (the file has 3 vertices)");
  EXPECT_NE(read_error(write("relative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n")).find("is out of range"),
            std::string::npos);
  // OBJ indices start at 1: tinyobjloader refuses 0 itself, and its message is kept.
  EXPECT_NE(read_error(write("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")).find("zero value for face index"),
            std::string::npos);
}

TEST_F(MeshFiles, NonFiniteCoordinates) {
  EXPECT_EQ(read_error(write("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")),
            (dir_ / "nan.obj").string() + ":2: vertex coordinate 'nan' is not a finite float");
  EXPECT_EQ(read_error(write("huge.obj", "v 0 0 0\nv 1 0 0\n  v 0 1e39 0\nf 1 2 3\n")),
            (dir_ / "huge.obj").string() + ":3: vertex coordinate '1e39' is not a finite float");
  EXPECT_EQ(read_error(write("short.obj", "v 0 0 0\nv 1 0\r\nv 0 1 0\nf 1 2 3\n")),
            (dir_ / "short.obj").string() + ":2: a vertex needs three coordinates");
}

TEST_F(MeshFiles, FacesWithTooFewOrTooManyCorners) {
  EXPECT_EQ(read_error(write("two.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 1 2 3\n")),
            (dir_ / "two.obj").string() + ":4: a face needs at least three vertices, got 2");
  std::string ring;  // 256 corners: tinyobjloader would store the count in a byte, as 0
  char line[64];
  for (int k = 0; k < 256; ++k) {
    std::snprintf(line, sizeof line, "v %.6f 0 %.6f\n", std::cos(k * 0.0245), std::sin(k * 0.0245));
    ring += line;
  }
  ring += 'f';
  for (int k = 1; k <= 256; ++k) {
    std::snprintf(line, sizeof line, " %d", k);
    ring += line;
  }
  EXPECT_EQ(read_error(write("ring.obj", ring + "\n")),
            (dir_ / "ring.obj").string() + ":257: a face has 256 vertices; at most 255 are supported");
}

TEST(CheckMesh, WeldsDropsAndSaysSo) {
  drape::ClothMesh mesh;
  mesh.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 1), Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(-0.0f, 0, 0)};
  mesh.triangles = {{0, 1, 2}, {5, 4, 3}, {0, 1, 1}, {2, 1, 0}, {0, 1, 4}};
  std::vector<std::string> warnings;
  const drape::ClothMesh clean = drape::io::check_mesh(mesh, "m.obj", &warnings);
  // Vertices 4 and 5 merge into 2 and 0 (-0 is 0), and the repeats of triangle 1 go.
  EXPECT_EQ(clean.positions.size(), 4u);
  EXPECT_EQ(clean.triangles, (std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}}));
  EXPECT_EQ(warnings, (std::vector<std::string>{
                          "m.obj: welded 2 duplicate vertices (the mesh now has 4; vertex indices after the first "
                          "duplicate shift down)",
                          "m.obj: dropped 1 zero-area triangles (the first is triangle 3)",
                          "m.obj: dropped 2 repeated triangles (the first is triangle 4)"}));
  // A clean mesh comes back as it was, without a word.
  warnings.clear();
  EXPECT_EQ(drape::io::check_mesh(clean, "m.obj", &warnings).triangles, clean.triangles);
  EXPECT_TRUE(warnings.empty());
}

TEST(CheckMesh, RefusesWhatCannotBeRepaired) {
  auto error = [](drape::ClothMesh mesh) {
    try {
      drape::io::check_mesh(std::move(mesh), "m.obj");
    } catch (const MeshError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  drape::ClothMesh mesh;
  mesh.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  EXPECT_EQ(error(mesh), "m.obj: no faces");
  mesh.triangles = {{0, 1, 3}};
  EXPECT_EQ(error(mesh), "m.obj: triangle 1: vertex index 4 is out of range (the mesh has 3 vertices)");
  mesh.triangles = {{0, 1, 2}};
  mesh.positions[1].x() = std::numeric_limits<float>::infinity();
  EXPECT_EQ(error(mesh), "m.obj: vertex 2: coordinate inf is not finite");
  mesh.positions[1].x() = 2e6f;
  EXPECT_EQ(error(mesh), "m.obj: vertex 2: coordinate 2e+06 is beyond +-1e+06");
}

TEST_F(MeshFiles, AtomicWriteLeavesNoTemporaryFile) {
  const drape::ClothMesh mesh = sample_mesh();
  const fs::path file = dir_ / "frame.obj";
  drape::io::write_file_atomic(file, "old\n");
  drape::io::write_mesh(file, MeshFormat::Obj, mesh.positions, mesh.triangles);  // replaces it
  EXPECT_EQ(listing(), std::vector<std::string>{"frame.obj"});
  EXPECT_EQ(drape::io::read_obj(file).positions.size(), mesh.positions.size());
}

TEST_F(MeshFiles, FailedWriteNamesTheFileAndCleansUp) {
  const fs::path file = dir_ / "missing_folder" / "frame.ply";
  try {
    drape::io::write_file_atomic(file, "data");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
  // The target is a folder: the rename fails after the temporary file was written.
  fs::create_directories(dir_ / "taken" / "inside");
  EXPECT_THROW(drape::io::write_file_atomic(dir_ / "taken", "data"), std::runtime_error);
  EXPECT_EQ(listing(), std::vector<std::string>{"taken"});
}

}  // namespace
