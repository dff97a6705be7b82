// `drape bench` end to end: the JSON's figures under the METRICS.md names and their consistency,
// a failed configuration beside working ones, refusals. No assertion on how fast anything is.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace {

using drape_test::Result;
Result drape(const std::string& args) { return drape_test::run_drape(args); }

class Bench : public drape_test::TempDirTest {};

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST_F(Bench, JsonHasTheMetricsNamesAndConsistentFigures) {
  const fs::path json = dir_ / "bench.json";
  // plane by name, sphere by path; two runs of each configuration.
  const Result r = drape("bench --scenes plane," + drape_test::kScenes +
                         "sphere.json --n 16 --threads 1 --frames 5 "
                         "--repeat 2 --method baseline,proposed --json " +
                         json.string());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* column : {"median", "Mvertex-substeps/s", "peak RSS MiB", "contact search", "jitter_rms",
                             "max_penetration", "max_strain", "apply: baseline"})
    EXPECT_NE(r.output.find(column), std::string::npos) << column;

  const nlohmann::json doc = read_json(json);
  ASSERT_EQ(doc["runs"].size(), 4u);
  std::vector<std::string> seen;
  for (const nlohmann::json& row : doc["runs"]) {
    SCOPED_TRACE(row.dump());
    seen.push_back(row["scene"].get<std::string>() + "/" + row["method"].get<std::string>());
    EXPECT_EQ(row["status"], "ok");
    EXPECT_EQ(row["engine"], "drape");
    EXPECT_EQ(row["N"], 16);
    EXPECT_EQ(row["vertices"], 256);
    EXPECT_EQ(row["threads"], 1);
    EXPECT_EQ(row["runs"], 2);
    EXPECT_EQ(row["frames"], 10);
    for (const char* metric : {"ms_per_frame", "max_penetration", "jitter_rms", "normal_std", "normal_speed_rms",
                               "slide_accel", "slide_accel_ratio", "max_strain"})
      EXPECT_TRUE(row.contains(metric)) << metric;

    const double median = row["ms_per_frame"], low = row["ms_per_frame_min"], high = row["ms_per_frame_max"],
                 mean = row["ms_per_frame_mean"];
    EXPECT_GT(low, 0.0);
    EXPECT_LE(low, median);
    EXPECT_LE(median, high);
    EXPECT_LE(low, mean);
    EXPECT_LE(mean, high);
    // vertices x substeps x frames over the frames' summed time = vertices x substeps / mean frame time.
    const double expected_rate = 256.0 * 5.0 / (1e-3 * mean);
    EXPECT_NEAR(row["vertex_substeps_per_s"].get<double>(), expected_rate, 1e-9 * expected_rate);

    // The stepper's phases and the rest of its time make up the frame; the phases are most of it.
    const nlohmann::json& ms = row["time_ms_per_frame"];
    const double phases = ms["predict"].get<double>() + ms["constraints"].get<double>() +
                          ms["contact_search"].get<double>() + ms["response"].get<double>();
    EXPECT_NEAR(phases + ms["other"].get<double>(), mean, 1e-9 * mean);
    EXPECT_GE(ms["other"].get<double>(), -1e-9 * mean);
    EXPECT_LT(ms["other"].get<double>(), 0.25 * mean);
    EXPECT_GT(ms["metrics"].get<double>(), 0.0);
    double percent = 0;
    for (const auto& [phase, value] : row["time_percent"].items()) percent += value.get<double>();
    EXPECT_NEAR(percent, 100.0, 1e-9);

    EXPECT_GT(row["peak_rss_mib"].get<double>(), 0.0);
    for (const char* counter : {"elements", "culled", "searched", "in_contact", "mean_descent_iterations", "descended", "tips"})
      EXPECT_TRUE(row["contact_search_per_substep"].contains(counter)) << counter;
  }
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(seen, (std::vector<std::string>{"plane/baseline", "plane/proposed", "sphere/baseline", "sphere/proposed"}));

  // Each other response's median against proposed's of the same scene (issue 8's cost measure).
  EXPECT_NE(r.output.find("Against proposed"), std::string::npos);
  for (const nlohmann::json& row : doc["runs"]) {
    SCOPED_TRACE(row.dump());
    if (row["method"] == "proposed") {
      EXPECT_FALSE(row.contains("ms_per_frame_to_proposed"));
      continue;
    }
    const auto proposed = std::find_if(doc["runs"].begin(), doc["runs"].end(), [&](const nlohmann::json& o) {
      return o["method"] == "proposed" && o["scene"] == row["scene"];
    });
    ASSERT_NE(proposed, doc["runs"].end());
    EXPECT_NEAR(row["ms_per_frame_to_proposed"].get<double>(),
                row["ms_per_frame"].get<double>() / (*proposed)["ms_per_frame"].get<double>(), 1e-9);
  }

  // The response overhead: one row per scene, N and thread count, on a contact set at rest.
  ASSERT_EQ(doc["response_overhead"].size(), 2u);
  for (const nlohmann::json& o : doc["response_overhead"]) {
    SCOPED_TRACE(o.dump());
    EXPECT_EQ(o["status"], "ok");
    EXPECT_EQ(o["frame"], 150);
    EXPECT_GT(o["corrected_vertices"].get<int>(), 0);
    for (const char* measure : {"apply_response", "response_step"}) {
      const nlohmann::json& t = o[measure];
      EXPECT_GT(t["samples"].get<int>(), 0) << measure;
      EXPECT_NEAR(t["ratio"].get<double>(), t["proposed_ns"].get<double>() / t["baseline_ns"].get<double>(), 1e-9)
          << measure;
    }
  }
}

TEST_F(Bench, AFailedConfigurationIsReportedBesideTheOthers) {
  // A guard that trips at the first frame: a released sheet is faster than 1 cm/s within it.
  std::ifstream plane(drape_test::kScenes + "plane.json");
  nlohmann::json scene = nlohmann::json::parse(plane);
  scene["name"] = "tripping";
  scene["guards"] = {{"max_speed", 0.01}};
  const fs::path file = write("tripping.json", scene.dump());
  const fs::path json = dir_ / "bench.json";
  const Result r = drape("bench --scenes plane," + file.string() + " --n 16 --threads 1 --frames 3 --repeat 2 --json " +
                         json.string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("failed: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("guards.max_speed"), std::string::npos) << r.output;
  const nlohmann::json doc = read_json(json);
  ASSERT_EQ(doc["runs"].size(), 2u);
  EXPECT_EQ(doc["runs"][0]["status"], "ok");
  EXPECT_EQ(doc["runs"][0]["runs"], 2);
  EXPECT_EQ(doc["runs"][1]["status"], "failed");
  EXPECT_EQ(doc["runs"][1]["runs"], 0);
  EXPECT_NE(doc["runs"][1]["error"].get<std::string>().find("guards.max_speed"), std::string::npos);
}

TEST_F(Bench, TimesAStretchingSheetUnlessSetTurnsTheStrainGuardOn) {
  // One pass per substep lets a fine sheet stretch past any fixed bound while it lands (the sphere
  // at N = 128 passes 100 %): the bench times it and reports max_strain. Here a bound of 1e-6,
  // which `drape run` stops at within 0.2 s, stands for that.
  std::ifstream sphere(drape_test::kScenes + "sphere.json");
  nlohmann::json scene = nlohmann::json::parse(sphere);
  scene["name"] = "tight";
  scene["guards"] = {{"max_strain", 1e-6}};
  scene["metrics"] = {{"window", {0.3, 0.4}}};  // landed by then: max_strain is taken over the window
  const fs::path file = write("tight.json", scene.dump());
  const fs::path json = dir_ / "bench.json";
  const std::string args = "bench --scenes " + file.string() + " --n 16 --threads 1 --frames 40 --repeat 1 --json " +
                           json.string();
  const Result timed = drape(args);
  ASSERT_EQ(timed.code, 0) << timed.output;
  const nlohmann::json doc = read_json(json);
  EXPECT_EQ(doc["runs"][0]["status"], "ok");
  EXPECT_GT(doc["runs"][0]["max_strain"].get<double>(), 1e-6);
  const Result guarded = drape(args + " --set guards.max_strain=1e-6");
  EXPECT_EQ(guarded.code, 1) << guarded.output;
  EXPECT_NE(guarded.output.find("guards.max_strain 1e-06"), std::string::npos) << guarded.output;
}

TEST_F(Bench, BadOptionsExitWithTwoAndWriteNothing) {
  const fs::path json = dir_ / "bench.json";
  const std::string common = "bench --frames 2 --repeat 1 ";
  const std::pair<std::string, std::string> cases[] = {
      {"--n 0 --json " + json.string(), "--n"},
      {"--n 16,abc --json " + json.string(), "--n"},
      {"--scenes nosuch --n 16 --json " + json.string(), "nosuch"},
      {"--threads 0 --n 16 --json " + json.string(), "--threads"},
      {"--threads 1000 --n 16 --json " + json.string(), "--threads"},
      {"--method fast --n 16 --json " + json.string(), "--method"},
      {"--n 16 --json " + (dir_ / "missing" / "bench.json").string(), "--json"},
      {"--n 16 --json " + dir_.string(), "--json"},
  };
  for (const auto& [args, named] : cases) {
    SCOPED_TRACE(args);
    const Result r = drape(common + args);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_NE(r.output.find(named), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(json));
  }
  EXPECT_TRUE(fs::is_empty(dir_));  // nor the atomic writer's temporary file
}

TEST_F(Bench, VsBulletRunsBulletOrSaysItIsMissing) {
  const fs::path json = dir_ / "bench.json";
  const Result r =
      drape("bench --scenes plane --n 16 --threads 1 --frames 2 --repeat 1 --vs bullet --json " + json.string());
  if (r.code == 2) {
    EXPECT_NE(r.output.find("this drape was built without Bullet (install libbullet-dev and reconfigure)"),
              std::string::npos)
        << r.output;
    EXPECT_FALSE(fs::exists(json));
    return;
  }
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json doc = read_json(json);
  ASSERT_EQ(doc["runs"].size(), 2u);
  EXPECT_EQ(doc["runs"][1]["engine"], "bullet");
  EXPECT_EQ(doc["runs"][1]["status"], "ok");
}
