#pragma once
// A headless OpenGL 3.3 core context: EGL on Mesa's surfaceless platform (no display, no window;
// llvmpipe renders on the CPU where there is no GPU), falling back to EGL's default display.
// Drawing goes to framebuffer objects (see Renderer); the context only has to be current.
#include <stdexcept>
#include <string>

namespace drape::render {

/// No usable OpenGL: what() says which step failed and what to install.
class ContextError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class HeadlessContext {
 public:
  /// Creates the context and makes it current on this thread. Throws ContextError.
  HeadlessContext();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;

  /// GL_RENDERER and GL_VERSION, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), 4.5 (Core Profile) Mesa 22.3.6".
  std::string description() const;

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
};

}  // namespace drape::render
