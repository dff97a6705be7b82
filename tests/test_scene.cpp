// Scene files: the shipped scenes, the built-in scene, --set overrides, and one test per way a
// scene can be wrong, each checking that the message names the file, the dotted path and the fault.
#include <drape/io/scene.hpp>

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <variant>
#include <vector>

namespace {

namespace fs = std::filesystem;
using drape::Vec3;
using drape::io::load_scene;
using drape::io::Scene;
using drape::io::SceneError;
using nlohmann::json;

const fs::path kScenes = fs::path(DRAPE_SOURCE_DIR) / "scenes";

json read_json(const fs::path& file) {
  std::ifstream in(file);
  return json::parse(in);
}

Vec3 centroid(const Scene& scene) {
  Vec3 sum = Vec3::Zero();
  for (const Vec3& p : scene.cloth.positions) sum += p;
  return sum / static_cast<float>(scene.cloth.positions.size());
}

/// Unit normal of the first cloth triangle.
Vec3 first_normal(const Scene& scene) {
  const auto& x = scene.cloth.positions;
  const auto& t = scene.cloth.triangles.front();
  return (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).normalized();
}

void expect_near(const Vec3& actual, const Vec3& expected, float tolerance = 1e-5f) {
  EXPECT_LT((actual - expected).norm(), tolerance) << "actual (" << actual.transpose() << "), expected ("
                                                   << expected.transpose() << ")";
}

/// Bad inputs are written to a fresh folder under the system temp directory, removed afterwards.
class SceneFiles : public drape_test::TempDirTest {
 protected:
  fs::path write_json(const std::string& name, const json& document) const { return write(name, document.dump(2)); }

  /// A small valid scene: an 8 x 8 sheet over a sphere.
  static json small_scene() {
    return json::parse(R"({
      "cloth": {"resolution": 8, "translation": [0, 0.35, 0]},
      "solids": [{"type": "sphere", "radius": 0.25, "friction": 0.5}]
    })");
  }

  /// The what() of the SceneError that loading `file` throws, after checking it is "FILE: PATH: ..."
  /// and contains `message`.
  static std::string expect_error(const fs::path& file, const std::string& path, const std::string& message,
                                  const std::vector<std::string>& overrides = {}) {
    return expect_error_from(file, overrides, file.string(), path, message);
  }
  static std::string expect_error_from(const fs::path& file, const std::vector<std::string>& overrides,
                                       const std::string& source, const std::string& path,
                                       const std::string& message) {
    try {
      load_scene(file, overrides);
    } catch (const SceneError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(source + ": " + path + ": ", 0), 0u) << what;
      EXPECT_NE(what.find(message), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_EQ(e.file(), source);
      EXPECT_EQ(e.path(), path);
      return what;
    }
    ADD_FAILURE() << "no SceneError for " << file;
    return {};
  }
};

// ---- shipped and built-in scenes ----

TEST(ShippedScenes, EveryOneLoads) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(kScenes)) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const std::vector<std::string> overrides = drape_test::overrides_for_this_build(entry.path().stem().string());
    const Scene scene = load_scene(entry.path(), overrides);
    names.insert(scene.name);
    EXPECT_EQ(scene.name, entry.path().stem().string());
    EXPECT_FALSE(scene.description.empty());
    EXPECT_EQ(scene.cloth.positions.size(), 32u * 32u);
    EXPECT_EQ(scene.cloth.triangles.size(), 2u * 31u * 31u);
    EXPECT_EQ(scene.frames, 300);
    EXPECT_FLOAT_EQ(scene.step.dt, 0.01f);
    EXPECT_EQ(scene.step.substeps, 5);
    EXPECT_FALSE(scene.solids.empty());
    json shipped = read_json(entry.path());
    for (const std::string& o : overrides) drape::io::apply_override(shipped, o, "--set " + o);
    EXPECT_EQ(scene.document, shipped);
  }
  const std::set<std::string> expected = {"default", "incline", "incline_friction", "plane", "sphere", "table"};
  EXPECT_TRUE(std::includes(names.begin(), names.end(), expected.begin(), expected.end()));
}

TEST(ShippedScenes, SphereMatchesTheReference) {
  const Scene scene = load_scene(kScenes / "sphere.json");
  ASSERT_EQ(scene.solids.size(), 1u);
  const auto* sphere = std::get_if<drape::Sphere>(&scene.solids[0].shape.geometry);
  ASSERT_NE(sphere, nullptr);
  EXPECT_FLOAT_EQ(sphere->radius, 0.25f);
  EXPECT_FLOAT_EQ(scene.solids[0].friction, 0.5f);
  expect_near(centroid(scene), Vec3(0, 0.35f, 0));
  EXPECT_EQ(scene.mass.kind, drape::MassSpec::Kind::TotalMass);
  EXPECT_FLOAT_EQ(scene.mass.value, 0.1f);
}

TEST(ShippedScenes, InclineLiesOnItsPlane) {
  for (const auto& [file, friction] : {std::pair{"incline.json", 0.0f}, std::pair{"incline_friction.json", 0.3f}}) {
    SCOPED_TRACE(file);
    const Scene scene = load_scene(kScenes / file);
    ASSERT_EQ(scene.solids.size(), 1u);
    const auto* plane = std::get_if<drape::Plane>(&scene.solids[0].shape.geometry);
    ASSERT_NE(plane, nullptr);
    const Vec3 n(0.5f, std::sqrt(3.0f) / 2.0f, 0.0f);
    expect_near(plane->normal, n);
    EXPECT_FLOAT_EQ(plane->offset, 0.0f);
    EXPECT_FLOAT_EQ(scene.solids[0].friction, friction);
    expect_near(first_normal(scene), n);
    expect_near(centroid(scene), 0.05f * n);
    ASSERT_TRUE(scene.metrics.slide_direction.has_value());
    expect_near(*scene.metrics.slide_direction, Vec3(std::sqrt(3.0f) / 2.0f, -0.5f, 0.0f));
    EXPECT_NEAR(scene.metrics.slide_direction->dot(n), 0.0f, 1e-6f);
    EXPECT_EQ(scene.metrics.slide_solid, 0u);
    // The sheet's edges run along the downhill direction and z.
    const auto& x = scene.cloth.positions;
    expect_near((x[1] - x[0]).normalized(), *scene.metrics.slide_direction);
  }
}

TEST(ShippedScenes, TableAndPlane) {
  const Scene table = load_scene(kScenes / "table.json");
  ASSERT_EQ(table.solids.size(), 2u);
  const auto* box = std::get_if<drape::Box>(&table.solids[0].shape.geometry);
  ASSERT_NE(box, nullptr);
  expect_near(box->half_extents, Vec3(0.3f, 0.05f, 0.3f));
  expect_near(table.solids[0].shape.transform.translation, Vec3(0, -0.05f, 0));
  const auto* ground = std::get_if<drape::Plane>(&table.solids[1].shape.geometry);
  ASSERT_NE(ground, nullptr);
  EXPECT_FLOAT_EQ(ground->offset, -0.8f);
  for (const auto& solid : table.solids) EXPECT_FLOAT_EQ(solid.friction, 0.2f);
  expect_near(centroid(table), Vec3(0.3f, 0.2f, 0));

  const Scene plane = load_scene(kScenes / "plane.json");
  ASSERT_EQ(plane.solids.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<drape::Plane>(plane.solids[0].shape.geometry));
  EXPECT_FLOAT_EQ(plane.solids[0].friction, 0.0f);
  expect_near(centroid(plane), Vec3(0, 0.3f, 0));
  expect_near(first_normal(plane), Vec3::UnitY());
}

TEST(BuiltinScene, EqualsDefaultJson) {
  EXPECT_EQ(json::parse(drape::io::builtin_scene_text()), read_json(kScenes / "default.json"));
  const Scene scene = drape::io::load_builtin_scene();
  EXPECT_EQ(scene.name, "default");
  EXPECT_EQ(scene.source, "<built-in>");
  EXPECT_EQ(scene.document, read_json(kScenes / "default.json"));
  const Scene sphere = load_scene(kScenes / "sphere.json");
  EXPECT_EQ(scene.cloth.positions, sphere.cloth.positions);
  EXPECT_EQ(scene.frames, sphere.frames);
}

TEST(BuiltinScene, ErrorsNameIt) {
  try {
    drape::io::load_builtin_scene({"solids.0.radius=-1"});
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()), "--set solids.0.radius=-1: solids.0.radius: must be > 0, got -1");
  }
}

TEST(Defaults, AnEmptyDocumentIsTheDocumentedDefaults) {
  const Scene scene = drape::io::parse_scene(json::object(), "empty.json", {});
  EXPECT_EQ(scene.name, "empty");
  EXPECT_EQ(scene.step.method, drape::ResponseMethod::Proposed);
  EXPECT_FLOAT_EQ(scene.step.dt, 0.01f);
  EXPECT_EQ(scene.step.substeps, 5);
  EXPECT_EQ(scene.step.iterations, 1);
  EXPECT_EQ(scene.step.hierarchy_levels, drape::StepSettings::kHierarchyAuto);
  EXPECT_EQ(scene.step.hierarchy_iterations, 2);
  EXPECT_EQ(scene.step.hierarchy_support, drape::StepSettings::kSupportAuto);
  EXPECT_EQ(scene.step.tip_depth, drape::StepSettings::kTipDepthAuto);
  EXPECT_EQ(scene.frames, 300);
  expect_near(scene.step.gravity, Vec3(0, -9.81f, 0));
  EXPECT_EQ(scene.cloth.grid_columns, 32);
  EXPECT_EQ(scene.cloth.grid_rows, 32);
  expect_near(centroid(scene), Vec3::Zero());
  EXPECT_EQ(scene.mass.kind, drape::MassSpec::Kind::TotalMass);
  EXPECT_FLOAT_EQ(scene.mass.value, 0.1f);
  EXPECT_FLOAT_EQ(scene.step.stretch_compliance, 0.0f);
  EXPECT_FLOAT_EQ(scene.step.bend_compliance, 1e-3f);
  EXPECT_TRUE(scene.pins.empty());
  EXPECT_TRUE(scene.solids.empty());
  EXPECT_FLOAT_EQ(scene.step.contact.thickness, 0.002f);
  EXPECT_EQ(scene.step.contact.descent_iterations, 20);
  EXPECT_FLOAT_EQ(scene.step.contact.descent_step, 1.0f);
  EXPECT_FLOAT_EQ(scene.step.contact.descent_tolerance, 1e-7f);
  EXPECT_TRUE(scene.step.contact.faces && scene.step.contact.edges && scene.step.contact.vertices &&
              scene.step.contact.closed_form && scene.step.contact.warm_start);
  EXPECT_DOUBLE_EQ(scene.metrics.penetration_after, 0.5);
  EXPECT_DOUBLE_EQ(scene.metrics.window_begin, 1.5);
  EXPECT_DOUBLE_EQ(scene.metrics.window_end, 3.0);
  EXPECT_FALSE(scene.metrics.slide_direction.has_value());
  EXPECT_EQ(scene.output.format, "obj");
  EXPECT_EQ(scene.output.every, 1);
}

// ---- the parts of the format beyond the shipped scenes ----

TEST_F(SceneFiles, EverySolidTypeAndCloth) {
  const fs::path file = write_json("all.json", json::parse(R"({
    "frames": 7,
    "cloth": {"resolution": [5, 3], "size": [2, 1], "density": 0.2, "pins": ["corners", 1, 1, "row:last"],
              "velocity": [0, 0, 1]},
    "solids": [
      {"type": "plane", "normal": [0, 2, 0], "offset": -1},
      {"type": "sphere", "radius": 0.5, "translation": [1, 2, 3], "scale": 2},
      {"type": "box", "size": [1, 2, 3]},
      {"type": "rounded_box", "size": [1, 1, 1], "radius": 0.5},
      {"type": "capsule", "radius": 0.1, "length": 0},
      {"type": "cylinder", "radius": 0.2, "height": 1, "rotation": {"axis": [1, 0, 0], "degrees": 90}},
      {"type": "torus", "major_radius": 0.3, "minor_radius": 0.1},
      {"type": "union", "name": "pair", "friction": 0.1,
       "children": [{"type": "sphere", "radius": 0.1}, {"type": "union", "children": [{"type": "box", "size": [1, 1, 1]}]}]}
    ]
  })"));
  const Scene scene = load_scene(file);
  EXPECT_EQ(scene.frames, 7);
  EXPECT_EQ(scene.cloth.grid_columns, 5);
  EXPECT_EQ(scene.cloth.grid_rows, 3);
  EXPECT_EQ(scene.mass.kind, drape::MassSpec::Kind::AreaDensity);
  EXPECT_EQ(scene.pins, (std::vector<drape::Index>{0, 1, 4, 10, 11, 12, 13, 14}));
  expect_near(scene.initial_velocity, Vec3(0, 0, 1));
  ASSERT_EQ(scene.solids.size(), 8u);
  EXPECT_EQ(scene.solids[0].name, "plane#0");
  expect_near(std::get<drape::Plane>(scene.solids[0].shape.geometry).normal, Vec3::UnitY());
  EXPECT_FLOAT_EQ(scene.solids[1].shape.transform.scale, 2.0f);
  expect_near(std::get<drape::Box>(scene.solids[2].shape.geometry).half_extents, Vec3(0.5f, 1, 1.5f));
  EXPECT_FLOAT_EQ(std::get<drape::Cylinder>(scene.solids[5].shape.geometry).half_height, 0.5f);
  expect_near(scene.solids[5].shape.transform.rotation * Vec3::UnitY(), Vec3::UnitZ());
  EXPECT_EQ(scene.solids[7].name, "pair");
  EXPECT_EQ(std::get<drape::Union>(scene.solids[7].shape.geometry).children.size(), 2u);
}

TEST_F(SceneFiles, MeshClothRelativeToTheSceneFile) {
  fs::create_directories(dir_ / "meshes");
  write("meshes/quad.obj", "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 2 3 4\n");
  json scene = small_scene();
  scene["cloth"] = json::parse(R"({"type": "mesh", "file": "meshes/quad.obj", "scale": 2, "translation": [0, 1, 0],
                                   "pins": [3]})");
  const Scene loaded = load_scene(write_json("mesh.json", scene));
  ASSERT_EQ(loaded.cloth.positions.size(), 4u);
  EXPECT_EQ(loaded.cloth.triangles.size(), 2u);
  expect_near(loaded.cloth.positions[2], Vec3(2, 1, 2));
  EXPECT_EQ(loaded.pins, (std::vector<drape::Index>{3}));
}

TEST_F(SceneFiles, AFileSetByAnOverrideIsTakenFromTheWorkingDirectory) {
  // Two quads of one name: one beside the scene file, a larger one where the user stands.
  fs::create_directories(dir_ / "scene/meshes");
  fs::create_directories(dir_ / "meshes");
  write("scene/meshes/quad.obj", "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 2 3 4\n");
  write("meshes/quad.obj", "v 0 0 0\nv 3 0 0\nv 3 0 3\nv 0 0 3\nf 1 2 3 4\n");
  json scene = small_scene();
  scene["cloth"] = json::parse(R"({"type": "mesh", "file": "meshes/quad.obj"})");
  const fs::path file = write_json("scene/mesh.json", scene);
  const fs::path before = fs::current_path();
  fs::current_path(dir_);
  const Scene as_written = load_scene(file);
  const Scene bare = load_scene(file, {"cloth.file=meshes/quad.obj"});
  const Scene quoted = load_scene(file, {"cloth.file=\"meshes/quad.obj\""});
  const Scene whole = load_scene(file, {R"(cloth={"type": "mesh", "file": "meshes/quad.obj"})"});
  fs::current_path(before);
  expect_near(as_written.cloth.positions[2], Vec3(1, 0, 1));
  expect_near(bare.cloth.positions[2], Vec3(3, 0, 3));
  expect_near(quoted.cloth.positions[2], Vec3(3, 0, 3));
  expect_near(whole.cloth.positions[2], Vec3(3, 0, 3));
  // Recorded as the absolute path, so the run's scene.json reads the same mesh from anywhere.
  const fs::path recorded = bare.document["cloth"]["file"].get<std::string>();
  EXPECT_TRUE(recorded.is_absolute()) << recorded;
  EXPECT_TRUE(fs::equivalent(recorded, dir_ / "meshes/quad.obj")) << recorded;
  // A value that is no path is refused as before, not taken for a file name.
  expect_error_from(file, {"cloth.file=1e999"}, "--set cloth.file=1e999", "cloth.file", "must be finite");
  // Bytes that are not UTF-8 are a path like any other, named in the error.
  expect_error_from(file, {"cloth.file=\xff.obj"}, "--set cloth.file=\xff.obj", "cloth.file", "cannot load the mesh");
}

// ---- overrides ----

TEST(Overrides, ChangeTheScene) {
  const Scene scene = load_scene(kScenes / "sphere.json",
                                 {"cloth.resolution=64", "solids.0.friction=0.3", "method=baseline"});
  EXPECT_EQ(scene.cloth.positions.size(), 64u * 64u);
  EXPECT_EQ(scene.cloth.grid_columns, 64);
  EXPECT_FLOAT_EQ(scene.solids[0].friction, 0.3f);
  EXPECT_EQ(scene.step.method, drape::ResponseMethod::Baseline);
  EXPECT_EQ(scene.document["cloth"]["resolution"], 64);
  EXPECT_EQ(scene.document["method"], "baseline");
  EXPECT_EQ(load_scene(kScenes / "sphere.json", {"damping=2.5"}).step.damping, 2.5f);
  EXPECT_EQ(load_scene(kScenes / "sphere.json", {"damping=auto"}).step.damping, drape::StepSettings::kDampingAuto);
  EXPECT_EQ(load_scene(kScenes / "sphere.json").step.damping, drape::StepSettings::kDampingAuto);
  EXPECT_EQ(load_scene(kScenes / "sphere.json", {"hierarchy_levels=3"}).step.hierarchy_levels, 3);
  EXPECT_EQ(load_scene(kScenes / "sphere.json", {"hierarchy_levels=auto"}).step.hierarchy_levels,
            drape::StepSettings::kHierarchyAuto);
}

// A variant of a parsed scene that differs elsewhere (drape drops moves the cloth) takes its solids
// as they are: the mesh's level set shared, not read again, and the scene otherwise the one a
// fresh parse gives. A variant whose solids differ reads them.
TEST(Overrides, AVariantSharesTheSolidsItDoesNotChange) {
  const Scene base = load_scene(kScenes / "mesh.json", drape_test::overrides_for_this_build("mesh"));
  json document = base.document;
  document["cloth"]["translation"] = json::array({0.01, 0.0, 0.0});
  document["cloth"]["above"]["gap"] = 0.31;
  const Scene shared = drape::io::parse_scene(document, base.source, base.base_dir, &base);
  const Scene fresh = drape::io::parse_scene(document, base.source, base.base_dir);
  auto grid = [](const Scene& s) { return std::get<drape::LevelSet>(s.solids.at(0).shape.geometry).grid.get(); };
  EXPECT_EQ(grid(shared), grid(base));
  EXPECT_NE(grid(fresh), grid(base));
  EXPECT_EQ(shared.cloth.positions, fresh.cloth.positions);
  EXPECT_NE(shared.cloth.positions, base.cloth.positions);
  EXPECT_EQ(shared.notes, fresh.notes);
  document["solids"][0]["friction"] = 0.2;
  const Scene other = drape::io::parse_scene(document, base.source, base.base_dir, &base);
  EXPECT_NE(grid(other), grid(base));
  EXPECT_FLOAT_EQ(other.solids[0].friction, 0.2f);
  // The same through load_scene, as drape compare and drape bench load their runs' variants.
  std::vector<std::string> stable = drape_test::overrides_for_this_build("mesh");
  stable.push_back("method=\"stable\"");
  EXPECT_EQ(grid(load_scene(kScenes / "mesh.json", stable, &base)), grid(base));
  stable.push_back("solids.0.friction=0.2");
  EXPECT_NE(grid(load_scene(kScenes / "mesh.json", stable, &base)), grid(base));
}

TEST(Overrides, JsonValuesNewFieldsAndRemoval) {
  json document = json::parse(R"({"duration": 2, "solids": [{"type": "sphere", "radius": 1}]})");
  drape::io::apply_override(document, "cloth.resolution=[4, 6]", "--set");
  drape::io::apply_override(document, "contact.faces=false", "--set");
  drape::io::apply_override(document, "solids.0.name=\"ball\"", "--set");
  drape::io::apply_override(document, "duration=null", "--set");
  drape::io::apply_override(document, "frames=12", "--set");
  drape::io::apply_override(document, "description=a=b", "--set");  // only the first '=' splits
  const Scene scene = drape::io::parse_scene(document, "doc", {});
  EXPECT_EQ(scene.cloth.grid_columns, 4);
  EXPECT_EQ(scene.cloth.grid_rows, 6);
  EXPECT_FALSE(scene.step.contact.faces);
  EXPECT_EQ(scene.solids[0].name, "ball");
  EXPECT_EQ(scene.frames, 12);
  EXPECT_EQ(scene.description, "a=b");
  EXPECT_FALSE(scene.document.contains("duration"));
}

TEST(Overrides, BadAssignments) {
  json document = json::parse(R"({"name": "x", "solids": [{"type": "sphere", "radius": 1}]})");
  auto error = [&](const std::string& assignment) {
    try {
      drape::io::apply_override(document, assignment, "--set " + assignment);
    } catch (const SceneError& e) {
      EXPECT_EQ(e.file(), "--set " + assignment);
      return std::string(e.what());
    }
    ADD_FAILURE() << "no error for " << assignment;
    return std::string();
  };
  EXPECT_EQ(error("solids.3.radius=2"), "--set solids.3.radius=2: solids.3: index 3 is out of range (solids has 1 item)");
  EXPECT_EQ(error("solids.first.radius=2"),
            "--set solids.first.radius=2: solids.first: solids is an array: expected an index, got 'first'");
  EXPECT_EQ(error("name.first=2"),
            "--set name.first=2: name.first: name holds string \"x\", not an object or an array");
  EXPECT_EQ(error("substeps"), "--set substeps: (root): expected KEY=VALUE, e.g. cloth.resolution=64");
  EXPECT_EQ(error("cloth..size=1"), "--set cloth..size=1: (root): the key 'cloth..size' has an empty segment");
}

TEST_F(SceneFiles, ValidationErrorsNameTheOverride) {
  const fs::path file = write_json("scene.json", small_scene());
  expect_error_from(file, {"cloth.resolution=x"}, "--set cloth.resolution=x", "cloth.resolution",
                    "expected an integer N or [columns, rows], got string \"x\"");
  expect_error_from(file, {"clth.resolution=4"}, "--set clth.resolution=4", "clth",
                    "unknown field 'clth' (did you mean 'cloth'?)");
  expect_error_from(file, {"method=fast"}, "--set method=fast", "method", "unknown method 'fast'");
  // An error elsewhere stays the file's.
  write_json("scene.json", json::parse(R"({"substeps": 0})"));
  expect_error(file, "substeps", "must be >= 1, got 0", {"cloth.resolution=4"});
}

// ---- one test per bad input ----

TEST_F(SceneFiles, UnknownFieldSuggestsTheClosest) {
  json scene = small_scene();
  scene["solids"][0].erase("radius");
  scene["solids"][0]["radiu"] = 0.25;
  expect_error(write_json("typo.json", scene), "solids.0.radiu", "unknown field 'radiu' (did you mean 'radius'?)");

  scene = small_scene();
  scene["gravty"] = json::array({0, -1, 0});
  expect_error(write_json("top.json", scene), "gravty", "unknown field 'gravty' (did you mean 'gravity'?)");

  scene = small_scene();
  scene["cloth"]["xyz"] = 1;
  expect_error(write_json("far.json", scene), "cloth.xyz", "unknown field 'xyz' (valid fields: type,");

  scene = small_scene();
  scene["solids"][0]["size"] = json::array({1, 1, 1});
  expect_error(write_json("other_type.json", scene), "solids.0.size", "field 'size' does not apply to a sphere");

  scene = small_scene();
  scene["cloth"]["file"] = "x.obj";
  expect_error(write_json("grid_file.json", scene), "cloth.file", "field 'file' does not apply to a grid cloth");

  scene = small_scene();
  scene["metrics"] = json::parse(R"({"window": [1, 2], "windw": 3})");
  expect_error(write_json("metrics.json", scene), "metrics.windw", "unknown field 'windw' (did you mean 'window'?)");
}

TEST_F(SceneFiles, ClothAboveNamesAMeshSolidAndLeavesTheHeightToIt) {
  json scene = small_scene();
  scene["cloth"]["above"] = {{"solid", "ball"}, {"gap", 0.3}};
  expect_error(write_json("height_twice.json", scene), "cloth.translation",
               "its y and 'above' both give the cloth's height: leave one out");
  scene["cloth"]["translation"] = {0, 0, 0};
  expect_error(write_json("no_such_solid.json", scene), "cloth.above.solid",
               "no solid is named 'ball' (the solids: sphere#0)");
  scene["cloth"]["above"]["solid"] = "sphere#0";
  expect_error(write_json("not_a_mesh.json", scene), "cloth.above.solid",
               "'sphere#0' has no triangles to measure from (a primitive, or a level set read from a .vdb file)");
  scene["cloth"]["above"] = {{"solid", "sphere#0"}};
  expect_error(write_json("no_gap.json", scene), "cloth.above.gap", "missing");
}

TEST_F(SceneFiles, WrongType) {
  json scene = small_scene();
  scene["time_step"] = "fast";
  expect_error(write_json("type.json", scene), "time_step", "expected a number, got string \"fast\"");

  scene = small_scene();
  scene["cloth"]["size"] = json::array({1, true});
  expect_error(write_json("size.json", scene), "cloth.size.1", "expected a number, got boolean true");

  scene = small_scene();
  scene["substeps"] = 2.5;
  expect_error(write_json("int.json", scene), "substeps", "expected an integer, got number 2.5");

  scene = small_scene();
  scene["solids"] = json::object();
  expect_error(write_json("solids.json", scene), "solids", "expected an array of solids, got object");

  expect_error(write("root.json", "[1, 2]"), "(root)", "expected an object, got array of 2 items");
}

TEST_F(SceneFiles, MissingRequiredField) {
  json scene = small_scene();
  scene["solids"][0].erase("radius");
  expect_error(write_json("missing.json", scene), "solids.0.radius", "missing required field 'radius'");

  scene = small_scene();
  scene["solids"][0].erase("type");
  expect_error(write_json("type.json", scene), "solids.0.type", "missing required field 'type'");
}

TEST_F(SceneFiles, NegativeRadius) {
  json scene = small_scene();
  scene["solids"][0]["radius"] = -0.25;
  expect_error(write_json("radius.json", scene), "solids.0.radius", "must be > 0, got -0.25");
}

TEST_F(SceneFiles, OutOfRangeValues) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"time_step=0", "time_step: must be > 0, got 0"},
      {"cloth.resolution=1", "cloth.resolution: must be >= 2, got 1"},
      {"cloth.resolution=[4, 100000]", "cloth.resolution.1: must be <= 16384, got 100000"},
      {"solids.0.friction=-0.1", "solids.0.friction: must be >= 0, got -0.1"},
      {"contact.thickness=-0.001", "contact.thickness: must be >= 0, got -0.001"},
      {"cloth.total_mass=0", "cloth.total_mass: must be > 0, got 0"},
      {"cloth.total_mass=1e38", "cloth.total_mass: must be <= 1e+09, got 1e+38"},
      {"cloth.density=2e9", "cloth.density: must be <= 1e+09, got 2e+09"},
      {"solids.0.scale=0", "solids.0.scale: must be > 0, got 0"},
      {"output.every=0", "output.every: must be >= 1, got 0"},
      {"metrics.window=[2, 1]", "metrics.window.1: must be > 2, got 1"},
      {"metrics.slide_direction=[0, 0, 0]", "metrics.slide_direction: must be a nonzero, finite direction"},
      {"metrics.slide_solid=1", "metrics.slide_solid: solid 1 does not exist (the scene has 1 solid)"},
      {"cloth.rotation={\"axis\": [0, 0, 0], \"degrees\": 10}", "cloth.rotation.axis: must be nonzero"},
      {"duration=0.001", "duration: is shorter than one time step (0.01 s)"},
      {"solids.0={\"type\": \"rounded_box\", \"size\": [1, 0.2, 1], \"radius\": 0.2}",
       "solids.0.radius: must be <= half the smallest size (0.1), got 0.2"},
      {"output.format=stl", "output.format: unknown output format 'stl' (valid: obj, ply)"},
      {"hierarchy_levels=17", "hierarchy_levels: must be <= 16, got 17"},
      {"hierarchy_levels=-1", "hierarchy_levels: must be >= 0, got -1"},
      {"hierarchy_levels=all", "hierarchy_levels: expected \"auto\" or an integer, got string \"all\""},
      {"damping=-1", "damping: must be >= 0, got -1"},
      {"damping=fast", "damping: expected \"auto\" or a number, got string \"fast\""},
      {"damping=[1]", "damping: expected \"auto\" or a number, got array of 1 item"},
      {"hierarchy_iterations=0", "hierarchy_iterations: must be >= 1, got 0"},
      {"hierarchy_support=0.5", "hierarchy_support: must be >= 1, got 0.5"},
      {"hierarchy_support=heavy", "hierarchy_support: expected \"auto\" or a number, got string \"heavy\""},
      {"tip_depth=-0.001", "tip_depth: must be >= 0, got -0.001"},
      {"tip_depth=sharp", "tip_depth: expected \"auto\" or a number, got string \"sharp\""},
  };
  const fs::path file = write_json("scene.json", small_scene());
  for (const auto& [assignment, message] : cases) {
    SCOPED_TRACE(assignment);
    try {
      load_scene(file, {assignment});
      ADD_FAILURE() << "no error";
    } catch (const SceneError& e) {
      EXPECT_EQ(std::string(e.what()), "--set " + assignment + ": " + message);
    }
  }
}

TEST_F(SceneFiles, ZeroSubsteps) {
  json scene = small_scene();
  scene["substeps"] = 0;
  expect_error(write_json("substeps.json", scene), "substeps", "must be >= 1, got 0");
}

TEST_F(SceneFiles, NonFiniteNumbers) {
  // JSON has no NaN or infinity, but 1e999 overflows to infinity when parsed.
  expect_error(write("inf.json", R"({"time_step": 1e999})"), "time_step", "must be finite");
  expect_error(write("inf_vector.json", R"({"gravity": [0, -1e999, 0]})"), "gravity.1", "must be finite");
  expect_error(write("float.json", R"({"cloth": {"stretch_compliance": 1e300}})"), "cloth.stretch_compliance",
               "must be finite as a float");
  const fs::path file = write_json("scene.json", small_scene());
  expect_error_from(file, {"time_step=1e999"}, "--set time_step=1e999", "time_step", "must be finite");
}

TEST_F(SceneFiles, MissingMeshFile) {
  json scene = small_scene();
  scene["cloth"] = json::parse(R"({"type": "mesh", "file": "nowhere.obj"})");
  expect_error(write_json("mesh.json", scene), "cloth.file",
               "cannot load the mesh: " + (dir_ / "nowhere.obj").string() + ": no such file");
}

TEST_F(SceneFiles, UnparseableMeshFile) {
  write("bad.obj", "v 0 0 0\nv 1 0 oops\nv 0 1 0\nf 1 2 3\n");
  json scene = small_scene();
  scene["cloth"] = json::parse(R"({"type": "mesh", "file": "bad.obj"})");
  expect_error(write_json("mesh.json", scene), "cloth.file",
               "cannot load the mesh: " + (dir_ / "bad.obj").string() + ":2: vertex coordinate 'oops' is not a number");

  write("text.obj", "this is not a mesh\n");
  scene["cloth"]["file"] = "text.obj";
  expect_error(write_json("mesh.json", scene), "cloth.file", (dir_ / "text.obj").string() + ": no faces");
}

TEST_F(SceneFiles, MalformedJsonGivesLineAndColumn) {
  const fs::path file = write("broken.json", "{\n  \"name\": \"x\",\n  \"substeps\": ,\n  \"frames\": 3\n}\n");
  try {
    load_scene(file);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(file.string() + ":3:15: invalid JSON: ", 0), 0u) << what;
    EXPECT_EQ(what.find("json.exception"), std::string::npos) << what;
    EXPECT_EQ(e.line(), 3u);
    EXPECT_EQ(e.column(), 15u);
  }
  const fs::path truncated = write("truncated.json", "{\"name\": \"x\"");
  try {
    load_scene(truncated);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(truncated.string() + ":1:13: invalid JSON: ", 0), 0u) << e.what();
  }
}

TEST_F(SceneFiles, DurationAndFramesBoth) {
  json scene = small_scene();
  scene["duration"] = 1.0;
  scene["frames"] = 100;
  expect_error(write_json("both.json", scene), "frames", "give either 'duration' or 'frames', not both");
}

TEST_F(SceneFiles, TotalMassAndDensityBoth) {
  json scene = small_scene();
  scene["cloth"]["total_mass"] = 0.1;
  scene["cloth"]["density"] = 0.1;
  expect_error(write_json("both.json", scene), "cloth.density", "give either 'total_mass' or 'density', not both");
}

TEST_F(SceneFiles, PinIndexOutOfRange) {
  json scene = small_scene();
  scene["cloth"]["pins"] = json::array({0, 64});
  expect_error(write_json("pins.json", scene), "cloth.pins.1", "vertex 64 does not exist (the cloth has 64 vertices)");

  scene["cloth"]["pins"] = json::array({"corner:4"});
  expect_error(write_json("region.json", scene), "cloth.pins.0", "'corner:4': index must be 0..3");
}

TEST_F(SceneFiles, UnknownSolidType) {
  json scene = small_scene();
  scene["solids"][0]["type"] = "cube";
  expect_error(write_json("cube.json", scene), "solids.0.type",
               "unknown solid type 'cube' (valid: plane, sphere, box, rounded_box, capsule, cylinder, torus, union, mesh)");
  scene["solids"][0]["type"] = "spere";
  expect_error(write_json("spere.json", scene), "solids.0.type", "unknown solid type 'spere' (did you mean 'sphere'?");
}

TEST_F(SceneFiles, UnionChildren) {
  json scene = small_scene();
  scene["solids"][0] = json::parse(R"({"type": "union", "children": []})");
  expect_error(write_json("empty.json", scene), "solids.0.children", "expected a non-empty array of solids");
  scene["solids"][0] = json::parse(R"({"type": "union", "children": [{"type": "sphere", "radius": 1, "friction": 1}]})");
  expect_error(write_json("friction.json", scene), "solids.0.children.0.friction",
               "'friction' belongs to the top-level solid, not to a union child");
}

TEST_F(SceneFiles, UnknownMethod) {
  json scene = small_scene();
  scene["method"] = "proposd";
  expect_error(write_json("method.json", scene), "method",
               "unknown method 'proposd' (did you mean 'proposed'? valid: baseline, proposed, stable)");
}

TEST_F(SceneFiles, MissingSceneFile) {
  expect_error(dir_ / "absent.json", "(root)", "no such file");
}

}  // namespace
