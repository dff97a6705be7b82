// Scene files: any text, read as load_scene reads a file. A SceneError is the expected answer to a
// bad document; anything else (a crash, another exception, a leak, a hang) is a finding.
#include "fuzz_input.hpp"

#include <drape/io/scene.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json document = nlohmann::json::parse(text, nullptr, false);
  if (!document.is_discarded() && !drape_fuzz::affordable(document)) return -1;  // not added to the corpus
  try {
    drape::io::load_scene(drape_fuzz::write_input(data, size, ".json"));
  } catch (const drape::io::SceneError&) {
  }
  return 0;
}
