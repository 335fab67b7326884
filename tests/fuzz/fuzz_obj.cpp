// Fuzz target: the OBJ reader and the streaming OBJ source (input/); the
// input is a .obj file's bytes, checked as mesh_fuzz.h describes.
#include "tests/fuzz/mesh_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tessera::fuzz::fuzzMeshFile(data, size, ".obj", &tessera::readObj);
  return 0;
}
