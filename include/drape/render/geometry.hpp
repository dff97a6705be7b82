#pragma once
// What the renderer draws, as plain triangle meshes: the solids of a scene tessellated (primitives
// as meshes, infinite planes as a finite gridded patch around the region of interest), the cloth with
// smooth normals, and the camera that frames them.
#include <drape/cloth.hpp>
#include <drape/sdf.hpp>

#include <optional>
#include <span>
#include <string>
#include <vector>

namespace drape::render {

struct Aabb {
  Vec3 min = Vec3::Constant(std::numeric_limits<float>::max());
  Vec3 max = Vec3::Constant(-std::numeric_limits<float>::max());
  void extend(const Vec3& p) { min = min.cwiseMin(p); max = max.cwiseMax(p); }
  void extend(const Aabb& b) { min = min.cwiseMin(b.min); max = max.cwiseMax(b.max); }
  bool empty() const { return (max.array() < min.array()).any(); }
  Vec3 center() const { return 0.5f * (min + max); }
  float radius() const { return 0.5f * (max - min).norm(); }
};
Aabb bounds_of(std::span<const Vec3> points);

struct DrawMesh {
  std::vector<Vec3> positions, normals;
  std::vector<Vec2> grid_uv;  ///< metres along the surface; drawn as grid lines when `gridded`
  std::vector<Triangle> triangles;
  bool gridded = false;
};

/// Area-weighted vertex normals (smooth shading of the cloth).
std::vector<Vec3> vertex_normals(std::span<const Vec3> positions, std::span<const Triangle> triangles);

/// Every solid as triangles, in world space. Planes become a square patch of half size
/// `plane_extent` centred on the projection of `focus` (the part of the scene worth seeing).
std::vector<DrawMesh> tessellate(const std::vector<Solid>& solids, const Vec3& focus, float plane_extent);
/// A horizontal gridded patch at height y (the ground of scenes that have none of their own).
DrawMesh ground_grid(const Vec3& focus, float y, float extent);
/// True when one of the solids is a plane (so the scene has its own ground).
bool has_plane(const std::vector<Solid>& solids);

struct Camera {
  Vec3 eye = Vec3(1.4f, 1.2f, 2.2f);
  Vec3 target = Vec3::Zero();
  Vec3 up = Vec3::UnitY();
  float fov_degrees = 35.0f;  ///< vertical field of view
};
/// A three-quarter view from above that keeps `bounds` whole in an image of this aspect (w / h).
Camera frame_camera(const Aabb& bounds, float aspect);
/// "EX,EY,EZ,TX,TY,TZ[,FOV]": eye, target, optional vertical field of view in degrees.
/// Throws std::invalid_argument with a one-line message.
Camera parse_camera(const std::string& text);

}  // namespace drape::render
