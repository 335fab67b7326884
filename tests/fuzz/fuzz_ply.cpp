// Fuzz target: the PLY reader and the streaming PLY source (input/); the
// input is a .ply file's bytes, checked as mesh_fuzz.h describes.
#include "tests/fuzz/mesh_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tessera::fuzz::fuzzMeshFile(data, size, ".ply", &tessera::readPly);
  return 0;
}
