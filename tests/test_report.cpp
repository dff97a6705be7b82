// drape render and drape compare end to end: images that show the cloth, reports whose tables agree
// with the runs, and refusals of bad input that write nothing.
#include "test_support.hpp"

#include <drape/contact_response.hpp>
#include <drape/io/mesh_io.hpp>
#include <drape/render/image.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace fs = std::filesystem;

namespace {

using drape_test::Result;
using drape_test::run_drape;

class Report : public drape_test::TempDirTest {
 protected:
  const std::string scenes_ = drape_test::kScenes;
};

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Pixels of the cloth: its front (orange) and back (blue) are the only saturated colours; the
/// solids, the ground and the background are grey.
struct ClothPixels {
  double share = 0;
  double mean_y = 0;
};
ClothPixels cloth_pixels(const drape::render::Image& im) {
  ClothPixels c;
  std::size_t count = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = im.pixel(x, y);
      if (std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60) {
        ++count;
        c.mean_y += y;
      }
    }
  c.share = static_cast<double>(count) / (static_cast<double>(im.width) * im.height);
  if (count) c.mean_y /= static_cast<double>(count);
  return c;
}

/// The cells of the markdown table row that starts with `label`.
std::vector<std::string> table_row(const std::string& markdown, const std::string& label) {
  const std::size_t at = markdown.find("| " + label + " |");
  if (at == std::string::npos) return {};
  std::stringstream line(markdown.substr(at, markdown.find('\n', at) - at));
  std::vector<std::string> cells;
  for (std::string cell; std::getline(line, cell, '|');) {
    const std::size_t b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
    if (b != std::string::npos) cells.push_back(cell.substr(b, e - b + 1));
  }
  return cells;
}

}  // namespace

TEST(Ply, ReadsBackWhatWriteMeshWrites) {
  const fs::path file = fs::temp_directory_path() / ("drape-ply-" + std::to_string(std::random_device{}()) + ".ply");
  const std::vector<drape::Vec3> x = {{0, 0, 0}, {1, 0.5f, -2}, {0.25f, 3, 1e-7f}};
  const std::vector<drape::Triangle> t = {{0, 1, 2}};
  drape::io::write_mesh(file, drape::io::MeshFormat::Ply, x, t);
  const drape::ClothMesh m = drape::io::read_mesh(file);
  fs::remove(file);
  ASSERT_EQ(m.positions.size(), 3u);
  EXPECT_EQ(m.positions[1], x[1]);
  EXPECT_EQ(m.positions[2], x[2]);
  EXPECT_EQ(m.triangles, t);
}

TEST_F(Report, RenderedFramesShowTheClothMoving) {
  const fs::path run = dir_ / "plane";
  ASSERT_EQ(run_drape("run " + scenes_ + "plane.json --set cloth.resolution=12 --frames 20 -q --format ply --out " + run.string()).code, 0);
  const Result r = run_drape("render " + run.string() + " --width 200 --height 150 -q");
  ASSERT_EQ(r.code, 0) << r.output;
  const drape::render::Image first = drape::render::read_png(run / "render" / "00000.png");
  const drape::render::Image last = drape::render::read_png(run / "render" / "00020.png");
  ASSERT_EQ(first.width, 200);
  ASSERT_EQ(first.height, 150);
  const ClothPixels a = cloth_pixels(first), b = cloth_pixels(last);
  // A 1 m sheet framed with its surroundings covers a good part of the picture, never all of it.
  EXPECT_GT(a.share, 0.05);
  EXPECT_LT(a.share, 0.8);
  EXPECT_GT(b.share, 0.05);
  // It falls 0.2 m in 0.2 s: it moves down the picture.
  EXPECT_GT(b.mean_y - a.mean_y, 3.0);
}

TEST_F(Report, RunRenderDrawsAsItGoes) {
  const fs::path run = dir_ / "sphere";
  const Result r = run_drape("run " + scenes_ + "sphere.json --set cloth.resolution=8 --frames 3 -q --render --out " + run.string());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"00000.png", "00003.png"}) {
    const drape::render::Image im = drape::render::read_png(run / "render" / f);
    EXPECT_EQ(im.width, 800);
    EXPECT_GT(cloth_pixels(im).share, 0.02) << f;
  }
}

TEST_F(Report, RenderRefusesBadInputAndWritesNothing) {
  Result r = run_drape("render " + (dir_ / "missing").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("missing: not a run directory"), std::string::npos) << r.output;
  const fs::path run = dir_ / "plane";
  ASSERT_EQ(run_drape("run " + scenes_ + "plane.json --frames 1 -q --out " + run.string()).code, 0);
  r = run_drape("render " + run.string() + " --camera 1,2,x,0,0,0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--camera: 'x' is not a number"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(run / "render"));
}

TEST_F(Report, CompareWritesReportPlotsAndStillsThatAgreeWithTheRuns) {
  const fs::path out = dir_ / "compare";
  const Result r = run_drape("compare " + scenes_ + "plane.json --n 6 -q --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string md = read_text(out / "report.md");
  if (md.find("plots skipped") != std::string::npos)
    GTEST_SKIP() << "python3-matplotlib is missing (scripts/setup.sh installs it): the plots cannot be checked";

  ASSERT_TRUE(fs::is_regular_file(out / "report.html"));
  const std::string html = read_text(out / "report.html");
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_EQ(html.find("src=\"plane/"), std::string::npos) << "the HTML must not link images";
  const auto methods = drape::all_response_methods();
  const int columns = static_cast<int>(methods.size());
  for (drape::ResponseMethod m : methods) {
    const std::string method(drape::to_string(m));
    EXPECT_TRUE(fs::is_regular_file(out / "plane" / method / "metrics.csv")) << method;
    EXPECT_TRUE(fs::is_regular_file(out / "plane" / method / "summary.json")) << method;
  }
  // Every image is a valid PNG of its size: plots 800 x 450; stills 5 rows x one column per method
  // of 320 x 240 with 4 px gaps.
  const std::map<std::string, std::pair<int, int>> sizes = {{"centre_y.png", {800, 450}},
                                                            {"mean_displacement.png", {800, 450}},
                                                            {"contact_normal.png", {800, 450}},
                                                            {"stills.png", {columns * 320 + (columns - 1) * 4, 5 * 240 + 4 * 4}}};
  for (const auto& [name, size] : sizes) {
    const fs::path file = out / "plane" / name;
    ASSERT_TRUE(fs::is_regular_file(file)) << file;
    const drape::render::Image im = drape::render::read_png(file);
    EXPECT_EQ(im.width, size.first) << name;
    EXPECT_EQ(im.height, size.second) << name;
    EXPECT_NE(md.find("(plane/" + name + ")"), std::string::npos) << name;
  }
  EXPECT_FALSE(fs::exists(out / "plane" / "downhill.png")) << "the plane has no downhill direction";

  // The table's jitter ratio is the ratio of the two runs' summary.json values (3 digits). Columns:
  // metric, unit, one per method, then each method but the baseline against the baseline.
  auto jitter = [&](const char* method) {
    std::ifstream in(out / "plane" / method / "summary.json");
    return nlohmann::json::parse(in)["metrics"]["jitter_rms"].get<double>();
  };
  const std::vector<std::string> row = table_row(md, "`jitter_rms`");
  ASSERT_EQ(row.size(), 2u + 2u * methods.size() - 1u);
  ASSERT_EQ(methods[1], drape::ResponseMethod::Proposed);
  const double expected = jitter("proposed") / jitter("baseline");
  const std::string& ratio = row[2 + methods.size()];
  EXPECT_NEAR(std::stod(ratio), expected, 5e-3 * std::abs(expected) + 1e-12) << ratio;
  EXPECT_NEAR(std::stod(row[2]), jitter("baseline"), 5e-3 * jitter("baseline"));

  // A response that corrected no vertex (stable's contacts in the solve can hold them all) has no
  // cost per corrected vertex: n/a, not 0.
  const std::vector<std::string> per_vertex = table_row(md, "contact response per corrected vertex");
  ASSERT_EQ(per_vertex.size(), row.size());
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const std::string method(drape::to_string(methods[k]));
    std::ifstream csv(out / "plane" / method / "metrics.csv");
    std::string line;
    std::getline(csv, line);  // t,mean_displacement,centre_y,contacts,...
    long corrected = 0;
    while (std::getline(csv, line)) {
      std::stringstream cells(line);
      std::string cell;
      for (int c = 0; c <= 3; ++c) std::getline(cells, cell, ',');
      corrected += std::stol(cell);
    }
    EXPECT_EQ(per_vertex[2 + k] == "n/a", corrected == 0) << method << ": " << per_vertex[2 + k] << ", " << corrected
                                                           << " corrections";
  }
}

TEST_F(Report, CompareRefusesBadInputAndWritesNothing) {
  const fs::path out = dir_ / "compare";
  for (const std::string& args : {"compare " + scenes_ + "plane.json --sweep substeps",
                                  "compare " + scenes_ + "plane.json --sweep substeps=1,,2",
                                  "compare " + scenes_ + "plane.json --sweep cloth.resolutin=4,8",
                                  "compare " + scenes_ + "plane.json --sweep substeps=0",
                                  "compare " + (dir_ / "none.json").string()}) {
    const Result r = run_drape(args + " --out " + out.string());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << "one line: " << r.output;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}
