// Fuzz target: the STL reader and the streaming STL source (input/); the
// input is a .stl file's bytes, checked as mesh_fuzz.h describes.
#include "tests/fuzz/mesh_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tessera::fuzz::fuzzMeshFile(data, size, ".stl", &tessera::readStl);
  return 0;
}
