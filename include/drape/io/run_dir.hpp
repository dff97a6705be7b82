#pragma once
// Reading a run directory back (the layout run.hpp writes): its scene and its frames.
#include <drape/io/scene.hpp>

#include <filesystem>
#include <vector>

namespace drape::io {

struct RunFrame {
  int index = 0;    ///< frame number (t = index * dt)
  double t = 0;     ///< s
  std::filesystem::path file;
};

struct RunDirectory {
  std::filesystem::path dir;
  Scene scene;                  ///< scene.json, validated again
  std::vector<RunFrame> frames; ///< frames/NNNNN.obj|ply, by index
};

/// Throws RunError naming the directory or file: no such directory, no scene.json, no frames.
/// Scene errors (SceneError) name scene.json.
RunDirectory open_run_directory(const std::filesystem::path& dir);

}  // namespace drape::io
