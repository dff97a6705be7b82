// The drape command line end to end: run, outputs, refusals and exit codes.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;

namespace {

using drape_test::Result;
Result drape(const std::string& args) { return drape_test::run_drape(args); }

class Cli : public drape_test::TempDirTest {
 protected:
  const std::string scenes_ = drape_test::kScenes;
};

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST_F(Cli, HelpAndVersion) {
  const Result help = drape("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.output.find("run"), std::string::npos);
  const Result run_help = drape("run --help");
  EXPECT_EQ(run_help.code, 0);
  for (const char* option : {"--method", "--out", "--frames", "--seconds", "--format", "--threads", "--set", "--quiet",
                             "--force"})
    EXPECT_NE(run_help.output.find(option), std::string::npos) << option;
  const Result version = drape("--version");
  EXPECT_EQ(version.code, 0);
  EXPECT_NE(version.output.find("drape "), std::string::npos);
}

TEST_F(Cli, RunWritesFramesMetricsAndSummary) {
  const fs::path out = dir_ / "plane";
  const Result r = drape("run " + scenes_ + "plane.json --method baseline --frames 20 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "frames" / "00000.obj"));
  EXPECT_TRUE(fs::exists(out / "frames" / "00020.obj"));
  EXPECT_FALSE(fs::exists(out / "frames" / "00021.obj"));
  const nlohmann::json summary = read_json(out / "summary.json");
  EXPECT_EQ(summary["method"], "baseline");
  EXPECT_EQ(summary["scene"], "plane");
  EXPECT_EQ(summary["frames"], 20);
  EXPECT_EQ(summary["substeps"], 5);
  EXPECT_EQ(summary["N"], 32);
  for (const char* metric : {"ms_per_frame", "max_penetration", "jitter_rms", "normal_std", "normal_speed_rms",
                             "slide_accel", "slide_accel_ratio", "max_strain"})
    EXPECT_TRUE(summary["metrics"].contains(metric)) << metric;
  std::ifstream csv(out / "metrics.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "t,mean_displacement,centre_y,contacts,penetration,contact_normal_rms,downhill");
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 20 * 5);
  EXPECT_EQ(read_json(out / "scene.json")["method"], "baseline");
}

TEST_F(Cli, BuiltInDefaultSceneAndPly) {
  const fs::path out = dir_ / "default";
  const Result r = drape("run --seconds 0.05 --format ply --quiet --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(r.output.empty()) << "--quiet prints nothing: " << r.output;
  EXPECT_TRUE(fs::exists(out / "frames" / "00005.ply"));
  EXPECT_EQ(read_json(out / "summary.json")["scene"], "default");
}

TEST_F(Cli, SetOverridesAnyField) {
  const fs::path out = dir_ / "n8";
  const Result r = drape("run " + scenes_ + "sphere.json --frames 2 --set cloth.resolution=8 --set solids.0.friction=0.3 "
                         "--out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(read_json(out / "summary.json")["vertices"], 64);
  EXPECT_EQ(read_json(out / "scene.json")["solids"][0]["friction"], 0.3);
}

TEST_F(Cli, RefusesANonEmptyOutputDirectoryUnlessForced) {
  const fs::path out = dir_ / "busy";
  fs::create_directories(out);
  std::ofstream(out / "keep.txt") << "user data";
  const Result refused = drape("run " + scenes_ + "plane.json --frames 2 --out " + out.string());
  EXPECT_EQ(refused.code, 2);
  EXPECT_NE(refused.output.find("not empty"), std::string::npos) << refused.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  const Result forced = drape("run " + scenes_ + "plane.json --frames 2 --force --out " + out.string());
  EXPECT_EQ(forced.code, 0) << forced.output;
  EXPECT_TRUE(fs::exists(out / "summary.json"));
}

TEST_F(Cli, BadSceneExitsWithTwoAndWritesNothing) {
  const fs::path scene = dir_ / "bad.json";
  std::ofstream(scene) << R"({"solids": [{"type": "sphere", "radius": -1}]})";
  const fs::path out = dir_ / "bad-out";
  const Result r = drape("run " + scene.string() + " --out " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bad.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("solids.0.radius"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(Cli, BadOptionsExitWithTwo) {
  EXPECT_EQ(drape("run --method sideways").code, 2);
  EXPECT_EQ(drape("run --frames -3").code, 2);
  EXPECT_EQ(drape("run --frames 3 --seconds 1").code, 2);
  EXPECT_EQ(drape("run --no-such-option").code, 2);
  EXPECT_EQ(drape("run " + (dir_ / "missing.json").string()).code, 2);
  EXPECT_EQ(drape("run --set cloth.resolution=zero --out " + (dir_ / "x").string()).code, 2);
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(Cli, SdfBuildsAVdbAndRefusesOpenMeshes) {
  const std::string meshes = std::string(DRAPE_SHARED_DIR) + "/meshes/";
  const fs::path vdb = dir_ / "spot.vdb";
  const Result r = drape("sdf " + meshes + "spot.obj --voxel 0.05 --out " + vdb.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(vdb));
  for (const char* part : {"5856 triangles, closed", "active voxels", "MB", "built in"})
    EXPECT_NE(r.output.find(part), std::string::npos) << part << " in\n" << r.output;
  const Result open = drape("sdf " + meshes + "teapot.obj --out " + (dir_ / "teapot.vdb").string());
  EXPECT_EQ(open.code, 2);
  EXPECT_NE(open.output.find("teapot.obj is not closed: 160 open edges"), std::string::npos) << open.output;
  EXPECT_FALSE(fs::exists(dir_ / "teapot.vdb"));
}

// Each drop is the scene a user gets with the same --set, moved by its offset: its figures are
// those of `drape run` there, to the bit. On the sphere the drops differ, and the baseline trembles
// several times more than the proposed response.
TEST_F(Cli, DropsRunEachResponseFromNearbyStarts) {
  const fs::path json_file = dir_ / "drops.json";
  const std::string common = " --set cloth.resolution=16";
  const Result r = drape("drops " + scenes_ + "sphere.json -m baseline,proposed --drops 3 --spacing 0.003 --jobs 2 --json " +
                         json_file.string() + common);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("3 drops 3 mm apart"), std::string::npos) << r.output;
  const nlohmann::json report = read_json(json_file);
  ASSERT_EQ(report["methods"].size(), 2u);
  std::vector<double> gmean;
  for (const nlohmann::json& method : report["methods"]) {
    ASSERT_EQ(method["drops"].size(), 3u);
    EXPECT_EQ(method["drops_ok"], 3);
    double log_sum = 0.0;
    for (int k = 0; k < 3; ++k) {
      const nlohmann::json& drop = method["drops"][k];
      EXPECT_EQ(drop["offset"], nlohmann::json::array({0.003 * k, 0.0, 0.0})) << drop;
      log_sum += std::log(drop["metrics"]["jitter_rms"].get<double>());
      if (k != 2) continue;  // one drop run again by hand: the last, the furthest moved
      const fs::path out = dir_ / ("run-" + method["method"].get<std::string>());
      const Result run = drape("run " + scenes_ + "sphere.json -q -m " + method["method"].get<std::string>() +
                               " --set cloth.translation=[0.006,0.35,0] -o " + out.string() + common);
      ASSERT_EQ(run.code, 0) << run.output;
      const nlohmann::json metrics = read_json(out / "summary.json")["metrics"];
      for (const char* name : {"jitter_rms", "max_penetration", "max_strain", "normal_std"})
        EXPECT_EQ(drop["metrics"][name], metrics[name]) << method["method"] << " " << name;
    }
    EXPECT_NEAR(method["jitter_rms_gmean"].get<double>(), std::exp(log_sum / 3.0),
                1e-6 * method["jitter_rms_gmean"].get<double>());  // the drops' figures are floats, written shortest
    EXPECT_LE(method["jitter_rms_min"].get<double>(), method["jitter_rms_gmean"].get<double>());
    EXPECT_GE(method["jitter_rms_max"].get<double>(), method["jitter_rms_gmean"].get<double>());
    EXPECT_LT(method["jitter_rms_min"].get<double>(), method["jitter_rms_max"].get<double>()) << "the drops differ";
    gmean.push_back(method["jitter_rms_gmean"].get<double>());
  }
  EXPECT_GT(gmean[0], 2.0 * gmean[1]) << "baseline " << gmean[0] << " against proposed " << gmean[1];
}

TEST_F(Cli, DropsRefuseBadInputBeforeRunning) {
  const fs::path json_file = dir_ / "drops.json";
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--drops 0", "--drops"},
      {"--spacing -1", "--spacing"},
      {"-m gentle", "--method"},
      {"--jobs 2 --threads 2", "--jobs 2 runs each drop on one thread"},
      {"--set cloth.resolution=1", "cloth.resolution"},
      {"--json " + dir_.string(), "is a directory"},
  };
  for (const Case& c : cases) {
    const Result r = drape("drops " + scenes_ + "plane.json --frames 5 " + c.args);
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << ": " << r.output;
  }
  EXPECT_FALSE(fs::exists(json_file));
}
