// drape view: its script parser, and the viewer itself driven by a script under a virtual X server
// (Xvfb, installed by scripts/setup.sh), plus its refusal to start without a display.
#include "test_support.hpp"

#include <drape/render/image.hpp>
#include <drape/view/orbit.hpp>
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
