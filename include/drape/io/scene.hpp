#pragma once
// Scenes: the JSON format of docs/scenes.md <-> the core's settings. Every value is validated here,
// at the boundary, so the core can assume valid input.
#include <drape/cloth.hpp>
#include <drape/metrics.hpp>
#include <drape/sdf.hpp>
#include <drape/stepper.hpp>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace drape::io {

/// A scene that cannot be used. what() is one line: "FILE: PATH: MESSAGE" (PATH is the dotted
/// JSON path of the offending value, as `--set` spells it, "(root)" for the document itself;
/// "FILE:LINE:COLUMN: MESSAGE" for bad JSON). FILE is the scene file, "<built-in>", or
/// "--set KEY=VALUE" when the error lies in what an override set.
class SceneError : public std::runtime_error {
 public:
  SceneError(std::string file, std::string path, std::string message);
  /// Malformed JSON at a 1-based line and column; path() is empty.
  SceneError(std::string file, std::size_t line, std::size_t column, std::string message);
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const std::string& message() const { return message_; }
  std::size_t line() const { return line_; }      ///< 0 unless the JSON is malformed
  std::size_t column() const { return column_; }  ///< 0 unless the JSON is malformed

 private:
  std::string file_, path_, message_;
  std::size_t line_ = 0, column_ = 0;
};

struct OutputSettings {
  std::string format = "obj";  ///< "obj" or "ply"
  int every = 1;               ///< write a mesh every this many frames
};

/// Run-time guards (docs/scenes.md, `guards`): the run stops at the first frame that trips one.
struct Guards {
  float max_speed = 100.0f;  ///< m/s; a vertex faster than this has blown up (cloth never moves so fast)
  /// Largest edge strain |l / l0 - 1| that may keep growing: above it, strain that grows over
  /// kStrainGrowthFrames frames in a row means the constraints are diverging.
  float max_strain = 1.0f;
};
inline constexpr int kStrainGrowthFrames = 5;

struct Scene {
  std::string name;         ///< defaults to the file's stem
  std::string description;
  std::string source;       ///< the file it was read from, or "<built-in>"
  std::filesystem::path base_dir;  ///< relative file paths in the document are taken from here
  ClothMesh cloth;
  MassSpec mass;
  std::vector<Index> pins;  ///< pinned vertex indices (sorted, unique)
  Vec3 initial_velocity = Vec3::Zero();
  std::vector<Solid> solids;
  StepSettings step;
  int frames = 300;         ///< run length in frames of step.dt
  MetricsConfig metrics;
  OutputSettings output;
  Guards guards;
  nlohmann::json document;  ///< the scene as read, after overrides (recorded beside each run)
  std::vector<std::string> notes;  ///< what loading did that a user should know: level sets built or cached, holes capped
  std::vector<std::string> warnings;  ///< repairs made to its mesh files, one line each
};

/// Reads, overrides (KEY=VALUE, see apply_override) and validates a scene file. `solids_from`: as
/// for parse_scene (a variant of a scene loaded before shares its solids).
Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides = {},
                 const Scene* solids_from = nullptr);
/// The compiled-in default scene (a sheet dropped onto a sphere), with overrides.
Scene load_builtin_scene(const std::vector<std::string>& overrides = {});
/// Validates a parsed document. `source` names it in errors; relative file paths in it are taken
/// from `base_dir`. `solids_from`: a scene parsed before from the same base_dir; where its
/// document's `solids` are this one's, its solids (and their notes) are taken instead of read
/// again, their meshes' level sets shared rather than rebuilt (variants of one scene that differ
/// elsewhere: the cloth's start, the method).
Scene parse_scene(const nlohmann::json& document, const std::string& source, const std::filesystem::path& base_dir,
                  const Scene* solids_from = nullptr);
/// Where the relative file paths an override sets (a key ending in `file`, or `file` fields within
/// VALUE) are taken from: as written, so from the scene file's folder; or made absolute from the
/// working directory, as load_scene does for the paths a user types.
enum class OverrideFiles { AsWritten, FromWorkingDirectory };
/// Applies "a.b.0.c=VALUE": VALUE is read as JSON, or taken as a string when it is not JSON.
/// Numeric segments index existing arrays; missing object fields along the path are created (the
/// validation then names any that are unknown). VALUE null removes the field.
void apply_override(nlohmann::json& document, std::string_view assignment, const std::string& source,
                    OverrideFiles files = OverrideFiles::AsWritten);
/// The JSON text of the built-in default scene.
std::string_view builtin_scene_text();

}  // namespace drape::io
