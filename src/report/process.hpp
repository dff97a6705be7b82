#pragma once
// Running the external tools of the reports (python3 for plots, ffmpeg for videos) without a shell,
// so that paths need no quoting.
#include <string>
#include <vector>

namespace drape::report {

/// Runs argv[0] (looked up in PATH) with the arguments and waits. Returns its exit status, or -1
/// when it cannot be started or does not exit normally.
int run_process(const std::vector<std::string>& argv);
/// True when `program` is an executable in PATH.
bool in_path(const std::string& program);

}  // namespace drape::report
