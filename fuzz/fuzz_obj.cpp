// OBJ files: any bytes, read and checked as a cloth or solid mesh is. MeshError is the expected
// answer to a bad file; the repairs' warnings are collected as a caller would.
#include "fuzz_input.hpp"

#include <drape/io/mesh_io.hpp>

#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> warnings;
  try {
    drape::io::read_obj(drape_fuzz::write_input(data, size, ".obj"), &warnings);
  } catch (const drape::io::MeshError&) {
  }
  return 0;
}
