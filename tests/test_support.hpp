#pragma once
// What the end-to-end and file tests share: running the drape binary as a user would, and a fresh
// folder per test.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace drape_test {

struct Result {
  int code;            // exit code, -1 when it did not exit normally
  std::string output;  // stdout and stderr
};

/// `PREFIX drape ARGS` through the shell, stdout and stderr together; PREFIX wraps the binary (an
/// `env` that changes its environment, `xvfb-run`).
inline Result run_drape_env(const std::string& prefix, const std::string& args) {
  const std::string cmd = prefix + " " + std::string(DRAPE_BINARY) + " " + args + " 2>&1";
  Result r{-1, ""};
  if (FILE* p = popen(cmd.c_str(), "r")) {
    std::array<char, 4096> buf{};
    while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) r.output.append(buf.data(), n);
    const int status = pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  return r;
}

/// `drape ARGS` through the shell, stdout and stderr together.
inline Result run_drape(const std::string& args) { return run_drape_env("", args); }

/// The shipped scenes, with a trailing slash.
inline const std::string kScenes = std::string(DRAPE_SOURCE_DIR) + "/scenes/";

/// The override that gives scenes/mesh.json the torus knot the build under test writes (each
/// build writes its own, into its meshes/ folder).
inline const std::string kThisBuildsKnot = "solids.0.file=" DRAPE_BINARY_DIR "/meshes/torus_knot.obj";

/// The overrides that load a shipped scene in the build under test: scenes/mesh.json names the
/// torus knot the release build writes (build/release/meshes), and every other build (the
/// sanitizers') loads its own instead.
inline std::vector<std::string> overrides_for_this_build(const std::string& scene_name) {
  namespace fs = std::filesystem;
  const bool release = fs::weakly_canonical(fs::path(DRAPE_SOURCE_DIR) / "build/release") ==
                       fs::weakly_canonical(DRAPE_BINARY_DIR);
  if (scene_name != "mesh" || release) return {};
  return {kThisBuildsKnot};
}

/// A fixture with a fresh folder under the system temp directory (named after the process and the
/// test, so parallel ctest runs never share one), removed after the test.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("drape_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name() + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// Writes `text` to a file of the test's folder, byte for byte.
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const std::filesystem::path file = dir_ / name;
    std::ofstream(file, std::ios::binary) << text;
    return file;
  }

  std::filesystem::path dir_;
};

}  // namespace drape_test
