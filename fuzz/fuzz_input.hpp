#pragma once
// Helpers shared by the fuzz targets.
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace drape_fuzz {

/// The readers take files: each input is written to one file per fuzzing process, reused.
inline std::filesystem::path write_input(const std::uint8_t* data, std::size_t size, const char* extension) {
  static const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("drape-fuzz-" + std::to_string(::getpid()) + extension);
  std::ofstream(file, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                               static_cast<std::streamsize>(size));
  return file;
}

/// Whether a document is cheap to validate. A valid scene may ask for a 16384 x 16384 grid (the
/// memory check admits what this machine holds, far beyond libFuzzer's 2 GB), or name a mesh file
/// anywhere on disk (fuzz_obj covers the mesh reader): such inputs are skipped, not failures.
inline bool affordable(const nlohmann::json& document) {
  if (!document.is_object() || !document.contains("cloth") || !document["cloth"].is_object()) return true;
  const nlohmann::json& cloth = document["cloth"];
  if (cloth.contains("file")) return false;
  if (!cloth.contains("resolution")) return true;
  const nlohmann::json& r = cloth["resolution"];
  auto small = [](const nlohmann::json& n) { return !n.is_number() || n.get<double>() <= 64.0; };
  if (r.is_array()) {
    for (const nlohmann::json& n : r)
      if (!small(n)) return false;
    return true;
  }
  return small(r);
}

}  // namespace drape_fuzz
