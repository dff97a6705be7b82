// Robustness end to end: every bad input of tests/data/bad/ and of the command line is refused with
// exit code 2, one line and nothing written; runs that go wrong stop naming frame and vertex and
// write no NaN; interrupted runs resume to the same bits; thread counts do not change results.
#include "test_support.hpp"

#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace io = drape::io;
using drape_test::Result;
using drape_test::run_drape;

const fs::path kBad = fs::path(DRAPE_SOURCE_DIR) / "tests" / "data" / "bad";
const std::string kSphere = std::string(DRAPE_SOURCE_DIR) + "/scenes/sphere.json";

std::string read(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

nlohmann::json read_json(const fs::path& file) { return nlohmann::json::parse(read(file)); }

class Robustness : public drape_test::TempDirTest {
};

/// A refusal: exit code 2, one line on the terminal holding `message`, and no output directory
/// `out` (none is given to a resumed run, which writes into the folder it resumes).
void expect_refused(const std::string& args, const std::string& message, const fs::path& out) {
  SCOPED_TRACE(args);
  const Result r = run_drape(out.empty() ? args : args + " --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(r.output.rfind("drape", 0), 0u) << r.output;
  if (!out.empty()) {
    EXPECT_FALSE(fs::exists(out)) << "a refused run wrote " << out;
  }
}

/// `drape run` of the built-in scene with its cloth read from an OBJ file.
std::string mesh_cloth(const std::string& file) {
  return "run --set 'cloth={\"type\": \"mesh\", \"file\": \"" + file + "\"}'";
}

struct BadFile {
  const char* file;
  const char* message;
};

TEST_F(Robustness, EveryBadSceneIsRefused) {
  const std::vector<BadFile> cases = {
      {"malformed.json", ":3:15: invalid JSON"},
      {"unknown_field.json", ": solids.0.radiu: unknown field 'radiu' (did you mean 'radius'?)"},
      {"wrong_type.json", ": time_step: expected a number, got string \"fast\""},
      {"negative_radius.json", ": solids.0.radius: must be > 0, got -0.25"},
      {"zero_substeps.json", ": substeps: must be >= 1, got 0"},
      {"zero_mass.json", ": cloth.total_mass: must be > 0, got 0"},
      {"negative_friction.json", ": solids.0.friction: must be >= 0, got -0.1"},
      {"thick_contact.json", ": contact.thickness: must be <= the cloth's shortest edge (0.032258 m), got 0.05"},
      {"infinite_number.json", ": time_step: must be finite, got 1e999 (beyond double range)"},
      {"too_large.json", ": cloth.resolution: a 16384 x 16384 grid needs about"},
      {"missing_mesh.json", ": cloth.file: cannot load the mesh: "},
  };
  for (const BadFile& c : cases) {
    const std::string file = (kBad / c.file).string();
    expect_refused("run " + file, file + c.message, dir_ / c.file);
  }
}

TEST_F(Robustness, EveryBadMeshIsRefused) {
  const std::vector<BadFile> cases = {
      {"empty.obj", ": the file is empty"},
      {"no_faces.obj", ": no faces"},
      {"nan.obj", ":2: vertex coordinate 'nan' is not a finite float"},
      {"inf.obj", ":3: vertex coordinate 'inf' is not a finite float"},
      {"huge.obj", ":3: vertex coordinate '1e7' is beyond +-1e+06"},
      {"missing_vertex.obj", ": face 2: vertex index 7 is out of range (the file has 3 vertices)"},
      {"non_manifold.obj", ": the edge between vertices 1 and 2 is shared by more than two triangles"},
      {"zero_area.obj", ": no faces with a nonzero area"},
      {"truncated.obj", ":4: a face needs at least three vertices, got 2 (the file ends inside this line: truncated?)"},
      {"binary.obj", ":3: binary data (byte 0x00): not a text OBJ file"},
  };
  for (const BadFile& c : cases) {
    const std::string file = (kBad / c.file).string();
    expect_refused(mesh_cloth(file), "cloth.file: cannot load the mesh: " + file + c.message, dir_ / c.file);
  }
}

TEST_F(Robustness, BadCommandLinesAreRefused) {
  const fs::path blocker = dir_ / "a-file";
  std::ofstream(blocker) << "not a folder";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"run --no-such-option", "--no-such-option"},
      {"run --frames abc", "--frames"},
      {"run --frames 0", "--frames"},
      {"run --threads -2", "--threads"},
      {"run --checkpoint-every -1", "--checkpoint-every"},
      {"run --method sideways", "sideways"},
      {"run --format stl", "stl"},
      {"run --frames 3 --seconds 1", "excludes"},
      {"run " + (dir_ / "missing.json").string(), "missing.json"},
      {"run --set cloth.resolution", "expected KEY=VALUE"},
      {"run --set cloth.resolution=zero", "cloth.resolution: expected an integer N or [columns, rows]"},
      {"run --resume " + dir_.string() + " " + kSphere, "excludes"},
      {"run --resume " + (dir_ / "nowhere").string(), "nowhere"},
      {"run --resume " + dir_.string(), "checkpoint.bin: no checkpoint"},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const bool resume = cases[k].first.find("--resume") != std::string::npos;
    expect_refused(cases[k].first, cases[k].second, resume ? fs::path() : dir_ / ("out" + std::to_string(k)));
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator{}), 1) << "only a-file";
  // An output folder that cannot be created: its parent is a file.
  const Result r = run_drape("run --frames 2 --out " + (blocker / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("cannot create the output directory"), std::string::npos) << r.output;
  EXPECT_EQ(read(blocker), "not a folder");
}

TEST_F(Robustness, MeshRepairsAreReportedAsWarnings) {
  const fs::path mesh = dir_ / "repairable.obj";
  // A quad whose second triangle repeats a vertex by position, plus a zero-area and a repeated face.
  std::ofstream(mesh) << "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nv 1 0 1\nf 1 2 3\nf 1 5 4\nf 1 2 2\nf 3 2 1\n";
  const Result r = run_drape(mesh_cloth(mesh.string()) + " --frames 1 -q --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: " + mesh.string() + ": welded 1 duplicate vertices"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("dropped 1 zero-area triangles (the first is triangle 3)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("dropped 1 repeated triangles (the first is triangle 4)"), std::string::npos) << r.output;
  EXPECT_EQ(read_json(dir_ / "out" / "summary.json")["triangles"], 2);
}

// ---- run-time guards ----

io::Scene small_scene(std::vector<std::string> overrides) {
  overrides.insert(overrides.begin(), {"cloth.resolution=12", "duration=null", "frames=20", "metrics.window=[0.05, 0.2]",
                                       "metrics.penetration_after=0.05"});
  return io::load_builtin_scene(overrides);
}

std::string run_error(const io::Scene& scene) {
  try {
    io::run_scene(scene, {});
  } catch (const io::RunError& e) {
    return e.what();
  }
  ADD_FAILURE() << "the run did not stop";
  return {};
}

TEST(Guards, NonFiniteStateNamesFrameAndVertex) {
  const io::Scene s = small_scene({});
  const drape::ClothTopology topology = drape::build_topology(s.cloth);
  drape::ClothState state = drape::make_state(s.cloth, s.mass, s.pins);
  io::StateGuard guard(topology, s.guards, &s.step);
  EXPECT_NO_THROW(guard.check(state, 1, 0.01f, "x.json"));
  state.v[7].y() = std::numeric_limits<float>::quiet_NaN();
  try {
    guard.check(state, 4, 0.01f, "x.json");
    FAIL() << "no error";
  } catch (const io::RunError& e) {
    EXPECT_STREQ(e.what(), "x.json: the simulation became non-finite at frame 4 (t = 0.04 s), vertex 7; try more "
                           "substeps or a larger compliance");
  }
}

TEST(Guards, SpeedPastTheBoundStops) {
  EXPECT_EQ(run_error(small_scene({"solids=[]", "cloth.velocity=[0, -300, 0]"})),
            "<built-in>: a vertex moves at 300.088 m/s, faster than guards.max_speed (100 m/s), at frame 1 "
            "(t = 0.01 s), vertex 0; try more substeps or a smaller time step (or raise guards.max_speed)");
  // The bound is a scene setting.
  EXPECT_NO_THROW(io::run_scene(small_scene({"cloth.velocity=[0, -300, 0]", "guards.max_speed=1000", "frames=1"}), {}));
}

TEST(Guards, GrowingStretchErrorStops) {
  // A very stretchy sheet hanging from one corner keeps lengthening: with a small limit it trips.
  const std::string message =
      run_error(small_scene({"solids=[]", "cloth.pins=[\"corner:0\"]", "cloth.stretch_compliance=1", "guards.max_strain=0.05"}));
  EXPECT_NE(message.find("the stretch error keeps growing"), std::string::npos) << message;
  EXPECT_NE(message.find(", vertex "), std::string::npos) << message;
  EXPECT_NE(message.find("try \"hierarchy_levels\": 16"), std::string::npos) << "a grid cloth: " << message;
}

// The strain error names the hierarchy only where it is off: `stable` runs it already, and another
// engine's state (nullptr) has no drape remedies.
TEST(Guards, StrainHintNamesTheHierarchyOnlyWhereItIsOff) {
  const io::Scene s = small_scene({});
  const drape::ClothTopology topology = drape::build_topology(s.cloth);
  auto hint = [&](const drape::StepSettings* step) {
    drape::ClothState state = drape::make_state(s.cloth, s.mass, s.pins);
    io::StateGuard guard(topology, s.guards, step);
    try {
      for (int frame = 1; frame <= 10; ++frame) {  // a corner pulled further out every frame
        state.x[0].x() -= 0.5f;
        guard.check(state, frame, 0.01f, "x.json");
      }
    } catch (const io::RunError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("the stretch error keeps growing"), std::string::npos) << message;
      return message.substr(message.find("; try"));
    }
    ADD_FAILURE() << "the guard did not stop";
    return std::string();
  };
  drape::StepSettings step = s.step;
  step.method = drape::ResponseMethod::Proposed;
  EXPECT_EQ(hint(&step), "; try \"hierarchy_levels\": 16, more iterations or substeps (or raise guards.max_strain)");
  step.method = drape::ResponseMethod::Stable;
  EXPECT_EQ(hint(&step), "; try more iterations or substeps (or raise guards.max_strain)");
  EXPECT_EQ(hint(nullptr), "; try more iterations or substeps (or raise guards.max_strain)");
}

TEST_F(Robustness, AFailedRunKeepsItsFramesAndWritesNoNaN) {
  const fs::path out = dir_ / "fail";
  const Result r = run_drape("run " + kSphere + " -q --set cloth.resolution=12 --set guards.max_speed=3 --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("faster than guards.max_speed (3 m/s), at frame "), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_TRUE(fs::exists(out / "frames" / "00000.obj"));
  EXPECT_TRUE(fs::exists(out / "frames" / "00010.obj"));  // 3 m/s is reached after 0.3 s of free fall
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    if (!entry.is_regular_file() || entry.path().extension() == ".bin") continue;
    const std::string text = read(entry.path());
    EXPECT_EQ(text.find("nan"), std::string::npos) << entry.path();
    EXPECT_EQ(text.find("inf"), std::string::npos) << entry.path();
  }
}

// ---- interrupting and resuming ----

/// Two run directories hold the same run: every frame and metrics.csv byte for byte, and the same
/// summary but for timings and thread counts.
void expect_same_run(const fs::path& a, const fs::path& b) {
  std::vector<std::string> frames;
  for (const auto& entry : fs::directory_iterator(a / "frames")) frames.push_back(entry.path().filename().string());
  EXPECT_EQ(std::distance(fs::directory_iterator(b / "frames"), fs::directory_iterator{}),
            static_cast<std::ptrdiff_t>(frames.size()));
  // Compared whole, reported by name: the files run to kilobytes.
  for (const std::string& f : frames) ASSERT_TRUE(read(a / "frames" / f) == read(b / "frames" / f)) << f << " differs";
  EXPECT_TRUE(read(a / "metrics.csv") == read(b / "metrics.csv")) << "metrics.csv differs";
  nlohmann::json sa = read_json(a / "summary.json"), sb = read_json(b / "summary.json");
  for (nlohmann::json* s : {&sa, &sb}) {
    for (const char* key : {"time_s", "wall_time_s", "threads"}) s->erase(key);
    (*s)["metrics"].erase("ms_per_frame");
  }
  EXPECT_EQ(sa, sb);
  EXPECT_FALSE(fs::exists(b / "checkpoint.bin"));
}

io::RunOptions writing_to(const fs::path& dir) {
  io::prepare_output_dir(dir, false);
  io::RunOptions options;
  options.out_dir = dir;
  options.checkpoint_every = 4;
  return options;
}

// The stepper's own state goes into the checkpoint too: its clock (a moving solid is placed by it),
// for `stable`, the last search's contacts, which the next substep's solve projects, and where the
// descents of the search before ended (the sphere searched by descent), which the next starts from.
TEST_F(Robustness, AnInterruptedRunResumesToTheSameBits) {
  const io::Scene sphere = small_scene({});
  const io::Scene stable = small_scene({"method=stable", "cloth.resolution=32", "cloth.translation=[0,0.26,0]"});
  const io::Scene descent = small_scene({"contact.closed_form=false", "cloth.translation=[0,0.26,0]"});
  const io::Scene rising = io::load_scene(std::string(DRAPE_SOURCE_DIR) + "/scenes/rising_plane.json",
                                          {"cloth.resolution=12", "cloth.translation=[0,-0.27,0]", "duration=null",
                                           "frames=20", "metrics.window=[0.05, 0.2]", "metrics.penetration_after=0.05"});
  for (const io::Scene* scene : {&sphere, &stable, &rising, &descent}) {
    const std::string name = scene->name + "_" + std::string(drape::to_string(scene->step.method)) +
                             (scene->step.contact.closed_form ? "" : "_descent");
    SCOPED_TRACE(name);
    const fs::path whole = dir_ / (name + "_whole"), parts = dir_ / (name + "_parts");
    io::run_scene(*scene, writing_to(whole));

    std::atomic<bool> stop{false};
    io::RunOptions options = writing_to(parts);
    options.stop = &stop;
    options.on_frame = [&](int done, int) { stop = done == 10; };
    const io::RunResult first = io::run_scene(*scene, options);
    EXPECT_TRUE(first.interrupted);
    EXPECT_EQ(first.frames, 10);
    EXPECT_EQ(read_json(parts / "summary.json")["interrupted"], true);

    const io::ResumePoint point = io::prepare_resume(parts);
    EXPECT_EQ(point.checkpoint.frame, 10);
    io::RunOptions rest;
    rest.out_dir = parts;
    const io::RunResult second = io::run_scene(point.scene, rest, &point.checkpoint);
    EXPECT_FALSE(second.interrupted);
    EXPECT_EQ(second.frames, 20);
    expect_same_run(whole, parts);
  }
}

TEST_F(Robustness, ACrashedRunResumesFromItsLastCheckpoint) {
  const io::Scene scene = small_scene({});
  io::run_scene(scene, writing_to(dir_ / "whole"));

  io::RunOptions options = writing_to(dir_ / "crashed");
  options.on_frame = [](int done, int) {
    if (done == 13) throw std::runtime_error("crash");  // no checkpoint, no summary: as a kill would leave it
  };
  EXPECT_THROW(io::run_scene(scene, options), std::runtime_error);
  EXPECT_TRUE(fs::exists(dir_ / "crashed" / "frames" / "00013.obj"));
  const io::ResumePoint point = io::prepare_resume(dir_ / "crashed");
  EXPECT_EQ(point.checkpoint.frame, 12);  // frames 13.. are simulated again
  io::RunOptions rest;
  rest.out_dir = dir_ / "crashed";
  io::run_scene(point.scene, rest, &point.checkpoint);
  expect_same_run(dir_ / "whole", dir_ / "crashed");
}

TEST_F(Robustness, ResumeRefusesAnEditedSceneOrABrokenCheckpoint) {
  std::atomic<bool> stop{true};
  io::RunOptions options = writing_to(dir_ / "run");
  options.stop = &stop;
  io::run_scene(small_scene({}), options);
  const fs::path out = dir_ / "run";
  const std::string checkpoint = read(out / "checkpoint.bin");

  std::ofstream(out / "checkpoint.bin", std::ios::binary) << checkpoint.substr(0, checkpoint.size() / 2);
  Result r = run_drape("run --resume " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("checkpoint.bin: truncated or corrupt checkpoint"), std::string::npos) << r.output;

  std::ofstream(out / "checkpoint.bin", std::ios::binary) << checkpoint;
  std::ofstream(out / "scene.json", std::ios::app) << " ";
  r = run_drape("run --resume " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("scene.json: changed since the checkpoint was written"), std::string::npos) << r.output;
}

/// Starts drape with `args`, waits for `file` to appear, sends `signal`; returns the exit status.
int interrupt_when(const std::vector<std::string>& args, const fs::path& file, int signal) {
  std::vector<char*> argv{const_cast<char*>(DRAPE_BINARY)};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    execv(DRAPE_BINARY, argv.data());
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(file) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, signal);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(Robustness, CtrlCFinishesTheFrameAndResumeCompletesTheRun) {
  const std::vector<std::string> scene = {"run", kSphere, "-q", "--set", "cloth.resolution=40", "--frames", "150"};
  const fs::path parts = dir_ / "parts", whole = dir_ / "whole";
  std::vector<std::string> args = scene;
  args.insert(args.end(), {"--out", parts.string()});
  EXPECT_EQ(interrupt_when(args, parts / "frames" / "00005.obj", SIGINT), 128 + SIGINT);
  const nlohmann::json summary = read_json(parts / "summary.json");
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_LT(summary["frames"].get<int>(), 150);
  EXPECT_TRUE(fs::exists(parts / "checkpoint.bin"));

  const Result resumed = run_drape("run -q --resume " + parts.string());
  EXPECT_EQ(resumed.code, 0) << resumed.output;
  std::string reference;
  for (const std::string& a : scene) reference += a + " ";
  const Result r = run_drape(reference + "-j 1 --out " + whole.string());
  ASSERT_EQ(r.code, 0) << r.output;
  expect_same_run(whole, parts);
}

TEST_F(Robustness, SigtermToo) {
  const fs::path out = dir_ / "out";
  EXPECT_EQ(interrupt_when({"run", kSphere, "-q", "--set", "cloth.resolution=40", "--frames", "150", "--out", out.string()},
                           out / "frames" / "00002.obj", SIGTERM),
            128 + SIGTERM);
  EXPECT_EQ(read_json(out / "summary.json")["interrupted"], true);
}

// ---- determinism ----

TEST_F(Robustness, OneAndTwoThreadsWriteTheSameBits) {
  // Big enough that two threads share the substep (a smaller cloth runs it on one whatever the limit).
  static_assert(64 * 64 >= drape::Stepper::kParallelVertices);
  for (const char* threads : {"1", "2"}) {
    const Result r = run_drape("run " + kSphere + " -q --frames 60 --set cloth.resolution=64 -j " + threads + " --out " +
                           (dir_ / threads).string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  expect_same_run(dir_ / "1", dir_ / "2");
  EXPECT_EQ(read_json(dir_ / "2" / "summary.json")["threads"], 2);
}

}  // namespace
