#pragma once
// Runs the drape binary as a user would, for the end-to-end tests.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace drape_test {

struct Result {
  int code;            // exit code, -1 when it did not exit normally
  std::string output;  // stdout and stderr
};

/// `drape ARGS` through the shell, stdout and stderr together.
inline Result run_drape(const std::string& args) {
  const std::string cmd = std::string(DRAPE_BINARY) + " " + args + " 2>&1";
  Result r{-1, ""};
  if (FILE* p = popen(cmd.c_str(), "r")) {
    std::array<char, 4096> buf{};
    while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) r.output.append(buf.data(), n);
    const int status = pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  return r;
}

}  // namespace drape_test
