#include <drape/render/renderer.hpp>

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <stdexcept>
#include <string>

namespace drape::render {
namespace {

using Mat4 = Eigen::Matrix4f;

constexpr int kSamples = 4;  // MSAA: cloth edges and grid lines without stair steps

const char* const kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_grid;
uniform mat4 u_view_projection;
uniform mat4 u_light_view_projection;
out vec3 v_position;
out vec3 v_normal;
out vec2 v_grid;
out vec4 v_light;
void main() {
  v_position = a_position;
  v_normal = a_normal;
  v_grid = a_grid;
  v_light = u_light_view_projection * vec4(a_position, 1.0);
  gl_Position = u_view_projection * vec4(a_position, 1.0);
}
)";

// Compiled after a first line "#version 330 core" and "#define SOFT_SHADOWS 0 or 1".
const char* const kFragmentShader = R"(
in vec3 v_position;
in vec3 v_normal;
in vec2 v_grid;
in vec4 v_light;
uniform vec3 u_front;
uniform vec3 u_back;
uniform bool u_gridded;
uniform vec3 u_to_light;
uniform vec3 u_eye;
uniform sampler2DShadow u_shadow;
out vec4 o_colour;

// 3 x 3 percentage-closer filtering of the bilinearly compared shadow map: a soft edge instead of a
// hard one. Without SOFT_SHADOWS, the one bilinear comparison (a ninth of the texture reads).
float light_visibility(vec3 n) {
  vec3 p = v_light.xyz / v_light.w * 0.5 + 0.5;
  if (any(lessThan(p, vec3(0.0))) || any(greaterThan(p, vec3(1.0)))) return 1.0;
  float bias = 0.0004 + 0.0015 * (1.0 - abs(dot(n, u_to_light)));
#if SOFT_SHADOWS
  vec2 texel = 1.0 / vec2(textureSize(u_shadow, 0));
  float sum = 0.0;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j) sum += texture(u_shadow, vec3(p.xy + 1.5 * vec2(i, j) * texel, p.z - bias));
  return sum / 9.0;
#else
  return texture(u_shadow, vec3(p.xy, p.z - bias));
#endif
}

// Anti-aliased lines every `spacing` metres of the surface coordinates.
float grid_line(vec2 uv, float spacing, float width) {
  vec2 g = uv / spacing;
  vec2 d = abs(fract(g - 0.5) - 0.5) / max(fwidth(g), vec2(1e-6));
  return 1.0 - clamp(min(d.x, d.y) - width, 0.0, 1.0);
}

void main() {
  vec3 n = normalize(v_normal);
  vec3 base = gl_FrontFacing ? u_front : u_back;
  if (!gl_FrontFacing) n = -n;  // two-sided: the back face is lit from its own side
  if (u_gridded) base *= 1.0 - 0.15 * grid_line(v_grid, 0.1, 0.0) - 0.25 * grid_line(v_grid, 1.0, 0.5);
  float visibility = light_visibility(n);
  float diffuse = max(dot(n, u_to_light), 0.0) * visibility;
  float sky = 0.5 + 0.5 * n.y;  // hemispherical ambient: faces turned down are darker
  vec3 h = normalize(normalize(u_eye - v_position) + u_to_light);
  float specular = 0.12 * pow(max(dot(n, h), 0.0), 32.0) * visibility;
  vec3 c = base * (0.14 + 0.2 * sky + 0.72 * diffuse) + vec3(specular);
  o_colour = vec4(pow(c, vec3(1.0 / 2.2)), 1.0);
}
)";

const char* const kDepthVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_light_view_projection;
void main() { gl_Position = u_light_view_projection * vec4(a_position, 1.0); }
)";

const char* const kDepthFragmentShader = R"(#version 330 core
void main() {}
)";

// Overlays: unlit colour; lines and triangles pulled towards the eye by u_depth_bias (of clip w).
const char* const kOverlayVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec4 a_colour;
uniform mat4 u_view_projection;
uniform float u_depth_bias;
uniform float u_point_size;
out vec4 v_colour;
void main() {
  v_colour = a_colour;
  gl_Position = u_view_projection * vec4(a_position, 1.0);
  gl_Position.z -= u_depth_bias * gl_Position.w;
  gl_PointSize = u_point_size;
}
)";

const char* const kOverlayFragmentShader = R"(#version 330 core
in vec4 v_colour;
out vec4 o_colour;
void main() { o_colour = vec4(pow(v_colour.rgb, vec3(1.0 / 2.2)), v_colour.a); }
)";

GLuint compile(GLenum type, const char* source) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OpenGL: shader does not compile: ") + log);
  }
  return s;
}

GLuint link(const char* vertex, const char* fragment) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertex), fs = compile(GL_FRAGMENT_SHADER, fragment);
  const GLuint p = glCreateProgram();
  glAttachShader(p, vs);
  glAttachShader(p, fs);
  glLinkProgram(p);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OpenGL: program does not link: ") + log);
  }
  return p;
}

Mat4 look_at(const Vec3& eye, const Vec3& target, Vec3 up) {
  const Vec3 f = (target - eye).normalized();
  if (f.cross(up).norm() < 1e-4f) up = Vec3::UnitZ();  // looking straight down or up
  const Vec3 s = f.cross(up).normalized(), u = s.cross(f);
  Mat4 m = Mat4::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

Mat4 perspective(float fov_degrees, float aspect, float near, float far) {
  const float t = 1.0f / std::tan(0.5f * fov_degrees * std::numbers::pi_v<float> / 180.0f);
  Mat4 m = Mat4::Zero();
  m(0, 0) = t / aspect;
  m(1, 1) = t;
  m(2, 2) = (far + near) / (near - far);
  m(2, 3) = 2.0f * far * near / (near - far);
  m(3, 2) = -1.0f;
  return m;
}

Mat4 orthographic(float half, float near, float far) {
  Mat4 m = Mat4::Identity();
  m(0, 0) = m(1, 1) = 1.0f / half;
  m(2, 2) = -2.0f / (far - near);
  m(2, 3) = -(far + near) / (far - near);
  return m;
}

/// Describes interleaved float attributes of the given sizes, in order, to the bound vertex array
/// and array buffer (locations 0, 1, ...).
void interleaved_attributes(std::initializer_list<GLint> sizes) {
  GLsizei stride = 0;
  for (const GLint size : sizes) stride += size * static_cast<GLsizei>(sizeof(float));
  GLuint location = 0;
  std::size_t offset = 0;
  for (const GLint size : sizes) {
    glEnableVertexAttribArray(location);
    glVertexAttribPointer(location++, size, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offset));
    offset += static_cast<std::size_t>(size) * sizeof(float);
  }
}

/// An overlay batch on the GPU: interleaved position and colour (7 floats per vertex).
struct GpuBatch {
  GLuint vao = 0, vbo = 0;
  std::vector<float> data;  ///< staging, reused from draw to draw

  GpuBatch() {
    glGenVertexArrays(1, &vao);
    glGenBuffers(1, &vbo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    interleaved_attributes({3, 4});
    glBindVertexArray(0);
  }
  GpuBatch(const GpuBatch&) = delete;
  GpuBatch& operator=(const GpuBatch&) = delete;
  ~GpuBatch() {
    glDeleteBuffers(1, &vbo);
    glDeleteVertexArrays(1, &vao);
  }

  void draw(const Overlay::Batch& batch, GLenum mode) {
    if (batch.positions.empty()) return;
    data.clear();
    for (std::size_t i = 0; i < batch.positions.size(); ++i) {
      const Vec3& p = batch.positions[i];
      const Eigen::Vector4f& c = batch.colours[i];
      data.insert(data.end(), {p.x(), p.y(), p.z(), c.x(), c.y(), c.z(), c.w()});
    }
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(), GL_STREAM_DRAW);
    glDrawArrays(mode, 0, static_cast<GLsizei>(batch.positions.size()));
  }
};

/// A mesh on the GPU: interleaved position, normal, grid coordinate (8 floats per vertex).
struct GpuMesh {
  GLuint vao = 0, vbo = 0, ebo = 0;
  GLsizei indices = 0;
  bool gridded = false;

  GpuMesh() {
    glGenVertexArrays(1, &vao);
    glGenBuffers(1, &vbo);
    glGenBuffers(1, &ebo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo);
    interleaved_attributes({3, 3, 2});
    glBindVertexArray(0);
  }
  GpuMesh(GpuMesh&& o) noexcept : vao(o.vao), vbo(o.vbo), ebo(o.ebo), indices(o.indices), gridded(o.gridded) {
    o.vao = o.vbo = o.ebo = 0;
  }
  GpuMesh(const GpuMesh&) = delete;
  GpuMesh& operator=(const GpuMesh&) = delete;
  GpuMesh& operator=(GpuMesh&&) = delete;
  ~GpuMesh() {
    glDeleteBuffers(1, &ebo);
    glDeleteBuffers(1, &vbo);
    glDeleteVertexArrays(1, &vao);
  }

  void upload(std::span<const Vec3> positions, std::span<const Vec3> normals, std::span<const Vec2> grid,
              std::span<const Triangle> triangles, GLenum usage) {
    std::vector<float> data;
    data.reserve(positions.size() * 8);
    for (std::size_t i = 0; i < positions.size(); ++i) {
      data.insert(data.end(), {positions[i].x(), positions[i].y(), positions[i].z(), normals[i].x(), normals[i].y(),
                               normals[i].z()});
      data.insert(data.end(), {grid.empty() ? 0.0f : grid[i].x(), grid.empty() ? 0.0f : grid[i].y()});
    }
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);  // not part of the vertex array's state, unlike the index buffer
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(), usage);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(triangles.size() * sizeof(Triangle)),
                 triangles.data(), usage);
    glBindVertexArray(0);
    indices = static_cast<GLsizei>(3 * triangles.size());
  }

  void draw() const {
    glBindVertexArray(vao);
    glDrawElements(GL_TRIANGLES, indices, GL_UNSIGNED_INT, nullptr);
  }
};

}  // namespace

struct Renderer::Gl {
  GLuint shade = 0, depth = 0, overlay = 0;
  GLuint shadow_fbo = 0, shadow_texture = 0;
  GLuint msaa_fbo = 0, msaa_colour = 0, msaa_depth = 0;
  GLuint resolve_fbo = 0, resolve_colour = 0, resolve_depth = 0;  ///< also draw_scaled's target
  std::vector<GpuMesh> solids;
  GpuMesh cloth;
  GpuBatch overlay_triangles, overlay_lines, overlay_points, overlay_on_top;
  Mat4 light_view_projection = Mat4::Identity();
  Vec3 to_light = Vec3(0.35f, 1.0f, 0.45f).normalized();

  ~Gl() {
    glDeleteProgram(shade);
    glDeleteProgram(depth);
    glDeleteProgram(overlay);
    glDeleteFramebuffers(1, &shadow_fbo);
    glDeleteTextures(1, &shadow_texture);
    glDeleteFramebuffers(1, &msaa_fbo);
    glDeleteRenderbuffers(1, &msaa_colour);
    glDeleteRenderbuffers(1, &msaa_depth);
    glDeleteFramebuffers(1, &resolve_fbo);
    glDeleteRenderbuffers(1, &resolve_colour);
    glDeleteRenderbuffers(1, &resolve_depth);
  }

  GLint uniform(GLuint program, const char* name) const { return glGetUniformLocation(program, name); }
};

std::vector<DrawMesh> scene_meshes(const std::vector<Solid>& solids, const Aabb& bounds) {
  const float extent = 3.0f * std::max(bounds.radius(), 0.5f);
  std::vector<DrawMesh> meshes = tessellate(solids, bounds.center(), extent);
  if (!has_plane(solids)) meshes.push_back(ground_grid(bounds.center(), bounds.min.y() - 0.01f, extent));
  return meshes;
}

std::string renderer_name() {
  const auto* name = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return name ? name : "";
}

bool software_rendering() {
  const std::string renderer = renderer_name();
  for (const char* software : {"llvmpipe", "softpipe", "swrast", "Software Rasterizer"})
    if (renderer.find(software) != std::string::npos) return true;
  return false;
}

Renderer::Renderer(int width, int height, Palette palette, Quality quality)
    : gl_(std::make_unique<Gl>()), width_(width), height_(height), palette_(palette), quality_(quality) {
  Gl& g = *gl_;
  const std::string fragment = std::string("#version 330 core\n#define SOFT_SHADOWS ") +
                               (quality.soft_shadows ? "1" : "0") + kFragmentShader;
  g.shade = link(kVertexShader, fragment.c_str());
  g.depth = link(kDepthVertexShader, kDepthFragmentShader);
  g.overlay = link(kOverlayVertexShader, kOverlayFragmentShader);
  const int shadow_size = quality.shadow_size;

  glGenTextures(1, &g.shadow_texture);
  glBindTexture(GL_TEXTURE_2D, g.shadow_texture);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, shadow_size, shadow_size, 0, GL_DEPTH_COMPONENT, GL_FLOAT,
               nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  glGenFramebuffers(1, &g.shadow_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, g.shadow_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, g.shadow_texture, 0);
  glDrawBuffer(GL_NONE);
  glReadBuffer(GL_NONE);

  glGenRenderbuffers(1, &g.msaa_colour);
  glBindRenderbuffer(GL_RENDERBUFFER, g.msaa_colour);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, kSamples, GL_RGBA8, width, height);
  glGenRenderbuffers(1, &g.msaa_depth);
  glBindRenderbuffer(GL_RENDERBUFFER, g.msaa_depth);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, kSamples, GL_DEPTH_COMPONENT24, width, height);
  glGenFramebuffers(1, &g.msaa_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, g.msaa_fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, g.msaa_colour);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, g.msaa_depth);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("OpenGL: the multisampled framebuffer is incomplete");

  glGenRenderbuffers(1, &g.resolve_colour);
  glBindRenderbuffer(GL_RENDERBUFFER, g.resolve_colour);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glGenRenderbuffers(1, &g.resolve_depth);
  glBindRenderbuffer(GL_RENDERBUFFER, g.resolve_depth);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glGenFramebuffers(1, &g.resolve_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, g.resolve_fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, g.resolve_colour);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, g.resolve_depth);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("OpenGL: the offscreen framebuffer is incomplete");
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

Renderer::~Renderer() = default;

void Renderer::set_scene(const std::vector<DrawMesh>& meshes, const Aabb& bounds) {
  Gl& g = *gl_;
  g.solids.clear();
  g.solids.reserve(meshes.size());
  for (const DrawMesh& m : meshes) {
    g.solids.emplace_back().upload(m.positions, m.normals, m.grid_uv, m.triangles, GL_STATIC_DRAW);
    g.solids.back().gridded = m.gridded;
  }
  bounds_ = bounds;
  set_shadow_region(bounds);
}

void Renderer::set_shadow_region(const Aabb& bounds) {
  // The light looks at the region from `to_light`; its box holds the region's bounding sphere.
  const float r = 1.2f * std::max(bounds.radius(), 0.1f);
  const Vec3 c = bounds.center();
  gl_->light_view_projection = orthographic(r, 0.0f, 4.0f * r) * look_at(c + 2.0f * r * gl_->to_light, c, Vec3::UnitY());
}

void Renderer::draw(const ClothView& cloth, const Camera& camera, const Overlay* overlay) {
  draw_viewport(cloth, camera, overlay, width_, height_);
}

void Renderer::draw_viewport(const ClothView& cloth, const Camera& camera, const Overlay* overlay, int width,
                             int height) {
  Gl& g = *gl_;
  const std::vector<Vec3> normals = vertex_normals(cloth.positions, cloth.triangles);
  g.cloth.upload(cloth.positions, normals, {}, cloth.triangles, GL_STREAM_DRAW);

  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);  // the cloth is two-sided; closed solids lose nothing

  // Pass 1: depth from the light. Slope-scaled offset against shadow acne on grazing surfaces.
  glBindFramebuffer(GL_FRAMEBUFFER, g.shadow_fbo);
  glViewport(0, 0, quality_.shadow_size, quality_.shadow_size);
  glClear(GL_DEPTH_BUFFER_BIT);
  glUseProgram(g.depth);
  glUniformMatrix4fv(g.uniform(g.depth, "u_light_view_projection"), 1, GL_FALSE, g.light_view_projection.data());
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.5f, 2.0f);
  for (const GpuMesh& m : g.solids)
    if (!m.gridded) m.draw();  // the ground only receives shadows
  g.cloth.draw();
  glDisable(GL_POLYGON_OFFSET_FILL);

  // Pass 2: shaded colour into the caller's framebuffer.
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(target));
  glViewport(0, 0, width, height);
  glClearColor(std::pow(palette_.background.x(), 1 / 2.2f), std::pow(palette_.background.y(), 1 / 2.2f),
               std::pow(palette_.background.z(), 1 / 2.2f), 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  const float distance = (camera.eye - camera.target).norm();
  const float far = distance + 8.0f * std::max(bounds_.radius(), 0.5f);
  const Mat4 view_projection =
      perspective(camera.fov_degrees, static_cast<float>(width) / static_cast<float>(height), 0.01f * distance, far) *
      look_at(camera.eye, camera.target, camera.up);
  glUseProgram(g.shade);
  glUniformMatrix4fv(g.uniform(g.shade, "u_view_projection"), 1, GL_FALSE, view_projection.data());
  glUniformMatrix4fv(g.uniform(g.shade, "u_light_view_projection"), 1, GL_FALSE, g.light_view_projection.data());
  glUniform3fv(g.uniform(g.shade, "u_to_light"), 1, g.to_light.data());
  glUniform3fv(g.uniform(g.shade, "u_eye"), 1, camera.eye.data());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, g.shadow_texture);
  glUniform1i(g.uniform(g.shade, "u_shadow"), 0);
  const GLint front = g.uniform(g.shade, "u_front"), back = g.uniform(g.shade, "u_back"),
              gridded = g.uniform(g.shade, "u_gridded");
  // Front to back, roughly (the cloth, the solids, the ground last): the depth test then rejects
  // the hidden fragments before they are shaded, which a software rasterizer feels.
  glUniform3fv(front, 1, palette_.cloth_front.data());
  glUniform3fv(back, 1, palette_.cloth_back.data());
  glUniform1i(gridded, 0);
  g.cloth.draw();
  for (const bool ground : {false, true})
    for (const GpuMesh& m : g.solids) {
      if (m.gridded != ground) continue;
      const Vec3& colour = m.gridded ? palette_.ground : palette_.solid;
      glUniform3fv(front, 1, colour.data());
      glUniform3fv(back, 1, colour.data());
      glUniform1i(gridded, m.gridded ? 1 : 0);
      m.draw();
    }
  if (overlay && !overlay->empty()) draw_overlay(*overlay, view_projection);
  glBindVertexArray(0);
}

void Renderer::draw_overlay(const Overlay& overlay, const Eigen::Matrix4f& view_projection) {
  Gl& g = *gl_;
  glUseProgram(g.overlay);
  glUniformMatrix4fv(g.uniform(g.overlay, "u_view_projection"), 1, GL_FALSE, view_projection.data());
  glUniform1f(g.uniform(g.overlay, "u_point_size"), overlay.point_size);
  const GLint bias = g.uniform(g.overlay, "u_depth_bias");
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);  // translucent marks do not hide one another
  glUniform1f(bias, 2e-4f);
  g.overlay_triangles.draw(overlay.triangles, GL_TRIANGLES);
  glUniform1f(bias, 4e-4f);
  g.overlay_lines.draw(overlay.lines, GL_LINES);
  glEnable(GL_PROGRAM_POINT_SIZE);
  g.overlay_points.draw(overlay.points, GL_POINTS);
  glDisable(GL_DEPTH_TEST);
  g.overlay_on_top.draw(overlay.on_top, GL_POINTS);
  glDisable(GL_PROGRAM_POINT_SIZE);
  glEnable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
}

void Renderer::draw_scaled(const ClothView& cloth, const Camera& camera, const Overlay* overlay, float scale) {
  Gl& g = *gl_;
  const auto scaled = [scale](int size) {
    return std::clamp(static_cast<int>(std::lround(scale * static_cast<float>(size))), 1, size);
  };
  const int w = scaled(width_), h = scaled(height_);
  GLint target = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
  glBindFramebuffer(GL_FRAMEBUFFER, g.resolve_fbo);
  draw_viewport(cloth, camera, overlay, w, h);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, g.resolve_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(target));
  glBlitFramebuffer(0, 0, w, h, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(target));
  glViewport(0, 0, width_, height_);
}

Image Renderer::render(const ClothView& cloth, const Camera& camera, const Overlay* overlay) {
  Gl& g = *gl_;
  glBindFramebuffer(GL_FRAMEBUFFER, g.msaa_fbo);
  draw(cloth, camera, overlay);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, g.msaa_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, g.resolve_fbo);
  glBlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, g.resolve_fbo);
  Image image(width_, height_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  // OpenGL's rows run bottom to top; images run top to bottom.
  const std::size_t row = 4 * static_cast<std::size_t>(width_);
  for (int y = 0; y < height_ / 2; ++y)
    std::swap_ranges(image.pixel(0, y), image.pixel(0, y) + row, image.pixel(0, height_ - 1 - y));
  if (const GLenum error = glGetError(); error != GL_NO_ERROR)
    throw std::runtime_error("OpenGL: error " + std::to_string(error) + " while rendering");
  return image;
}

}  // namespace drape::render
