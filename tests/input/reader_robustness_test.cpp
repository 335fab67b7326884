// Untrusted input (invariant 5): mutated and truncated OBJ and PLY files give
// either a valid Mesh or an InputError; never a crash, a hang or another
// exception. A small deterministic mutation fuzzer.
#include <cstdint>
#include <string>

#include <gtest/gtest.h>

#include "input/mesh_reader.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::put;
using test::TempDir;

std::string binarySample(bool big_endian) {
  std::string out = std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
                    " 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
                    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                    "element face 3\nproperty list uchar int vertex_indices\n"
                    "element extra 2\nproperty list ushort double values\nend_header\n";
  for (int i = 0; i < 5; ++i) {
    for (float f : {1.0f * i, 0.5f * (i % 2), 0.25f * i}) put(out, f, big_endian);
    for (int c = 0; c < 3; ++c) put<std::uint8_t>(out, static_cast<std::uint8_t>(40 * i + c), big_endian);
  }
  put<std::uint8_t>(out, 3, big_endian);
  for (int v : {0, 1, 2}) put<std::int32_t>(out, v, big_endian);
  put<std::uint8_t>(out, 4, big_endian);
  for (int v : {1, 2, 3, 4}) put<std::int32_t>(out, v, big_endian);
  put<std::uint8_t>(out, 3, big_endian);
  for (int v : {2, 3, 4}) put<std::int32_t>(out, v, big_endian);
  for (int e = 0; e < 2; ++e) {
    put<std::uint16_t>(out, 2, big_endian);
    put(out, 1.5, big_endian);
    put(out, -2.5, big_endian);
  }
  return out;
}

const char* const kAsciiSample =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    "property float nx\nproperty float ny\nproperty float nz\n"
    "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n4 0 1 2 3\n";

const char* const kObjSample =
    "# sample\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\nvn 0 0 1\nvt 0 0\n"
    "f 1/1/1 2/1/1 3/1/1\nf -4//1 -2//1 -1//1\nf 1 2 3 4\n";

// Returns true when the reader refused the file or returned a valid mesh.
bool survives(const std::string& path) {
  try {
    const Mesh mesh = readMesh(path);
    if (mesh.triangleCount() == 0) return false;
    for (std::uint32_t v : mesh.indices) {
      if (v >= mesh.vertexCount()) return false;
    }
    if (mesh.hasNormals() && mesh.normals.size() != mesh.vertexCount()) return false;
    if (mesh.hasColors() && mesh.colors.size() != mesh.vertexCount()) return false;
    return true;
  } catch (const InputError&) {
    return true;
  }
}

void fuzz(const std::string& sample, const std::string& ext, std::uint64_t seed) {
  TempDir dir;
  std::uint64_t state = seed;
  auto next = [&state]() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<std::uint32_t>(state >> 33);
  };
  static const char kInteresting[] = {'\0', '\xff', '\x7f', '\x80', '\n', ' ', '-', '9', '0', 'e', '/'};
  // Every truncation, then random byte mutations.
  for (std::size_t len = 0; len < sample.size(); ++len) {
    // A new name each time: rewriting one file makes ext4 flush it on close.
    const std::string path = dir.write("cut" + std::to_string(len) + ext, sample.substr(0, len));
    ASSERT_TRUE(survives(path)) << ext << " cut to " << len << " bytes";
  }
  for (int iter = 0; iter < 1000; ++iter) {
    std::string bytes = sample;
    const int edits = 1 + next() % 4;
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = next() % bytes.size();
      bytes[at] = (next() % 2) ? static_cast<char>(next() & 0xff) : kInteresting[next() % sizeof(kInteresting)];
    }
    const std::string path = dir.write("m" + std::to_string(iter) + ext, bytes);
    ASSERT_TRUE(survives(path)) << ext << " mutation " << iter;
  }
}

TEST(ReaderRobustness, BinaryPlyLittleEndian) { fuzz(binarySample(false), ".ply", 1); }
TEST(ReaderRobustness, BinaryPlyBigEndian) { fuzz(binarySample(true), ".ply", 2); }
TEST(ReaderRobustness, AsciiPly) { fuzz(kAsciiSample, ".ply", 3); }
TEST(ReaderRobustness, Obj) { fuzz(kObjSample, ".obj", 4); }

TEST(ReaderRobustness, SamplesAreValid) {
  TempDir dir;
  EXPECT_EQ(readMesh(dir.write("a.ply", binarySample(false))).triangleCount(), 4u);
  EXPECT_EQ(readMesh(dir.write("b.ply", binarySample(true))).triangleCount(), 4u);
  EXPECT_EQ(readMesh(dir.write("c.ply", kAsciiSample)).triangleCount(), 3u);
  EXPECT_EQ(readMesh(dir.write("d.obj", kObjSample)).triangleCount(), 4u);
}

}  // namespace
}  // namespace tessera
