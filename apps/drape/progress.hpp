#pragma once
// A one-line progress bar on a terminal: frames done, frames per second, time left.
#include <chrono>
#include <cstdio>

namespace drape::cli {

class ProgressBar {
 public:
  /// Draws on `stream` only when it is a terminal and `enabled`.
  ProgressBar(std::FILE* stream, bool enabled);
  void update(int done, int total);
  /// Clears the line (the summary follows on a clean line).
  void finish();

 private:
  std::FILE* stream_;
  bool active_;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace drape::cli
