#include <drape/io/run.hpp>
#include <drape/io/run_dir.hpp>

#include <algorithm>
#include <fstream>

namespace drape::io {
namespace fs = std::filesystem;

RunDirectory open_run_directory(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw RunError(dir.string() + ": not a run directory (no such directory)");
  const fs::path scene_file = dir / "scene.json";
  if (!fs::is_regular_file(scene_file, ec)) throw RunError(scene_file.string() + ": missing (not a drape run directory?)");
  // A mesh cloth names its file relative to the original scene's folder, which summary.json records.
  fs::path base_dir = dir;
  if (std::ifstream summary(dir / "summary.json"); summary) {
    const nlohmann::json s = nlohmann::json::parse(summary, nullptr, false);
    if (s.is_object() && s.contains("source") && s["source"].is_string() && s["source"] != "<built-in>")
      base_dir = fs::path(s["source"].get<std::string>()).parent_path();
  }
  std::ifstream in(scene_file);
  const nlohmann::json document = nlohmann::json::parse(in, nullptr, false);
  if (document.is_discarded()) throw RunError(scene_file.string() + ": invalid JSON");
  RunDirectory run{dir, parse_scene(document, scene_file.string(), base_dir), {}};

  for (const fs::directory_entry& e : fs::directory_iterator(dir / "frames", ec)) {
    const fs::path& p = e.path();
    const std::string stem = p.stem().string();
    if ((p.extension() != ".obj" && p.extension() != ".ply") || stem.empty() ||
        !std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    const int index = std::stoi(stem);
    run.frames.push_back({index, index * static_cast<double>(run.scene.step.dt), p});
  }
  if (run.frames.empty()) throw RunError((dir / "frames").string() + ": no frames (NNNNN.obj or NNNNN.ply)");
  std::sort(run.frames.begin(), run.frames.end(), [](const RunFrame& a, const RunFrame& b) { return a.index < b.index; });
  return run;
}

}  // namespace drape::io
