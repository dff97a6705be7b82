#include <drape/io/scene.hpp>

#include <drape/contact_response.hpp>
#include <drape/io/level_set.hpp>
#include <drape/io/mesh_io.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <tuple>
#include <utility>

#include <unistd.h>

namespace drape::io {

SceneError::SceneError(std::string file, std::string path, std::string message)
    : std::runtime_error(file + ": " + path + ": " + message),
      file_(std::move(file)),
      path_(std::move(path)),
      message_(std::move(message)) {}

SceneError::SceneError(std::string file, std::size_t line, std::size_t column, std::string message)
    : std::runtime_error(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + message),
      file_(std::move(file)),
      message_(std::move(message)),
      line_(line),
      column_(column) {}

namespace {

using nlohmann::json;
using Names = std::vector<std::string_view>;

constexpr std::string_view kRootPath = "(root)";
constexpr std::string_view kBuiltinSource = "<built-in>";

/// Paths are kept as `--set` spells them; "" is the document itself.
std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string show(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", x);
  return buffer;
}

std::string in_quotes(std::string_view text) {
  std::string out = "'";  // appended rather than "'" + ..., which trips GCC 12's -Wrestrict
  out.append(text);
  return out += '\'';
}

/// "1 solid", "3 solids"
std::string count_of(std::size_t n, std::string_view noun) {
  return std::to_string(n) + " " + std::string(noun) + (n == 1 ? "" : "s");
}

std::string listed(const Names& names) {
  std::string out;
  for (std::string_view name : names) out += (out.empty() ? "" : ", ") + std::string(name);
  return out;
}

/// Optimal string alignment distance: Levenshtein plus adjacent transpositions ("frictoin").
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[a.size()][b.size()];
}

/// The option nearest to `word`, if it is near enough to be a plausible typo.
std::optional<std::string_view> closest(std::string_view word, const Names& options) {
  std::optional<std::string_view> best;
  std::size_t best_distance = std::max<std::size_t>(1, word.size() / 3) + 1;
  for (std::string_view option : options) {
    const std::size_t distance = edit_distance(word, option);
    if (distance < best_distance) {
      best = option;
      best_distance = distance;
    }
  }
  return best;
}

/// "unknown WHAT 'value' (did you mean 'x'? valid: a, b, c)"
std::string unknown_choice(std::string_view what, std::string_view value, const Names& options) {
  const auto suggestion = closest(value, options);
  return "unknown " + std::string(what) + " " + in_quotes(value) + " (" +
         (suggestion ? "did you mean " + in_quotes(*suggestion) + "? " : "") + "valid: " + listed(options) + ")";
}

std::string describe(const json& value) {
  switch (value.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "boolean " + value.dump();
    case json::value_t::string: {
      const auto& text = value.get_ref<const std::string&>();
      return "string \"" + (text.size() > 40 ? text.substr(0, 40) + "..." : text) + "\"";
    }
    case json::value_t::array: return "array of " + count_of(value.size(), "item");
    case json::value_t::object: return "object";
    default: return "number " + value.dump();
  }
}

/// An admissible range of a number: low < x (strict) or low <= x, and x <= high.
struct Bound {
  double low = -std::numeric_limits<double>::infinity();
  bool strict = false;
  double high = std::numeric_limits<double>::infinity();
};
constexpr Bound any{};
constexpr Bound greater(double low) { return {low, true}; }
constexpr Bound at_least(double low) { return {low, false}; }
constexpr Bound between(double low, double high) { return {low, false, high}; }
constexpr std::nullopt_t required = std::nullopt;

/// Converts JSON values to settings; every failure is a SceneError naming `source` and the path.
class Checker {
 public:
  explicit Checker(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    throw SceneError(source_, path.empty() ? std::string(kRootPath) : path, message);
  }
  [[noreturn]] void expected(const std::string& path, std::string_view what, const json& value) const {
    fail(path, "expected " + std::string(what) + ", got " + describe(value));
  }

  void check_bound(const std::string& path, double x, const Bound& bound) const {
    if (bound.strict ? !(x > bound.low) : !(x >= bound.low))
      fail(path, "must be " + std::string(bound.strict ? "> " : ">= ") + show(bound.low) + ", got " + show(x));
    if (x > bound.high) fail(path, "must be <= " + show(bound.high) + ", got " + show(x));
  }

  double number(const json& value, const std::string& path, const Bound& bound = any) const {
    if (!value.is_number()) expected(path, "a number", value);
    const double x = value.get<double>();
    if (!std::isfinite(x)) fail(path, "must be finite, got " + show(x));
    check_bound(path, x, bound);
    return x;
  }

  float real(const json& value, const std::string& path, const Bound& bound = any) const {
    const double x = number(value, path, bound);
    if (std::abs(x) > std::numeric_limits<float>::max()) fail(path, "must be finite as a float, got " + show(x));
    return static_cast<float>(x);
  }

  int integer(const json& value, const std::string& path, const Bound& bound = any) const {
    if (!value.is_number()) expected(path, "an integer", value);
    const double x = value.get<double>();
    if (!std::isfinite(x)) fail(path, "must be finite, got " + show(x));
    if (x != std::floor(x)) expected(path, "an integer", value);
    check_bound(path, x, bound);
    if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max())
      fail(path, "must be at most " + std::to_string(std::numeric_limits<int>::max()) + " in magnitude, got " + show(x));
    return static_cast<int>(x);
  }

  bool boolean(const json& value, const std::string& path) const {
    if (!value.is_boolean()) expected(path, "true or false", value);
    return value.get<bool>();
  }

  std::string string(const json& value, const std::string& path) const {
    if (!value.is_string()) expected(path, "a string", value);
    return value.get<std::string>();
  }

  /// [x, y, z] with each component within `bound`.
  Vec3 vec3(const json& value, const std::string& path, const Bound& bound = any) const {
    if (!value.is_array() || value.size() != 3) expected(path, "an array of 3 numbers [x, y, z]", value);
    Vec3 v;
    for (int k = 0; k < 3; ++k) v[k] = real(value[static_cast<std::size_t>(k)], join(path, std::to_string(k)), bound);
    return v;
  }

  Vec2 vec2(const json& value, const std::string& path, const Bound& bound = any) const {
    if (!value.is_array() || value.size() != 2) expected(path, "an array of 2 numbers", value);
    return {real(value[0], join(path, "0"), bound), real(value[1], join(path, "1"), bound)};
  }

  /// A nonzero [x, y, z], normalised.
  Vec3 direction(const json& value, const std::string& path) const {
    const Vec3 v = vec3(value, path);
    const float length = v.norm();
    if (!(length > 0.0f) || !std::isfinite(length)) fail(path, "must be a nonzero, finite direction");
    return v / length;
  }

  /// [begin, end] with 0 <= begin < end (seconds).
  std::pair<double, double> interval(const json& value, const std::string& path) const {
    if (!value.is_array() || value.size() != 2) expected(path, "an array [begin, end]", value);
    const double begin = number(value[0], join(path, "0"), at_least(0.0));
    const double end = number(value[1], join(path, "1"), greater(begin));
    return {begin, end};
  }

 private:
  std::string source_;
};

const json& empty_object() {
  static const json empty = json::object();
  return empty;
}

/// One JSON object of the scene, read field by field.
class Object {
 public:
  Object(const Checker& check, const json& value, std::string path)
      : check_(check), value_(value), path_(std::move(path)) {
    if (!value_.is_object()) check_.expected(path_, "an object", value_);
  }

  const Checker& check() const { return check_; }
  std::string path(std::string_view key) const { return join(path_, key); }
  bool has(std::string_view key) const { return value_.contains(key); }
  const json* find(std::string_view key) const {
    const auto it = value_.find(key);
    return it == value_.end() ? nullptr : &*it;
  }
  const json& require(std::string_view key) const {
    if (const json* value = find(key)) return *value;
    missing(key);
  }
  /// The member object `key`, or an empty one when absent (every field of it has a default).
  Object member(std::string_view key) const {
    const json* value = find(key);
    return {check_, value ? *value : empty_object(), path(key)};
  }

  /// Refuses every field outside `allowed`. Fields in `elsewhere` are valid on other kinds of
  /// this object and get "does not apply to OWNER" instead of a spelling hint.
  void allow(const Names& allowed, const Names& elsewhere = {}, std::string_view owner = {}) const {
    for (const auto& item : value_.items()) {
      const std::string& key = item.key();
      if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
      if (std::find(elsewhere.begin(), elsewhere.end(), key) != elsewhere.end())
        check_.fail(path(key), "field " + in_quotes(key) + " does not apply to " + std::string(owner));
      const auto suggestion = closest(key, allowed);
      check_.fail(path(key), "unknown field " + in_quotes(key) +
                                 (suggestion ? " (did you mean " + in_quotes(*suggestion) + "?)"
                                             : " (valid fields: " + listed(allowed) + ")"));
    }
  }

  double number(std::string_view key, std::optional<double> fallback, const Bound& bound = any) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.number(v, p, bound); });
  }
  float real(std::string_view key, std::optional<float> fallback, const Bound& bound = any) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.real(v, p, bound); });
  }
  int integer(std::string_view key, std::optional<int> fallback, const Bound& bound = any) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.integer(v, p, bound); });
  }
  bool boolean(std::string_view key, bool fallback) const {
    return get(key, std::optional(fallback), [&](const json& v, const std::string& p) { return check_.boolean(v, p); });
  }
  std::string string(std::string_view key, std::optional<std::string> fallback) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.string(v, p); });
  }
  Vec3 vec3(std::string_view key, std::optional<Vec3> fallback, const Bound& bound = any) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.vec3(v, p, bound); });
  }
  Vec2 vec2(std::string_view key, std::optional<Vec2> fallback, const Bound& bound = any) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.vec2(v, p, bound); });
  }
  Vec3 direction(std::string_view key, std::optional<Vec3> fallback) const {
    return get(key, fallback, [&](const json& v, const std::string& p) { return check_.direction(v, p); });
  }
  std::pair<double, double> interval(std::string_view key, std::pair<double, double> fallback) const {
    return get(key, std::optional(fallback), [&](const json& v, const std::string& p) { return check_.interval(v, p); });
  }

  /// {"axis": [x, y, z], "degrees": d}; the identity when absent.
  Quat rotation(std::string_view key) const {
    if (!has(key)) return Quat::Identity();
    const Object r = member(key);
    r.allow({"axis", "degrees"});
    const Vec3 axis = r.vec3("axis", required);
    if (axis.squaredNorm() == 0.0f) check_.fail(r.path("axis"), "must be nonzero");
    return axis_angle_degrees(axis, r.real("degrees", required));
  }

  /// A string out of `options`; `what` names the kind in the message ("solid type").
  std::string choice(std::string_view key, std::optional<std::string> fallback, const Names& options,
                     std::string_view what) const {
    std::string value = string(key, std::move(fallback));
    if (std::find(options.begin(), options.end(), value) == options.end())
      check_.fail(path(key), unknown_choice(what, value, options));
    return value;
  }

 private:
  template <class T, class Read>
  T get(std::string_view key, const std::optional<T>& fallback, Read&& read) const {
    if (const json* value = find(key)) return read(*value, path(key));
    if (!fallback) missing(key);
    return *fallback;
  }
  [[noreturn]] void missing(std::string_view key) const {
    check_.fail(path(key), "missing required field " + in_quotes(key));
  }

  const Checker& check_;
  const json& value_;
  std::string path_;
};

Names concat(Names a, const Names& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// ---- solids ----

struct SolidType {
  std::string_view name;
  Names fields;
};
const std::vector<SolidType>& solid_types() {
  static const std::vector<SolidType> types = {
      {"plane", {"normal", "offset"}},
      {"sphere", {"radius"}},
      {"box", {"size"}},
      {"rounded_box", {"size", "radius"}},
      {"capsule", {"radius", "length"}},
      {"cylinder", {"radius", "height"}},
      {"torus", {"major_radius", "minor_radius"}},
      {"union", {"children"}},
      {"mesh", {"file", "fit", "voxel", "band", "sign", "thickness", "holes"}},
  };
  return types;
}
const Names kShapeFields = {"type", "translation", "rotation", "scale"};
const Names kSolidOnlyFields = {"name", "friction", "velocity", "angular_velocity", "keyframes"};

Names solid_type_names() {
  Names names;
  for (const SolidType& t : solid_types()) names.push_back(t.name);
  return names;
}

/// Reads the type and refuses the fields that type does not have.
std::string read_shape_type(const Object& o, const Names& extra_fields) {
  const std::string type = o.choice("type", required, solid_type_names(), "solid type");
  Names own, others;
  for (const SolidType& t : solid_types()) {
    Names& target = t.name == type ? own : others;
    target.insert(target.end(), t.fields.begin(), t.fields.end());
  }
  o.allow(concat(concat(kShapeFields, extra_fields), own), others, "a " + type);
  return type;
}

/// What reading a mesh solid needs beyond its own fields.
struct SolidContext {
  std::filesystem::path base_dir;  ///< relative files are taken from here
  std::vector<std::string>& notes;  ///< Scene::notes
};

Shape read_shape(const Object& o, const std::string& type, const SolidContext& context);

Union read_union(const Object& o, const SolidContext& context) {
  const json& children = o.require("children");
  if (!children.is_array() || children.empty()) o.check().expected(o.path("children"), "a non-empty array of solids", children);
  Union u;
  for (std::size_t k = 0; k < children.size(); ++k) {
    const Object child(o.check(), children[k], join(o.path("children"), std::to_string(k)));
    for (std::string_view key : kSolidOnlyFields)
      if (child.has(key))
        o.check().fail(child.path(key), in_quotes(key) + " belongs to the top-level solid, not to a union child");
    u.children.push_back(read_shape(child, read_shape_type(child, {}), context));
  }
  return u;
}

/// A mesh's level set needs a voxel count across it that fits in memory.
constexpr float kMaxVoxelsAcross = 4096.0f;
constexpr float kDefaultVoxelsAcross = 128.0f;

std::string megabytes(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

/// Where a level set came from, for Scene::notes.
std::string level_set_note(const LevelSetResult& r) {
  char text[160];
  std::snprintf(text, sizeof text, "voxel %.3g m, %zu voxels, %s", static_cast<double>(r.level_set.grid->voxel()),
                r.active_voxels, megabytes(r.sampler_bytes).c_str());
  std::string note = text;
  if (r.from_cache) return note + ", read from the cache " + r.cache_file.string();
  std::snprintf(text, sizeof text, ", built in %.2f s", r.build_seconds);
  note += text;
  return note + (r.cache_file.empty() ? "" : ", cached as " + r.cache_file.string());
}

/// A `.vdb` level set as it is: only placed. A transform's uniform scale is exact for a distance.
LevelSet read_vdb_solid(const Object& o, const std::filesystem::path& file, const SolidContext& context) {
  for (std::string_view key : {"fit", "voxel", "band", "sign", "thickness", "holes"})
    if (o.has(key)) o.check().fail(o.path(key), "field " + in_quotes(key) + " does not apply to a .vdb level set (it is built already)");
  try {
    const LevelSetResult r = read_level_set(file);
    context.notes.push_back(o.path("file") + ": " + file.string() + ": level set, " + level_set_note(r));
    return r.level_set;
  } catch (const MeshError& e) {
    o.check().fail(o.path("file"), std::string("cannot load the level set: ") + e.what());
  }
}

/// A triangle mesh solid: read, checked for holes, fitted, and its level set built (or cached).
/// The fit and scale are built into the level set, so its voxels are metres; `transform` keeps
/// the rotation and translation (moving it needs no rebuild), with the fit's rest height applied.
LevelSet read_mesh_solid(const Object& o, Transform& transform, const SolidContext& context) {
  const std::filesystem::path file = context.base_dir / o.string("file", required);
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  if (extension == ".vdb") return read_vdb_solid(o, file, context);

  SolidMesh mesh;
  try {
    mesh = read_solid_mesh(file);
  } catch (const MeshError& e) {
    o.check().fail(o.path("file"), std::string("cannot load the mesh: ") + e.what());
  }
  LevelSetSpec spec;
  spec.sign = o.choice("sign", "signed", {"signed", "unsigned"}, "sign mode") == "signed" ? SignMode::Signed
                                                                                          : SignMode::Unsigned;
  if (spec.sign == SignMode::Unsigned)
    spec.thickness = o.real("thickness", required, greater(0.0));
  else if (o.has("thickness"))
    o.check().fail(o.path("thickness"), "field 'thickness' applies to \"sign\": \"unsigned\" (a thin shell) only");
  const bool fill = o.choice("holes", "refuse", {"refuse", "fill"}, "hole handling") == "fill";

  std::string note;
  try {
    note = o.path("file") + ": " + file.string() + ": " + check_closed(mesh, file, spec.sign, fill);
  } catch (const OpenMeshError& e) {
    o.check().fail(o.path("file"), std::string(e.what()) +
                                       "; set \"holes\": \"fill\" to cap the holes, or \"sign\": \"unsigned\" "
                                       "with a \"thickness\" to make it a thin shell");
  }

  const Bounds bounds = bounds_of(mesh.positions);
  float scale = transform.scale;
  Vec3 centre = Vec3::Zero();
  std::optional<float> rest_on;
  if (o.has("fit")) {
    if (o.has("scale")) o.check().fail(o.path("fit"), "give either 'scale' or 'fit', not both");
    const Object fit = o.member("fit");
    fit.allow({"size", "rest_on"});
    centre = bounds.center();
    if (fit.has("size")) scale = fit.real("size", required, greater(0.0)) / bounds.size().maxCoeff();
    if (fit.has("rest_on")) rest_on = fit.real("rest_on", required);
  }
  for (Vec3& p : mesh.positions) p = scale * (p - centre);
  transform.scale = 1.0f;
  if (rest_on) {
    float lowest = std::numeric_limits<float>::max();
    for (const Vec3& p : mesh.positions) lowest = std::min(lowest, (transform.rotation * p).y());
    transform.translation.y() = *rest_on - lowest;
  }

  const float extent = scale * bounds.size().maxCoeff();
  spec.voxel = o.real("voxel", extent / kDefaultVoxelsAcross, greater(0.0));
  if (extent / spec.voxel > kMaxVoxelsAcross)
    o.check().fail(o.path("voxel"), "is too fine: " + show(extent / spec.voxel) + " voxels across the mesh (at most " +
                                        show(kMaxVoxelsAcross) + ")");
  spec.band_voxels = o.real("band", spec.band_voxels, at_least(2.0));
  const LevelSetResult r = cached_level_set(mesh, spec, default_cache_dir());
  context.notes.push_back(note + "; level set " + level_set_note(r));
  LevelSet solid = r.level_set;
  solid.surface = std::make_shared<const SurfaceMesh>(SurfaceMesh{std::move(mesh.positions), std::move(mesh.triangles)});
  return solid;
}

Shape read_shape(const Object& o, const std::string& type, const SolidContext& context) {
  Shape shape;
  shape.transform.translation = o.vec3("translation", Vec3::Zero());
  shape.transform.rotation = o.rotation("rotation");
  shape.transform.scale = o.real("scale", 1.0f, greater(0.0));
  const Bound length = greater(0.0);
  if (type == "plane") {
    shape.geometry = Plane{o.direction("normal", Vec3::UnitY()), o.real("offset", 0.0f)};
  } else if (type == "sphere") {
    shape.geometry = Sphere{o.real("radius", required, length)};
  } else if (type == "box") {
    shape.geometry = Box{0.5f * o.vec3("size", required, length)};
  } else if (type == "rounded_box") {
    const Vec3 half = 0.5f * o.vec3("size", required, length);
    const float radius = o.real("radius", required, at_least(0.0));
    // Compared in float: halving is exact there, so radius == size / 2 passes whatever the rounding.
    if (radius > half.minCoeff())
      o.check().fail(o.path("radius"), "must be <= half the smallest size (" + show(half.minCoeff()) + "), got " +
                                           show(radius));
    shape.geometry = RoundedBox{half, radius};
  } else if (type == "capsule") {
    shape.geometry = Capsule{o.real("radius", required, length), 0.5f * o.real("length", required, at_least(0.0))};
  } else if (type == "cylinder") {
    shape.geometry = Cylinder{o.real("radius", required, length), 0.5f * o.real("height", required, length)};
  } else if (type == "torus") {
    shape.geometry = Torus{o.real("major_radius", required, length), o.real("minor_radius", required, length)};
  } else if (type == "mesh") {
    shape.geometry = read_mesh_solid(o, shape.transform, context);
  } else {
    shape.geometry = read_union(o, context);
  }
  return shape;
}

/// Kinematic motion: constant velocities (angular in degrees per second) or keyframes.
Motion read_motion(const Object& o) {
  Motion m;
  if (!o.has("keyframes")) {
    m.velocity = o.vec3("velocity", Vec3::Zero());
    m.angular_velocity = o.vec3("angular_velocity", Vec3::Zero()) * (3.14159265358979f / 180.0f);
    return m;
  }
  for (std::string_view key : {"velocity", "angular_velocity"})
    if (o.has(key)) o.check().fail(o.path(key), "give either 'keyframes' or '" + std::string(key) + "', not both");
  const json& list = o.require("keyframes");
  if (!list.is_array() || list.empty()) o.check().expected(o.path("keyframes"), "a non-empty array of keyframes", list);
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Object key(o.check(), list[k], join(o.path("keyframes"), std::to_string(k)));
    key.allow({"time", "translation", "rotation"});
    Keyframe frame;
    frame.time = key.number("time", required, at_least(0.0));
    if (!m.keyframes.empty() && !(frame.time > m.keyframes.back().time))
      o.check().fail(key.path("time"), "must be later than the keyframe before (" + show(m.keyframes.back().time) +
                                           " s), got " + show(frame.time));
    frame.translation = key.vec3("translation", Vec3::Zero());
    frame.rotation = key.rotation("rotation");
    m.keyframes.push_back(frame);
  }
  return m;
}

std::vector<Solid> read_solids(const Object& root, const SolidContext& context) {
  const json* list = root.find("solids");
  if (!list) return {};
  if (!list->is_array()) root.check().expected(root.path("solids"), "an array of solids", *list);
  std::vector<Solid> solids;
  for (std::size_t k = 0; k < list->size(); ++k) {
    const Object o(root.check(), (*list)[k], join(root.path("solids"), std::to_string(k)));
    const std::string type = read_shape_type(o, kSolidOnlyFields);
    Solid solid;
    solid.name = o.string("name", type + "#" + std::to_string(k));
    solid.friction = o.real("friction", 0.0f, at_least(0.0));
    solid.shape = read_shape(o, type, context);
    solid.motion = read_motion(o);
    solids.push_back(std::move(solid));
  }
  return solids;
}

// ---- cloth ----

const Names kClothFields = {"type",     "translation",        "rotation",        "total_mass", "density",
                            "velocity", "stretch_compliance", "bend_compliance", "pins",       "above"};
const Names kGridFields = {"size", "resolution"};
const Names kMeshFields = {"file", "scale"};
/// make_grid indexes vertices with int; this keeps columns x rows far inside that range.
constexpr int kMaxResolution = 16384;

/// About how many bytes a run of a cloth of this size needs: mesh and state, topology and its
/// colouring scratch, the stepper's scratch and hierarchy, one contact slot per element and solid,
/// the metrics.
double run_bytes(double vertices, double triangles, double solids) {
  const double edges = 1.5 * triangles;  // each triangle has three edges, most shared by two
  const double contact = solids * sizeof(Contact);
  const double colouring = 2 * sizeof(std::vector<bool>) + 2 * 16.0;  // two bit rows per vertex, heap blocks
  const double per_vertex = 7 * sizeof(Vec3) + 4 * sizeof(float) + 2 * sizeof(double) + sizeof(VertexCorrection) +
                            4 * sizeof(std::size_t) + colouring + contact;
  const double per_triangle = 2 * sizeof(Triangle) + 3 * sizeof(Incidence) + contact;
  const double hash_entry = 2 * sizeof(void*) + sizeof(std::uint64_t) + 3 * sizeof(Index);  // build_topology's edge map
  const double per_edge = sizeof(Edge) + 2 * sizeof(DistanceConstraint) + 2 * sizeof(float) + 2 * sizeof(Incidence) +
                          hash_entry + contact;
  // The stable response's hierarchy (hierarchy.hpp): its levels come to about 80 bytes per fine
  // vertex and its scratch to 20; building it takes an edge map and a colouring like the topology's.
  const double hierarchy = vertices * (100.0 + colouring) + edges * hash_entry;
  return vertices * per_vertex + triangles * per_triangle + edges * per_edge + hierarchy;
}

/// Three digits: the need is an estimate, and the machine's memory is for comparison with it.
std::string gibibytes(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g GiB", bytes / (1024.0 * 1024.0 * 1024.0));
  return text;
}

/// Refuses a cloth that would not fit in this machine's memory, before anything is allocated.
void check_memory(const Object& o, const std::string& path, const GridSpec& spec, std::size_t solids) {
  const double columns = spec.columns, rows = spec.rows;
  const double needed = run_bytes(columns * rows, 2 * (columns - 1) * (rows - 1), static_cast<double>(solids));
  const double physical = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGE_SIZE));
  if (physical > 0 && needed > physical)
    o.check().fail(path, "a " + std::to_string(spec.columns) + " x " + std::to_string(spec.rows) + " grid needs about " +
                             gibibytes(needed) + " of memory to simulate; this machine has " + gibibytes(physical));
}

GridSpec read_grid(const Object& o, std::size_t solids) {
  GridSpec spec;
  spec.size = o.vec2("size", spec.size, greater(0.0));
  if (const json* resolution = o.find("resolution")) {
    const std::string path = o.path("resolution");
    const Bound bound = between(2.0, kMaxResolution);
    if (resolution->is_array() && resolution->size() == 2) {
      spec.columns = o.check().integer((*resolution)[0], join(path, "0"), bound);
      spec.rows = o.check().integer((*resolution)[1], join(path, "1"), bound);
    } else if (resolution->is_number()) {
      spec.columns = spec.rows = o.check().integer(*resolution, path, bound);
    } else {
      o.check().expected(path, "an integer N or [columns, rows]", *resolution);
    }
    check_memory(o, path, spec, solids);
  }
  return spec;
}

ClothMesh read_mesh_cloth(const Object& o, const std::filesystem::path& base_dir, std::vector<std::string>& warnings) {
  const std::string file = o.string("file", required);
  const float scale = o.real("scale", 1.0f, greater(0.0));
  ClothMesh mesh;
  try {
    mesh = read_obj(base_dir / file, &warnings);
  } catch (const MeshError& e) {
    o.check().fail(o.path("file"), std::string("cannot load the mesh: ") + e.what());
  }
  for (Vec3& p : mesh.positions) p *= scale;
  return mesh;
}

std::vector<Index> read_pins(const Object& o, const ClothMesh& mesh) {
  const json* list = o.find("pins");
  if (!list) return {};
  const std::string path = o.path("pins");
  if (!list->is_array()) o.check().expected(path, "an array of vertex indices and region names", *list);
  const std::size_t count = mesh.positions.size();
  std::vector<Index> pins;
  for (std::size_t k = 0; k < list->size(); ++k) {
    const json& item = (*list)[k];
    const std::string item_path = join(path, std::to_string(k));
    if (item.is_string()) {
      try {
        const std::vector<Index> region = grid_region(mesh, item.get<std::string>());
        pins.insert(pins.end(), region.begin(), region.end());
      } catch (const std::invalid_argument& e) {
        o.check().fail(item_path, e.what());
      }
    } else if (item.is_number()) {
      const int index = o.check().integer(item, item_path, at_least(0.0));
      if (static_cast<std::size_t>(index) >= count)
        o.check().fail(item_path, "vertex " + std::to_string(index) + " does not exist (the cloth has " +
                                      std::to_string(count) + " vertices)");
      pins.push_back(static_cast<Index>(index));
    } else {
      o.check().expected(item_path, "a vertex index or a region name", item);
    }
  }
  std::sort(pins.begin(), pins.end());
  pins.erase(std::unique(pins.begin(), pins.end()), pins.end());
  return pins;
}

/// cloth.above: the cloth's height given from the top of a mesh solid, as SCENES.md places the
/// `mesh` scene's sheet (0.3 m above the mesh's top, whichever mesh is named).
struct ClothAbove {
  std::string solid;
  float gap = 0.0f;
  std::string path;  ///< of the field, for errors
};

std::optional<ClothAbove> read_cloth(const Object& root, const std::filesystem::path& base_dir, Scene& scene) {
  const Object o = root.member("cloth");
  const bool grid = o.choice("type", "grid", {"grid", "mesh"}, "cloth type") == "grid";
  o.allow(concat(kClothFields, grid ? kGridFields : kMeshFields), grid ? kMeshFields : kGridFields,
          grid ? "a grid cloth" : "a mesh cloth");
  const Vec3 translation = o.vec3("translation", Vec3::Zero());
  std::optional<ClothAbove> above;
  if (o.has("above")) {
    const Object a = o.member("above");
    a.allow({"solid", "gap"});
    above = ClothAbove{a.string("solid", required), a.real("gap", required, at_least(0.0)), o.path("above")};
    if (translation.y() != 0.0f)
      o.check().fail(o.path("translation"), "its y and 'above' both give the cloth's height: leave one out");
  }
  const Quat rotation = o.rotation("rotation");
  if (grid) {
    const json* solids = root.find("solids");
    GridSpec spec = read_grid(o, solids && solids->is_array() ? solids->size() : 0);
    spec.center = translation;
    spec.rotation = rotation;
    scene.cloth = make_grid(spec);
  } else {
    scene.cloth = read_mesh_cloth(o, base_dir, scene.warnings);
    for (Vec3& p : scene.cloth.positions) p = translation + rotation * p;
  }

  if (o.has("total_mass") && o.has("density"))
    o.check().fail(o.path("density"), "give either 'total_mass' or 'density', not both");
  // The solver's multipliers and the hierarchy's sums grow with the mass: near float's 3e38 they
  // overflow (a 1e38 kg sheet went non-finite), so a cloth weighs at most a million tonnes.
  constexpr Bound kMass{0.0, true, 1e9};
  if (o.has("density"))
    scene.mass = {MassSpec::Kind::AreaDensity, o.real("density", required, kMass)};
  else
    scene.mass = {MassSpec::Kind::TotalMass, o.real("total_mass", MassSpec{}.value, kMass)};
  scene.initial_velocity = o.vec3("velocity", Vec3::Zero());
  scene.step.stretch_compliance = o.real("stretch_compliance", scene.step.stretch_compliance, at_least(0.0));
  scene.step.bend_compliance = o.real("bend_compliance", scene.step.bend_compliance, at_least(0.0));
  scene.pins = read_pins(o, scene.cloth);
  return above;
}

/// Lifts the cloth so that its lowest point is `gap` above the highest vertex of the named mesh solid.
void place_above(const Checker& check, const ClothAbove& above, Scene& scene) {
  const auto solid = std::find_if(scene.solids.begin(), scene.solids.end(),
                                  [&](const Solid& s) { return s.name == above.solid; });
  if (solid == scene.solids.end()) {
    Names names;
    for (const Solid& s : scene.solids) names.push_back(s.name);
    check.fail(join(above.path, "solid"), "no solid is named " + in_quotes(above.solid) +
                                              (names.empty() ? " (the scene has no solids)"
                                                             : " (the solids: " + listed(names) + ")"));
  }
  const LevelSet* mesh = std::get_if<LevelSet>(&solid->shape.geometry);
  if (!mesh || !mesh->surface || mesh->surface->positions.empty())
    check.fail(join(above.path, "solid"), in_quotes(above.solid) +
                                              " has no triangles to measure from (a primitive, or a level set read "
                                              "from a .vdb file): 'above' needs a mesh solid; give the height by "
                                              "'translation' instead");
  float top = std::numeric_limits<float>::lowest();
  for (const Vec3& p : mesh->surface->positions) top = std::max(top, solid->shape.transform.to_world(p).y());
  const float lift = top + above.gap - bounds_of(scene.cloth.positions).lower.y();
  for (Vec3& p : scene.cloth.positions) p.y() += lift;
}

// ---- the other sections ----

ContactSettings read_contact(const Object& root) {
  const Object o = root.member("contact");
  o.allow({"thickness", "descent_iterations", "descent_step", "descent_tolerance", "faces", "edges", "vertices",
           "closed_form", "warm_start"});
  ContactSettings c;
  c.thickness = o.real("thickness", c.thickness, at_least(0.0));
  c.descent_iterations = o.integer("descent_iterations", c.descent_iterations, at_least(0.0));
  c.descent_step = o.real("descent_step", c.descent_step, greater(0.0));
  c.descent_tolerance = o.real("descent_tolerance", c.descent_tolerance, greater(0.0));
  c.faces = o.boolean("faces", c.faces);
  c.edges = o.boolean("edges", c.edges);
  c.vertices = o.boolean("vertices", c.vertices);
  c.closed_form = o.boolean("closed_form", c.closed_form);
  c.warm_start = o.boolean("warm_start", c.warm_start);
  return c;
}

/// A contact offset thicker than the cloth's edges is coarser than the cloth resting on it: the
/// offset surfaces of neighbouring faces, edges and vertices overlap and push the sheet apart.
void check_thickness(const Object& root, const ClothMesh& cloth, float thickness) {
  float shortest = std::numeric_limits<float>::infinity();
  for (const Triangle& t : cloth.triangles)
    for (std::size_t k = 0; k < 3; ++k)
      shortest = std::min(shortest, (cloth.positions[t[k]] - cloth.positions[t[(k + 1) % 3]]).norm());
  if (thickness > shortest)
    root.check().fail(join("contact", "thickness"), "must be <= the cloth's shortest edge (" + show(shortest) +
                                                        " m), got " + show(thickness));
}

Guards read_guards(const Object& root) {
  const Object o = root.member("guards");
  o.allow({"max_speed", "max_strain"});
  Guards g;
  g.max_speed = o.real("max_speed", g.max_speed, greater(0.0));
  g.max_strain = o.real("max_strain", g.max_strain, greater(0.0));
  return g;
}

MetricsConfig read_metrics(const Object& root, std::size_t solid_count) {
  const Object o = root.member("metrics");
  o.allow({"penetration_after", "window", "contact_band", "slide_window", "slide_direction", "slide_solid"});
  MetricsConfig m;
  m.penetration_after = o.number("penetration_after", m.penetration_after, at_least(0.0));
  std::tie(m.window_begin, m.window_end) = o.interval("window", {m.window_begin, m.window_end});
  m.contact_band = o.real("contact_band", m.contact_band, greater(0.0));
  std::tie(m.slide_begin, m.slide_end) = o.interval("slide_window", {m.slide_begin, m.slide_end});
  if (o.has("slide_direction")) m.slide_direction = o.direction("slide_direction", required);
  if (m.slide_direction || o.has("slide_solid")) {
    const int solid = o.integer("slide_solid", 0, at_least(0.0));
    if (static_cast<std::size_t>(solid) >= solid_count)
      o.check().fail(o.path("slide_solid"), "solid " + std::to_string(solid) + " does not exist (the scene has " +
                                                count_of(solid_count, "solid") + ")");
    m.slide_solid = static_cast<std::size_t>(solid);
  }
  return m;
}

OutputSettings read_output(const Object& root) {
  const Object o = root.member("output");
  o.allow({"format", "every"});
  OutputSettings out;
  out.format = o.choice("format", out.format, {"obj", "ply"}, "output format");
  out.every = o.integer("every", out.every, at_least(1.0));
  return out;
}

ResponseMethod read_method(const Object& root, ResponseMethod fallback) {
  if (!root.has("method")) return fallback;
  const std::string name = root.string("method", required);
  const std::optional<ResponseMethod> method = parse_response_method(name);
  if (!method) {
    Names names;
    for (ResponseMethod m : all_response_methods()) names.emplace_back(to_string(m));
    root.check().fail(root.path("method"), unknown_choice("method", name, names));
  }
  return *method;
}

/// A field that is "auto" (also when absent: `automatic`) or what `read(value, path)` takes from
/// a number, described as `what` in errors.
template <class T, class Read>
T read_auto(const Object& root, std::string_view key, T automatic, std::string_view what, Read&& read) {
  const json* value = root.find(key);
  if (!value) return automatic;
  const std::string path = root.path(key);
  const std::string expected = "\"auto\" or " + std::string(what);
  if (value->is_string()) {
    if (value->get_ref<const std::string&>() != "auto") root.check().expected(path, expected, *value);
    return automatic;
  }
  if (!value->is_number()) root.check().expected(path, expected, *value);
  return read(*value, path);
}

/// "hierarchy_levels": "auto" (the default: every level for stable, none for the others) or 0..16.
int read_hierarchy_levels(const Object& root) {
  return read_auto(root, "hierarchy_levels", StepSettings::kHierarchyAuto, "an integer",
                   [&](const json& v, const std::string& path) {
                     return root.check().integer(v, path, between(0.0, StepSettings::kHierarchyAll));
                   });
}

/// A number >= least under `key`, or "auto" (the default) for `automatic`, which the method resolves
/// (StepSettings' *_in_use).
float read_auto_number(const Object& root, std::string_view key, float automatic, double least) {
  return read_auto(root, key, automatic, "a number",
                   [&](const json& v, const std::string& path) { return root.check().real(v, path, at_least(least)); });
}

/// Scene::frames from "frames", or from "duration" (default 3 s) in whole time steps.
int read_frames(const Object& root, float time_step) {
  if (root.has("frames") && root.has("duration"))
    root.check().fail(root.path("frames"), "give either 'duration' or 'frames', not both");
  if (root.has("frames")) return root.integer("frames", required, at_least(1.0));
  const double duration = root.number("duration", 3.0, greater(0.0));
  const double frames = std::round(duration / static_cast<double>(time_step));
  if (frames < 1.0) root.check().fail(root.path("duration"), "is shorter than one time step (" + show(time_step) + " s)");
  if (frames > std::numeric_limits<int>::max()) root.check().fail(root.path("duration"), "is too many time steps");
  return static_cast<int>(frames);
}

// ---- documents ----

std::string read_text(const std::filesystem::path& file) {
  const Checker check(file.string());
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    check.fail("", std::filesystem::exists(file, ec) ? "not a regular file" : "no such file");
  std::ifstream in(file, std::ios::binary);
  if (!in) check.fail("", "cannot open the file");
  std::ostringstream text;  // an empty file leaves text failed: the JSON parser reports it
  text << in.rdbuf();
  return std::move(text).str();
}

/// Replays a document that json::parse refused for a number beyond double range (nlohmann throws
/// out_of_range 406 without a position), to find that number's dotted path.
class OverflowLocator : public json::json_sax_t {
 public:
  std::string path() const {
    std::string out;
    for (const Frame& f : frames_) out = join(out, f.in_object ? f.key : std::to_string(f.index));
    return out;
  }
  const std::string& token() const { return token_; }

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(json::number_integer_t) override { return value(); }
  bool number_unsigned(json::number_unsigned_t) override { return value(); }
  bool number_float(json::number_float_t, const json::string_t&) override { return value(); }
  bool string(json::string_t&) override { return value(); }
  bool binary(json::binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(true); }
  bool key(json::string_t& key) override {
    frames_.back().key = key;
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(false); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string& last_token, const json::exception&) override {
    token_ = last_token;
    return false;
  }

 private:
  struct Frame {
    bool in_object;
    std::string key;
    std::size_t index = 0;
  };
  bool value() {  // one more item done in the enclosing array
    if (!frames_.empty() && !frames_.back().in_object) ++frames_.back().index;
    return true;
  }
  bool open(bool object) {
    frames_.push_back({object, {}});
    return true;
  }
  bool close() {
    frames_.pop_back();
    return value();
  }
  std::vector<Frame> frames_;
  std::string token_;
};

/// JSON text to a document. A number too large for a double is refused as a value ("must be finite",
/// at its path below `path`); other faults are the caller's, as json::parse_error.
json parse_values(std::string_view text, const std::string& source, const std::string& path) {
  try {
    return json::parse(text);
  } catch (const json::out_of_range&) {
    OverflowLocator where;
    json::sax_parse(text, &where);
    const std::string inner = where.path();
    Checker(source).fail(inner.empty() ? path : join(path, inner),
                         "must be finite, got " + where.token() + " (beyond double range)");
  }
}

json parse_json(std::string_view text, const std::string& source) {
  try {
    return parse_values(text, source, "");
  } catch (const json::parse_error& e) {
    // e.byte is the 1-based offset of the character the parser stopped at.
    const std::size_t offset = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    const std::size_t line_start = offset == 0 ? 0 : text.rfind('\n', offset - 1) + 1;  // npos + 1 == 0
    const auto line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n'));
    // Keep nlohmann's reason, without its "[json.exception...] parse error at line L, column C" prefix.
    std::string reason = e.what();
    const std::size_t colon = reason.find(": ", reason.find("parse error"));
    if (colon != std::string::npos) reason = reason.substr(colon + 2);
    throw SceneError(source, line, offset - line_start + 1, "invalid JSON: " + reason);
  }
}

std::string override_key(std::string_view assignment) { return std::string(assignment.substr(0, assignment.find('='))); }

/// Whether one path lies within the other: an error there is about what the override set.
bool overlaps(const std::string& a, const std::string& b) {
  const auto within = [](const std::string& inner, const std::string& outer) {
    return inner == outer || (inner.size() > outer.size() && inner.starts_with(outer) && inner[outer.size()] == '.');
  };
  return within(a, b) || within(b, a);
}

/// Makes a relative path absolute from the working directory.
void anchor_path(json& value) {
  if (!value.is_string() || value.get_ref<const std::string&>().empty()) return;
  const std::filesystem::path path = value.get<std::string>();
  if (!path.is_absolute()) value = std::filesystem::absolute(path).lexically_normal().string();
}

/// Anchors every `file` field within a value (a whole solid or cloth set at once).
void anchor_files_within(json& value) {
  if (value.is_object()) {
    for (auto& [key, item] : value.items()) {
      if (key == "file") anchor_path(item);
      else anchor_files_within(item);
    }
  } else if (value.is_array()) {
    for (json& item : value) anchor_files_within(item);
  }
}

Scene load_document(json document, const std::string& source, const std::filesystem::path& base_dir,
                    const std::vector<std::string>& overrides, const Scene* solids_from = nullptr) {
  // A file path typed on the command line is the user's, typed where they are, as the built-in
  // scene takes it; the paths written in a scene file stay relative to that file's folder.
  for (const std::string& assignment : overrides)
    apply_override(document, assignment, "--set " + assignment, OverrideFiles::FromWorkingDirectory);
  try {
    return parse_scene(document, source, base_dir, solids_from);
  } catch (const SceneError& e) {
    // Name the override rather than the file when the value at fault is one it set (the last wins).
    for (auto it = overrides.rbegin(); it != overrides.rend(); ++it)
      if (overlaps(override_key(*it), e.path())) throw SceneError("--set " + *it, e.path(), e.message());
    throw;
  }
}

}  // namespace

Scene parse_scene(const json& document, const std::string& source, const std::filesystem::path& base_dir,
                  const Scene* solids_from) {
  const Checker check(source);
  const Object root(check, document, "");
  root.allow({"name", "description", "method", "duration", "frames", "time_step", "substeps", "iterations", "gravity",
              "hierarchy_levels", "hierarchy_iterations", "hierarchy_support", "tip_depth", "damping", "cloth", "contact", "solids", "metrics", "output", "guards"});
  Scene scene;
  scene.source = source;
  scene.base_dir = base_dir;
  scene.name = root.string("name", std::filesystem::path(source).stem().string());
  scene.description = root.string("description", std::string());
  scene.step.method = read_method(root, scene.step.method);
  scene.step.dt = root.real("time_step", scene.step.dt, greater(0.0));
  scene.step.substeps = root.integer("substeps", scene.step.substeps, at_least(1.0));
  scene.step.iterations = root.integer("iterations", scene.step.iterations, at_least(1.0));
  scene.step.hierarchy_levels = read_hierarchy_levels(root);
  scene.step.hierarchy_iterations =
      root.integer("hierarchy_iterations", scene.step.hierarchy_iterations, at_least(1.0));
  // A mass ratio >= 1 (kStableSupport for stable, 1 for the others); a length in m (kStableTipDepth
  // thicknesses for stable, 0 holds no tips); a rate in 1/s (kStableDamping for stable, 0 for the others).
  scene.step.hierarchy_support = read_auto_number(root, "hierarchy_support", StepSettings::kSupportAuto, 1.0);
  scene.step.tip_depth = read_auto_number(root, "tip_depth", StepSettings::kTipDepthAuto, 0.0);
  scene.step.damping = read_auto_number(root, "damping", StepSettings::kDampingAuto, 0.0);
  scene.step.gravity = root.vec3("gravity", scene.step.gravity);
  scene.frames = read_frames(root, scene.step.dt);
  const std::optional<ClothAbove> above = read_cloth(root, base_dir, scene);
  scene.step.contact = read_contact(root);
  check_thickness(root, scene.cloth, scene.step.contact.thickness);
  // The notes are the solids' own (where their level sets came from), so they go with them.
  auto solids_of = [](const json& d) { return d.value("solids", json()); };  // the document is an object here
  if (solids_from && solids_from->base_dir == base_dir && solids_of(solids_from->document) == solids_of(document)) {
    scene.solids = solids_from->solids;
    scene.notes = solids_from->notes;
  } else {
    scene.solids = read_solids(root, {base_dir, scene.notes});
  }
  if (above) place_above(root.check(), *above, scene);
  scene.metrics = read_metrics(root, scene.solids.size());
  scene.output = read_output(root);
  scene.guards = read_guards(root);
  scene.document = document;
  return scene;
}

void apply_override(json& document, std::string_view assignment, const std::string& source, OverrideFiles files) {
  const Checker check(source);
  const std::size_t equals = assignment.find('=');
  if (equals == std::string_view::npos) check.fail("", "expected KEY=VALUE, e.g. cloth.resolution=64");
  const std::string_view key = assignment.substr(0, equals);
  const std::string_view text = assignment.substr(equals + 1);

  std::vector<std::string> segments;
  for (std::size_t begin = 0;;) {
    const std::size_t dot = key.find('.', begin);
    segments.emplace_back(key.substr(begin, dot == std::string_view::npos ? std::string_view::npos : dot - begin));
    if (segments.back().empty()) check.fail("", "the key " + in_quotes(key) + " has an empty segment");
    if (dot == std::string_view::npos) break;
    begin = dot + 1;
  }

  json value;
  try {
    value = parse_values(text, source, std::string(key));
  } catch (const json::parse_error&) {
    value = std::string(text);  // not JSON: a bare word such as baseline
  }
  if (files == OverrideFiles::FromWorkingDirectory) {
    if (segments.back() == "file") anchor_path(value);
    else anchor_files_within(value);
  }

  json* node = &document;
  std::string path;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const std::string& segment = segments[k];
    const bool last = k + 1 == segments.size();
    const std::string shown = path.empty() ? std::string(kRootPath) : path;
    if (node->is_object()) {
      if (last && value.is_null()) {
        node->erase(segment);
        return;
      }
      // A missing field along the way becomes an object: validation refuses it if it is unknown.
      if (!last && !node->contains(segment)) (*node)[segment] = json::object();
      node = &(*node)[segment];
    } else if (node->is_array()) {
      std::size_t index = 0;
      const auto [end, ec] = std::from_chars(segment.data(), segment.data() + segment.size(), index);
      if (ec != std::errc() || end != segment.data() + segment.size())
        check.fail(join(path, segment), shown + " is an array: expected an index, got " + in_quotes(segment));
      if (index >= node->size())
        check.fail(join(path, segment), "index " + segment + " is out of range (" + shown + " has " +
                                            count_of(node->size(), "item") + ")");
      node = &(*node)[index];
    } else {
      check.fail(join(path, segment), shown + " holds " + describe(*node) + ", not an object or an array");
    }
    path = join(path, segment);
  }
  *node = std::move(value);
}

Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides,
                 const Scene* solids_from) {
  const std::string source = file.string();
  return load_document(parse_json(read_text(file), source), source, file.parent_path(), overrides, solids_from);
}

Scene load_builtin_scene(const std::vector<std::string>& overrides) {
  const std::string source(kBuiltinSource);
  // Relative mesh paths set by overrides are taken from the working directory.
  return load_document(parse_json(builtin_scene_text(), source), source, {}, overrides);
}

std::string_view builtin_scene_text() {
  // The `sphere` reference scene of SCENES.md; scenes/default.json holds the same document.
  return R"json({
  "name": "default",
  "description": "A 1 m x 1 m sheet of 32 x 32 vertices dropped from y = 0.35 onto a sphere of radius 0.25 at the origin (mu = 0.5): the sphere reference scene.",
  "duration": 3.0,
  "time_step": 0.01,
  "substeps": 5,
  "gravity": [0, -9.81, 0],
  "cloth": {
    "type": "grid",
    "size": [1, 1],
    "resolution": 32,
    "translation": [0, 0.35, 0],
    "total_mass": 0.1
  },
  "solids": [
    {"type": "sphere", "name": "sphere", "radius": 0.25, "friction": 0.5}
  ]
}
)json";
}

}  // namespace drape::io
