// drape view: its script parser, and the viewer itself driven by a script under a virtual X server
// (Xvfb, installed by scripts/setup.sh), plus its refusal to start without a display.
#include "test_support.hpp"

#include <drape/render/image.hpp>
#include <drape/io/scene.hpp>
#include <drape/stepper.hpp>
#include <drape/view/orbit.hpp>
#include <drape/view/overlay.hpp>
#include <drape/view/script.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

namespace fs = std::filesystem;

namespace {

using drape::view::ScriptCommand;

class View : public drape_test::TempDirTest {};

/// The share of saturated pixels: the cloth's orange front and blue back are the only saturated
/// colours of a picture (the solids, the ground and the background are grey), as in test_report.
double cloth_share(const drape::render::Image& im) {
  std::size_t count = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = im.pixel(x, y);
      if (std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60) ++count;
    }
  return static_cast<double>(count) / (static_cast<double>(im.width) * im.height);
}

/// Share of pixels whose colour differs by more than a little between two images of one size.
double changed_share(const drape::render::Image& a, const drape::render::Image& b) {
  std::size_t changed = 0;
  for (std::size_t i = 0; i + 3 < a.rgba.size(); i += 4)
    for (std::size_t c = 0; c < 3; ++c)
      if (std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c])) > 16) {
        ++changed;
        break;
      }
  return static_cast<double>(changed) / static_cast<double>(a.rgba.size() / 4);
}

}  // namespace

TEST(ViewScript, ParsesEveryCommandAndSkipsCommentsAndBlankLines) {
  const auto commands = drape::view::parse_script(
      "# a test\n\nstep 20\nmethod baseline\n  screenshot a.png\nquit\nside stable\nside off\n", "s.txt");
  ASSERT_EQ(commands.size(), 6u);
  EXPECT_EQ(commands[0].kind, ScriptCommand::Kind::Step);
  EXPECT_EQ(commands[0].frames, 20);
  EXPECT_EQ(commands[1].kind, ScriptCommand::Kind::Method);
  EXPECT_EQ(commands[1].method, drape::ResponseMethod::Baseline);
  EXPECT_EQ(commands[2].kind, ScriptCommand::Kind::Screenshot);
  EXPECT_EQ(commands[2].file, fs::path("a.png"));
  EXPECT_EQ(commands[3].kind, ScriptCommand::Kind::Quit);
  EXPECT_EQ(commands[4].kind, ScriptCommand::Kind::Side);
  EXPECT_TRUE(commands[4].side_by_side);
  EXPECT_EQ(commands[4].method, drape::ResponseMethod::Stable);
  EXPECT_FALSE(commands[5].side_by_side);
}

TEST(ViewScript, ParsesOverlaysPlayAndDrag) {
  const auto commands =
      drape::view::parse_script("overlay contacts,wireframe\noverlay all\noverlay off\nplay 2.5\ndrag 0.1,-2,3e-2\n", "s");
  ASSERT_EQ(commands.size(), 5u);
  EXPECT_EQ(commands[0].kind, ScriptCommand::Kind::Overlay);
  EXPECT_TRUE(commands[0].overlay.contacts && commands[0].overlay.wireframe);
  EXPECT_FALSE(commands[0].overlay.search || commands[0].overlay.penetration);
  const drape::view::OverlayOptions& all = commands[1].overlay;
  EXPECT_TRUE(all.contacts && all.search && all.penetration && all.wireframe);
  EXPECT_FALSE(commands[2].overlay.any());
  EXPECT_EQ(commands[3].kind, ScriptCommand::Kind::Play);
  EXPECT_DOUBLE_EQ(commands[3].seconds, 2.5);
  EXPECT_EQ(commands[4].kind, ScriptCommand::Kind::Drag);
  EXPECT_TRUE(commands[4].offset.isApprox(drape::Vec3(0.1f, -2.0f, 0.03f)));
}

TEST(ViewScript, RefusesBadLinesNamingFileAndLine) {
  const auto message = [](const std::string& text) {
    try {
      drape::view::parse_script(text, "s.txt");
    } catch (const drape::view::ScriptError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(message("step 2\nstep 0\n").rfind("s.txt:2: step needs a positive number", 0), 0u) << message("step 0");
  EXPECT_NE(message("step 3x").find("s.txt:1:"), std::string::npos);
  EXPECT_NE(message("method sideways").find("unknown method 'sideways'"), std::string::npos);
  EXPECT_NE(message("screenshot").find("needs a file name"), std::string::npos);
  EXPECT_NE(message("side sideways").find("side needs a method"), std::string::npos);
  EXPECT_NE(message("jump 3").find("unknown command 'jump'"), std::string::npos);
  EXPECT_NE(message("quit now").find("s.txt:1:"), std::string::npos);
  EXPECT_NE(message("overlay").find("overlay needs a list"), std::string::npos);
  EXPECT_NE(message("overlay contacts,glow").find("unknown overlay 'glow'"), std::string::npos);
  EXPECT_NE(message("play").find("play needs a number of seconds"), std::string::npos);
  EXPECT_NE(message("play -1").find("play needs a number of seconds"), std::string::npos);
  EXPECT_NE(message("drag 1,2").find("drag needs an offset X,Y,Z"), std::string::npos);
  EXPECT_NE(message("drag 1,2,3,4").find("drag needs an offset X,Y,Z"), std::string::npos);
  EXPECT_NE(message("drag 1,x,3").find("drag needs an offset X,Y,Z"), std::string::npos);
}

TEST(ViewCamera, OrbitKeepsDistanceAndZoomMovesCloser) {
  drape::render::Camera start;
  start.eye = drape::Vec3(1, 1, 2);
  start.target = drape::Vec3(0, 0.5f, 0);
  drape::view::OrbitCamera camera(start);
  EXPECT_LT((camera.camera().eye - start.eye).norm(), 1e-5f);  // starts where it was told
  const float distance = (start.eye - start.target).norm();
  camera.orbit(120, -40);
  EXPECT_NEAR((camera.camera().eye - camera.camera().target).norm(), distance, 1e-4f);
  EXPECT_GT((camera.camera().eye - start.eye).norm(), 0.1f);
  camera.zoom(2);
  EXPECT_LT((camera.camera().eye - camera.camera().target).norm(), distance);
  camera.orbit(0, 1e5f);  // far past the pole: clamped, never flipped over
  EXPECT_GT(camera.camera().eye.y(), camera.camera().target.y());
}

TEST_F(View, RefusesToStartWithoutADisplay) {
  const drape_test::Result r = drape_test::run_drape_env("env -u DISPLAY -u WAYLAND_DISPLAY", "view");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drape view: no display available (set DISPLAY or run under xvfb-run)"), std::string::npos)
      << r.output;
}

TEST_F(View, RefusesABadScriptBeforeOpeningAWindow) {
  const fs::path script = write("bad.txt", "step 5\nfly away\n");
  const drape_test::Result r =
      drape_test::run_drape("view " + drape_test::kScenes + "plane.json --script " + script.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("bad.txt:2: unknown command 'fly'"), std::string::npos) << r.output;
}

TEST_F(View, ScriptedRunUnderXvfbTakesScreenshotsThatShowTheClothMoving) {
  ASSERT_EQ(std::system("command -v xvfb-run > /dev/null 2>&1"), 0)
      << "xvfb-run is missing: the viewer test needs a virtual X server (scripts/setup.sh installs xvfb and xauth)";
  const fs::path first = dir_ / "first.png", second = dir_ / "second.png", both = dir_ / "both.png";
  const fs::path script = write("script.txt", "step 20\nscreenshot " + first.string() +
                                                  "\nmethod baseline\nstep 20\nscreenshot " + second.string() +
                                                  "\nside proposed\nstep 5\nscreenshot " + both.string() +
                                                  "\nquit\n");
  const drape_test::Result r = drape_test::run_drape_env(
      "xvfb-run -a -s '-screen 0 1024x768x24'",
      "view " + drape_test::kScenes + "plane.json --width 640 --height 480 --script " + script.string());
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_TRUE(fs::exists(first)) << r.output;
  ASSERT_TRUE(fs::exists(second)) << r.output;
  const drape::render::Image a = drape::render::read_png(first), b = drape::render::read_png(second);
  ASSERT_EQ(a.width, 640);
  ASSERT_EQ(a.height, 480);
  ASSERT_EQ(b.width, a.width);
  ASSERT_EQ(b.height, a.height);
  // The 1 m sheet fills a good part of the framed picture, falling (first) and landed (second).
  EXPECT_GT(cloth_share(a), 0.05);
  EXPECT_LT(cloth_share(a), 0.9);
  EXPECT_GT(cloth_share(b), 0.05);
  EXPECT_LT(cloth_share(b), 0.9);
  EXPECT_GT(changed_share(a, b), 0.01) << "the sheet fell 20 frames between the screenshots";
  // Side by side: two sheets in a picture framed on both, each smaller than the one alone.
  const drape::render::Image c = drape::render::read_png(both);
  EXPECT_GT(cloth_share(c), 0.03);
  EXPECT_GT(changed_share(a, c), 0.01);
}

TEST(ViewCamera, TheRayThroughTheCentreHitsTheTargetAndPickingFindsTheNearestPointOnIt) {
  drape::render::Camera start;
  start.eye = drape::Vec3(0, 1, 3);
  start.target = drape::Vec3(0, 1, 0);
  const drape::view::OrbitCamera camera(start);
  const drape::Vec3 centre = camera.ray(320, 240, 640, 480);
  EXPECT_LT((centre - drape::Vec3(0, 0, -1)).norm(), 1e-5f);
  EXPECT_GT(camera.ray(600, 240, 640, 480).x(), 0.1f);  // right of centre looks right
  EXPECT_GT(camera.ray(320, 10, 640, 480).y(), 0.1f);   // the top of the window looks up
  const std::vector<drape::Vec3> points = {{0, 1, -1}, {0, 1, 1}, {0.5f, 1, 2}, {0, 1, 5}};
  // Two points lie on the ray in front of the eye: the nearer wins; the one behind the eye and the
  // one off the ray never do.
  EXPECT_EQ(drape::view::pick_point(points, start.eye, centre, 0.02f), std::optional<std::size_t>(1));
  EXPECT_EQ(drape::view::pick_point(points, start.eye, drape::Vec3(0, 1, 0), 0.02f), std::nullopt);
}

TEST(ViewPicking, SolidsAreFoundAlongTheRayAndPlanesAreLeftOut) {
  using drape::Vec3;
  std::vector<drape::Solid> solids;
  solids.emplace_back("ground", drape::Shape{drape::Plane{}, {}});
  drape::Transform far, near;
  far.translation = Vec3(0, 0, -2);
  near.translation = Vec3(0, 0, -1);
  solids.emplace_back("far", drape::Shape{drape::Sphere{0.25f}, far});
  solids.emplace_back("near", drape::Shape{drape::Sphere{0.25f}, near});
  const Vec3 eye(0, 0.1f, 1);
  const auto hit = drape::view::pick_solid(solids, eye, Vec3(0, 0, -1), 10.0f);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->solid, 2u);
  // The ray at height 0.1 meets the sphere of radius 0.25 at z = -1 + sqrt(0.25^2 - 0.1^2).
  EXPECT_NEAR(hit->distance, 2.0f - std::sqrt(0.0625f - 0.01f), 2e-3f);
  EXPECT_FALSE(drape::view::pick_solid(solids, eye, Vec3(0, -1, 0), 10.0f).has_value())
      << "straight down onto the ground plane: planes are not picked";
  EXPECT_FALSE(drape::view::pick_solid(solids, eye, Vec3(1, 0, 0), 10.0f).has_value());
  EXPECT_FALSE(drape::view::pick_solid(solids, eye, Vec3(0, 0, -1), 1.5f).has_value()) << "beyond the reach";
}

TEST(ViewOverlay, MarksTheContactsTheSearchAndTheVerticesInside) {
  using drape::Vec3;
  drape::io::Scene s = drape::io::load_scene(drape_test::kScenes + "sphere.json", {"cloth.resolution=16"});
  const drape::ClothTopology topology = drape::build_topology(s.cloth);
  drape::ClothState state = drape::make_state(s.cloth, s.mass, s.pins);
  drape::release(state, s.initial_velocity, s.step);
  drape::Stepper stepper(topology, s.solids, s.step);
  for (int frame = 0; frame < 40; ++frame) stepper.frame(state);  // lying on the sphere at 0.4 s
  state.x[0] = Vec3(0, 0, 0);  // one vertex at the sphere's centre: inside

  drape::view::OverlayOptions all;
  all.contacts = all.search = all.penetration = all.wireframe = true;
  drape::render::Overlay overlay;
  const Vec3 shift(2, 0, 0);
  const drape::view::OverlayCounts counts = drape::view::build_overlay(
      topology, state.x, stepper.contacts(), stepper.solids(), all, 0.05f, shift, overlay);
  // The sheet lies over the sphere: some triangles touch it, the hanging ones are culled.
  EXPECT_GT(counts.contacts, 10u);
  EXPECT_GT(counts.found, 10u);
  EXPECT_GT(counts.culled, 10u);
  EXPECT_EQ(counts.culled + counts.searched + counts.found, topology.triangles.size());
  EXPECT_EQ(counts.penetrating, 1u);
  ASSERT_EQ(overlay.on_top.positions.size(), 1u);
  EXPECT_TRUE(overlay.on_top.positions[0].isApprox(shift));
  EXPECT_EQ(overlay.on_top.colours[0], drape::view::overlay_colour::kPenetrating);
  // A contact is a point and a normal; the wireframe is every edge; tinted triangles three corners.
  EXPECT_EQ(overlay.points.positions.size(), counts.contacts);
  EXPECT_EQ(overlay.lines.positions.size(), 2 * counts.contacts + 2 * topology.edges.size());
  EXPECT_EQ(overlay.triangles.positions.size(), 3 * (counts.searched + counts.found));
  // Each normal starts on its contact point (shifted) and points out of the sphere.
  const Vec3 base = overlay.points.positions[0] - shift;
  for (std::size_t k = 0; k + 1 < overlay.lines.positions.size(); k += 2)
    if (overlay.lines.positions[k].isApprox(overlay.points.positions[0])) {
      const Vec3 normal = (overlay.lines.positions[k + 1] - overlay.lines.positions[k]) / 0.05f;
      EXPECT_GT(normal.dot(base.normalized()), 0.9f);
      break;
    }

  drape::render::Overlay none;
  const auto nothing = drape::view::build_overlay(topology, state.x, stepper.contacts(), stepper.solids(), {}, 0.05f,
                                                  Vec3::Zero(), none);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(nothing.contacts + nothing.found + nothing.penetrating, 0u);
}

namespace {

/// Share of pixels close to the overlays' magenta (edge contacts), which nothing else is drawn in.
double magenta_share(const drape::render::Image& im) {
  std::size_t count = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = im.pixel(x, y);
      if (p[0] > 200 && p[1] < 150 && p[2] > 200) ++count;
    }
  return static_cast<double>(count) / (static_cast<double>(im.width) * im.height);
}

}  // namespace

TEST_F(View, ScriptedOverlaysDragAndRealTimePlayUnderXvfb) {
  ASSERT_EQ(std::system("command -v xvfb-run > /dev/null 2>&1"), 0) << "xvfb-run is missing (scripts/setup.sh)";
  const fs::path plain = dir_ / "plain.png", marked = dir_ / "marked.png", dragged = dir_ / "dragged.png";
  const fs::path script = write("script.txt", "step 40\nscreenshot " + plain.string() +
                                                  "\noverlay all\nscreenshot " + marked.string() +
                                                  "\noverlay off\ndrag 0,0.3,0\nstep 3\nscreenshot " +
                                                  dragged.string() + "\nplay 1\nquit\n");
  const drape_test::Result r = drape_test::run_drape_env(
      "xvfb-run -a -s '-screen 0 1024x768x24'",
      "view " + drape_test::kScenes + "sphere.json --set cloth.resolution=24 --width 480 --height 360 --script " +
          script.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const drape::render::Image a = drape::render::read_png(plain), b = drape::render::read_png(marked),
                             c = drape::render::read_png(dragged);
  EXPECT_LT(magenta_share(a), 1e-4) << "no overlay drawn yet";
  EXPECT_GT(magenta_share(b), 1e-3) << "the edge contacts' normals are drawn";
  EXPECT_GT(changed_share(a, b), 0.01);
  EXPECT_GT(changed_share(a, c), 0.01) << "the sphere was lifted 30 cm, with the sheet on it";
  // play reports the frame rate it managed (how fast is the machine's business, not the test's).
  EXPECT_NE(r.output.find("drape view: played 1.0 s: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frames/s drawn"), std::string::npos) << r.output;
}
