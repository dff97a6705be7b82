// Writes the closed triangle mesh of scenes/mesh.json: a trefoil (2, 3) torus knot tube, lying in
// the xz plane. The build runs it (build/<preset>/meshes/torus_knot.obj), so the project ships its
// own irregular solid without a binary asset. Usage: drape_make_torus_knot OUT.obj
#include <drape/io/mesh_io.hpp>

#include <cmath>
#include <cstdio>
#include <exception>

namespace {

using drape::Vec3;
constexpr double kPi = 3.14159265358979323846;

/// The knot's centre line: ((2 + cos 3t) cos 2t, sin 3t, (2 + cos 3t) sin 2t), y up.
Eigen::Vector3d centre(double t) {
  const double r = 2.0 + std::cos(3.0 * t);
  return {r * std::cos(2.0 * t), std::sin(3.0 * t), r * std::sin(2.0 * t)};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT.obj\n", argv[0]);
    return 2;
  }
  // Strands are at least 1.66 apart and the curvature radius stays above 0.6, so a tube of
  // radius 0.5 never touches itself.
  constexpr int segments = 256, sides = 24;
  constexpr double radius = 0.5, h = 1e-4;
  std::vector<Vec3> positions;
  std::vector<drape::Triangle> triangles;
  for (int i = 0; i < segments; ++i) {
    const double t = 2.0 * kPi * i / segments;
    const Eigen::Vector3d c = centre(t);
    // Frenet frame from central differences: the trefoil's curvature never vanishes.
    const Eigen::Vector3d d1 = (centre(t + h) - centre(t - h)) / (2 * h);
    const Eigen::Vector3d d2 = (centre(t + h) - 2 * c + centre(t - h)) / (h * h);
    const Eigen::Vector3d tangent = d1.normalized();
    const Eigen::Vector3d binormal = tangent.cross(d2).normalized();
    const Eigen::Vector3d normal = binormal.cross(tangent);
    for (int j = 0; j < sides; ++j) {
      const double a = 2.0 * kPi * j / sides;
      positions.push_back((c + radius * (std::cos(a) * normal + std::sin(a) * binormal)).cast<float>());
    }
  }
  auto vertex = [](int i, int j) { return static_cast<drape::Index>((i % segments) * sides + j % sides); };
  for (int i = 0; i < segments; ++i)
    for (int j = 0; j < sides; ++j) {
      // Counter-clockwise seen from outside (normal x binormal runs along the tangent).
      triangles.push_back({vertex(i, j), vertex(i, j + 1), vertex(i + 1, j + 1)});
      triangles.push_back({vertex(i, j), vertex(i + 1, j + 1), vertex(i + 1, j)});
    }
  try {
    drape::io::write_mesh(argv[1], drape::io::MeshFormat::Obj, positions, triangles);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
