#include <drape/render/geometry.hpp>

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace drape::render {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

/// A point of a profile curve in the (radius, y) half-plane, with its 2D outward normal.
struct ProfilePoint {
  float r, y, nr, ny;
};

/// Revolves profile strips around the local y axis. Each strip is a smooth run of points; strips
/// meet at creases (a cylinder's rim), where the duplicated points keep the normals sharp.
DrawMesh revolve(const std::vector<std::vector<ProfilePoint>>& strips, int segments) {
  DrawMesh m;
  for (const auto& strip : strips) {
    const auto base = static_cast<Index>(m.positions.size());
    for (const ProfilePoint& p : strip) {
      for (int s = 0; s <= segments; ++s) {
        const float a = 2.0f * kPi * static_cast<float>(s) / static_cast<float>(segments);
        const float c = std::cos(a), sn = std::sin(a);
        m.positions.emplace_back(p.r * c, p.y, p.r * sn);
        m.normals.push_back(Vec3(p.nr * c, p.ny, p.nr * sn).normalized());
      }
    }
    const auto ring = static_cast<Index>(segments + 1);
    for (Index i = 0; i + 1 < strip.size(); ++i)
      for (Index s = 0; s < static_cast<Index>(segments); ++s) {
        const Index a = base + i * ring + s, b = a + ring;
        m.triangles.push_back({a, b, a + 1});
        m.triangles.push_back({a + 1, b, b + 1});
      }
  }
  m.grid_uv.assign(m.positions.size(), Vec2::Zero());
  return m;
}

/// Quarter or half circle arcs: points at angles [from, to] (radians from the +r axis) around (r0, y0).
void arc(std::vector<ProfilePoint>& out, float r0, float y0, float radius, float from, float to, int steps) {
  for (int k = 0; k <= steps; ++k) {
    const float a = from + (to - from) * static_cast<float>(k) / static_cast<float>(steps);
    out.push_back({r0 + radius * std::cos(a), y0 + radius * std::sin(a), std::cos(a), std::sin(a)});
  }
}

/// A box with edges rounded by `radius` (0: sharp): each face is a grid whose outer rows lie in the
/// rounding band; a face point p maps to q + radius * (p - q) / |p - q| with q = p clamped to the
/// inner box, which is the exact rounded surface (and p itself inside a face).
DrawMesh rounded_box(const Vec3& half, float radius) {
  DrawMesh m;
  auto samples = [&](float h) {
    std::vector<float> s;
    const int band = radius > 0.0f ? 6 : 0;
    for (int k = 0; k <= band; ++k) s.push_back(-h + radius * static_cast<float>(k) / static_cast<float>(std::max(band, 1)));
    for (int k = band; k >= 0; --k) s.push_back(h - radius * static_cast<float>(k) / static_cast<float>(std::max(band, 1)));
    if (band == 0) s = {-h, h};
    return s;
  };
  const Vec3 inner = half - Vec3::Constant(radius);
  for (int axis = 0; axis < 3; ++axis) {
    for (float side : {-1.0f, 1.0f}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const std::vector<float> su = samples(half[u]), sv = samples(half[v]);
      const auto base = static_cast<Index>(m.positions.size());
      Vec3 face_normal = Vec3::Zero();
      face_normal[axis] = side;
      for (float b : sv)
        for (float a : su) {
          Vec3 p;
          p[axis] = side * half[axis];
          p[u] = a;
          p[v] = b;
          const Vec3 q = p.cwiseMax(-inner).cwiseMin(inner);
          const Vec3 d = p - q;
          const float len = d.norm();
          const Vec3 n = radius > 0.0f && len > 0.0f ? Vec3(d / len) : face_normal;
          m.positions.push_back(radius > 0.0f && len > 0.0f ? Vec3(q + radius * n) : p);
          m.normals.push_back(n);
        }
      const auto nu = static_cast<Index>(su.size());
      for (Index j = 0; j + 1 < sv.size(); ++j)
        for (Index i = 0; i + 1 < nu; ++i) {
          const Index a = base + j * nu + i, b = a + nu;
          // Wind outward: (u, v, axis) is right-handed, so flip on the negative side.
          if (side > 0) {
            m.triangles.push_back({a, a + 1, b + 1});
            m.triangles.push_back({a, b + 1, b});
          } else {
            m.triangles.push_back({a, b + 1, a + 1});
            m.triangles.push_back({a, b, b + 1});
          }
        }
    }
  }
  m.grid_uv.assign(m.positions.size(), Vec2::Zero());
  return m;
}

/// Orthonormal tangents of a unit normal; the first one is as close to +x as the normal allows, so
/// the grid of a horizontal plane follows the world axes and that of an incline runs downhill.
std::pair<Vec3, Vec3> tangents(const Vec3& n) {
  const Vec3 ref = std::abs(n.x()) < 0.9f ? Vec3::UnitX() : Vec3::UnitZ();
  const Vec3 t1 = (ref - n * n.dot(ref)).normalized();
  return {t1, n.cross(t1)};
}

DrawMesh plane_patch(const Vec3& normal, const Vec3& center, float extent) {
  const auto [t1, t2] = tangents(normal);
  DrawMesh m;
  for (float b : {-1.0f, 1.0f})
    for (float a : {-1.0f, 1.0f}) {
      const Vec3 x = center + extent * (a * t1 + b * t2);
      m.positions.push_back(x);
      m.normals.push_back(normal);
      m.grid_uv.emplace_back(x.dot(t1), x.dot(t2));
    }
  m.triangles = {{0, 1, 3}, {0, 3, 2}};  // counter-clockwise seen from the normal's side
  m.gridded = true;
  return m;
}

DrawMesh local_mesh(const Plane& s, const Vec3& focus, float extent) {
  return plane_patch(s.normal, focus - s.normal * (s.normal.dot(focus) - s.offset), extent);
}
DrawMesh local_mesh(const Sphere& s, const Vec3&, float) {
  std::vector<ProfilePoint> p;
  arc(p, 0.0f, 0.0f, s.radius, -0.5f * kPi, 0.5f * kPi, 32);
  return revolve({p}, 64);
}
DrawMesh local_mesh(const Box& s, const Vec3&, float) { return rounded_box(s.half_extents, 0.0f); }
DrawMesh local_mesh(const RoundedBox& s, const Vec3&, float) { return rounded_box(s.half_extents, s.radius); }
DrawMesh local_mesh(const Capsule& s, const Vec3&, float) {
  std::vector<ProfilePoint> p;
  arc(p, 0.0f, -s.half_length, s.radius, -0.5f * kPi, 0.0f, 16);
  arc(p, 0.0f, s.half_length, s.radius, 0.0f, 0.5f * kPi, 16);
  return revolve({p}, 64);
}
DrawMesh local_mesh(const Cylinder& s, const Vec3&, float) {
  const float r = s.radius, h = s.half_height;
  return revolve({{{0, -h, 0, -1}, {r, -h, 0, -1}}, {{r, -h, 1, 0}, {r, h, 1, 0}}, {{r, h, 0, 1}, {0, h, 0, 1}}}, 64);
}
DrawMesh local_mesh(const Torus& s, const Vec3&, float) {
  std::vector<ProfilePoint> p;
  arc(p, s.major_radius, 0.0f, s.minor_radius, -kPi, kPi, 32);
  return revolve({p}, 96);
}

DrawMesh local_mesh(const LevelSet& s, const Vec3&, float) {
  DrawMesh m;
  if (!s.surface) return m;  // a bare .vdb level set: nothing to draw it from
  m.positions = s.surface->positions;
  m.triangles = s.surface->triangles;
  m.normals = vertex_normals(m.positions, m.triangles);
  m.grid_uv.assign(m.positions.size(), Vec2::Zero());
  return m;
}

void to_world(DrawMesh& m, const Transform& t) {
  for (Vec3& x : m.positions) x = t.to_world(x);
  for (Vec3& n : m.normals) n = t.direction_to_world(n);
  for (Vec2& uv : m.grid_uv) uv *= t.scale;
}

/// The meshes of a shape, in the frame its transform maps into (the world, or an enclosing union).
void shape_meshes(const Shape& shape, const Vec3& focus, float extent, std::vector<DrawMesh>& out) {
  const std::size_t first = out.size();
  const Vec3 local_focus = shape.transform.to_local(focus);
  const float local_extent = extent / shape.transform.scale;
  std::visit(
      [&](const auto& g) {
        if constexpr (std::is_same_v<std::decay_t<decltype(g)>, Union>) {
          for (const Shape& child : g.children) shape_meshes(child, local_focus, local_extent, out);
        } else {
          out.push_back(local_mesh(g, local_focus, local_extent));
        }
      },
      shape.geometry);
  for (std::size_t k = first; k < out.size(); ++k) to_world(out[k], shape.transform);
}

bool is_plane(const Shape& shape) {
  if (std::holds_alternative<Plane>(shape.geometry)) return true;
  if (const auto* u = std::get_if<Union>(&shape.geometry))
    for (const Shape& child : u->children)
      if (is_plane(child)) return true;
  return false;
}

}  // namespace

Aabb bounds_of(std::span<const Vec3> points) {
  Aabb b;
  for (const Vec3& p : points) b.extend(p);
  return b;
}

std::vector<Vec3> vertex_normals(std::span<const Vec3> positions, std::span<const Triangle> triangles) {
  std::vector<Vec3> n(positions.size(), Vec3::Zero());
  for (const Triangle& t : triangles) {
    // The unnormalised cross product weighs each face by its area.
    const Vec3 f = (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]]);
    for (Index i : t) n[i] += f;
  }
  for (Vec3& v : n) {
    const float len = v.norm();
    v = len > 0.0f ? Vec3(v / len) : Vec3::UnitY();
  }
  return n;
}

std::vector<DrawMesh> tessellate(const std::vector<Solid>& solids, const Vec3& focus, float plane_extent) {
  std::vector<DrawMesh> out;
  for (const Solid& s : solids) shape_meshes(s.shape, focus, plane_extent, out);
  return out;
}

DrawMesh ground_grid(const Vec3& focus, float y, float extent) {
  return plane_patch(Vec3::UnitY(), Vec3(focus.x(), y, focus.z()), extent);
}

bool has_plane(const std::vector<Solid>& solids) {
  for (const Solid& s : solids)
    if (is_plane(s.shape)) return true;
  return false;
}

Camera frame_camera(const Aabb& bounds, float aspect) {
  Camera c;
  c.target = bounds.center();
  const float half_v = 0.5f * c.fov_degrees * kPi / 180.0f;
  const float half = std::min(half_v, std::atan(std::tan(half_v) * aspect));
  // The bounding sphere seen under the narrower half angle fills the frame.
  const float distance = std::max(bounds.radius(), 0.05f) / std::sin(half);
  c.eye = c.target + distance * Vec3(0.5f, 0.55f, 1.0f).normalized();
  return c;
}

Camera parse_camera(const std::string& text) {
  std::vector<float> v;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    float value = 0;
    try {
      value = std::stof(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(value))
      throw std::invalid_argument("--camera: '" + item + "' is not a number (expected EX,EY,EZ,TX,TY,TZ[,FOV])");
    v.push_back(value);
  }
  if (v.size() != 6 && v.size() != 7)
    throw std::invalid_argument("--camera: expected 6 or 7 numbers EX,EY,EZ,TX,TY,TZ[,FOV], got " + std::to_string(v.size()));
  Camera c;
  c.eye = Vec3(v[0], v[1], v[2]);
  c.target = Vec3(v[3], v[4], v[5]);
  if ((c.eye - c.target).norm() <= 0.0f) throw std::invalid_argument("--camera: the eye and the target coincide");
  if (v.size() == 7) {
    if (!(v[6] > 0.0f && v[6] < 180.0f)) throw std::invalid_argument("--camera: FOV must be in (0, 180) degrees");
    c.fov_degrees = v[6];
  }
  return c;
}

}  // namespace drape::render
