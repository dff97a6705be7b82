#include "progress.hpp"

#include <unistd.h>

#include <string>

namespace drape::cli {

ProgressBar::ProgressBar(std::FILE* stream, bool enabled)
    : stream_(stream),
      active_(enabled && isatty(fileno(stream))),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

void ProgressBar::update(int done, int total) {
  if (!active_ || total <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  // Redraw ten times a second at most: a terminal is slower than a small simulation.
  if (done < total && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  const double eta = rate > 0 ? (total - done) / rate : 0.0;
  constexpr int width = 30;
  const int filled = static_cast<int>(static_cast<long>(width) * done / total);
  const std::string bar = std::string(static_cast<std::size_t>(filled), '#') +
                          std::string(static_cast<std::size_t>(width - filled), '.');
  std::fprintf(stream_, "\r[%s] %d/%d frames  %.1f frames/s  ETA %.1f s ", bar.c_str(), done, total, rate, eta);
  std::fflush(stream_);
}

void ProgressBar::finish() {
  if (!active_) return;
  std::fprintf(stream_, "\r\033[K");
  std::fflush(stream_);
}

}  // namespace drape::cli
