// --set assignments: each input line is one KEY=VALUE applied to the built-in scene as the CLI
// applies it (file paths from the working directory), then the result is validated. SceneError is
// the expected answer to a bad assignment or value.
#include "fuzz_input.hpp"

#include <drape/io/scene.hpp>

#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const nlohmann::json builtin = nlohmann::json::parse(drape::io::builtin_scene_text());
  nlohmann::json document = builtin;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    while (!text.empty()) {
      const std::size_t end = text.find('\n');
      drape::io::apply_override(document, text.substr(0, end), "--set", drape::io::OverrideFiles::FromWorkingDirectory);
      text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    }
    if (!drape_fuzz::affordable(document)) return -1;
    drape::io::parse_scene(document, "<fuzz>", {});
  } catch (const drape::io::SceneError&) {
  }
  return 0;
}
