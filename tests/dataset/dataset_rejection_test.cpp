// Hostile and damaged datasets are refused with a message naming the file,
// the byte offset and the reason (DESIGN invariant 5).
#include <filesystem>

#include <gtest/gtest.h>

#include "tests/dataset/dataset_test_util.h"

namespace tessera::dataset {
namespace {
namespace fs = std::filesystem;
using test::ScratchDir;

class DatasetRejection : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch_ / "small.tess";
    std::string error;
    WriterOptions options;
    options.has_colors = true;
    ASSERT_TRUE(test::writeSmallDataset(dir_, options, error)) << error;
    bytes_ = test::readFile(dir_ + "/hierarchy.tsh");
    ASSERT_TRUE(decodeHierarchy(bytes_.data(), bytes_.size(), name(), good_, error)) << error;
  }
  std::string name() const { return dir_ + "/hierarchy.tsh"; }

  // Decodes `bytes`; expects failure with `what` in the message, and the
  // message to start with the file name and a byte offset.
  void expectRefused(const std::vector<std::uint8_t>& bytes, const std::string& what) {
    Hierarchy h;
    std::string error;
    EXPECT_FALSE(decodeHierarchy(bytes.data(), bytes.size(), name(), h, error)) << "accepted; expected: " << what;
    EXPECT_NE(error.find(what), std::string::npos) << error;
    EXPECT_EQ(error.rfind(name() + ": byte ", 0), 0u) << error;
  }
  void expectRefused(const Hierarchy& h, const std::string& what) { expectRefused(encodeHierarchy(h), what); }

  ScratchDir scratch_;
  std::string dir_;
  std::vector<std::uint8_t> bytes_;
  Hierarchy good_;
};

TEST_F(DatasetRejection, TruncatedHierarchyAtEveryLength) {
  for (std::size_t n = 0; n < bytes_.size(); ++n) {
    std::vector<std::uint8_t> cut(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(n));
    SCOPED_TRACE("length " + std::to_string(n));
    expectRefused(cut, n < kHeaderBytes ? "ends inside the 80-byte header" : "truncated");
  }
  std::vector<std::uint8_t> longer = bytes_;
  longer.push_back(0);
  expectRefused(longer, "trailing bytes");
}

TEST_F(DatasetRejection, BadMagicAndWrongVersion) {
  std::vector<std::uint8_t> b = bytes_;
  b[0] = 'X';
  expectRefused(b, "bad magic");
  b = bytes_;
  b[4] = 2;
  expectRefused(b, "format version 2, this build reads version 1");
  b = bytes_;
  b[16] = 0;  // node record size
  expectRefused(b, "node record size");
}

TEST_F(DatasetRejection, LyingNodeCount) {
  std::vector<std::uint8_t> b = bytes_;
  b[8] += 1;
  expectRefused(b, "4 nodes and 1 packs need a file of");
  b = bytes_;
  b[8] = 0, b[9] = 0, b[10] = 0, b[11] = 0x80;
  expectRefused(b, "node count 2147483648 outside");
}

TEST_F(DatasetRejection, CorruptBytesFailTheTrailerChecksum) {
  std::vector<std::uint8_t> b = bytes_;
  b[200] ^= 0x10;
  expectRefused(b, "checksum mismatch");
}

TEST_F(DatasetRejection, ChildRangeOutOfBounds) {
  Hierarchy h = good_;
  h.nodes[0].first_child = 2;  // 2..4 of 3 nodes
  expectRefused(h, "node 0: child range 2..4 must lie after the node and inside the 3 nodes");
}

TEST_F(DatasetRejection, ACycleOrForwardLink) {
  Hierarchy h = good_;
  h.nodes[1].parent = 2;
  expectRefused(h, "node 0: child 1 names parent 2");
  h = good_;
  h.nodes[0].child_count = 1, h.nodes[2].parent = 2;  // node 2 its own parent
  expectRefused(h, "node 2: parent 2 must come before the node (breadth-first order; a cycle");
  h = good_;
  h.nodes[1].child_count = 1, h.nodes[1].first_child = 0;  // 1 -> 0 -> 1
  expectRefused(h, "node 1: child range 0..1 must lie after the node");
  h = good_;
  h.nodes[0].child_count = 1;  // node 2 is nobody's child
  expectRefused(h, "node 2: parent 0 does not list it");
}

TEST_F(DatasetRejection, BoxesMustNestAndBeFinite) {
  Hierarchy h = good_;
  h.nodes[2].box.max.x = 4.5;
  expectRefused(h, "node 2: box [2, 4.5] on axis x is outside parent 0's [0, 4]");
  h = good_;
  h.nodes[1].box.min.y = 5;
  expectRefused(h, "min 5 > max 4 on axis y");
  h = good_;
  h.nodes[1].origin.z = std::nan("");
  expectRefused(h, "origin is not finite");
}

TEST_F(DatasetRejection, NonMonotonicErrors) {
  Hierarchy h = good_;
  h.nodes[1].levels[1].error_m = 0.001f;  // below level 0's? level 0 is 0: make level 0 larger
  h.nodes[1].levels[0].error_m = 0.005f;
  expectRefused(h, "node 1 level 1: error 0.00100000005 m is below the finer level 0's");
  // A child's finest level may be coarser than its parent's coarsest (that
  // level is never drawn in the parent's place), not than its finest.
  h = good_;
  ASSERT_EQ(h.nodes[2].parent, 0u);
  ASSERT_EQ(h.nodes[2].level_count, 2u);
  h.nodes[2].levels[1].error_m = 0.75f;  // coarser than the root's only level, 0.5
  const std::vector<std::uint8_t> allowed = encodeHierarchy(h);
  Hierarchy back;
  std::string error;
  EXPECT_TRUE(decodeHierarchy(allowed.data(), allowed.size(), name(), back, error)) << error;
  h = good_;
  h.nodes[0].levels[0].error_m = 0.25f;
  for (std::uint32_t l = 0; l < h.nodes[2].level_count; ++l) h.nodes[2].levels[l].error_m = 0.375f;
  expectRefused(h, "node 2 level 0: finest error 0.375 m exceeds ancestor 0's 0.25 m");
}

TEST_F(DatasetRejection, LevelCountsAndUnusedSlots) {
  Hierarchy h = good_;
  h.nodes[1].level_count = 9;
  expectRefused(h, "level count 9 exceeds 8");
  h = good_;
  h.nodes[1].levels[5].triangle_count = 1;
  expectRefused(h, "node 1 level 5: unused level slot is not zero");
}

TEST_F(DatasetRejection, ByteRangePastThePackEnd) {
  Hierarchy h = good_;
  LevelRecord& l = h.nodes[1].levels[0];
  l.offset = h.pack_bytes[0] - 10;
  const std::string expected = "node 1 level 0: byte range " + std::to_string(l.offset) + ".." +
                               std::to_string(l.offset + l.length) + " exceeds pack_0000.tsp (" +
                               std::to_string(h.pack_bytes[0]) + " bytes)";
  expectRefused(h, expected);
  h = good_;
  h.nodes[1].levels[0].offset = ~0ull - 3;  // would overflow offset + length
  expectRefused(h, "exceeds pack_0000.tsp");
  h = good_;
  h.nodes[1].levels[0].pack = 1;
  expectRefused(h, "pack 1 but the dataset has 1 packs");
}

TEST_F(DatasetRejection, PayloadByteFlippedFailsTheChecksum) {
  DatasetReader reader;
  std::string error;
  ASSERT_TRUE(reader.open(dir_, error)) << error;
  std::vector<std::uint8_t> raw;
  ASSERT_TRUE(reader.readLevel(1, 0, raw, error)) << error;
  NodeGeometry g;
  ASSERT_TRUE(DatasetReader::decodeLevel(reader.hierarchy(), 1, 0, raw.data(), raw.size(), g, error)) << error;
  raw[raw.size() / 2] ^= 0x01;
  EXPECT_FALSE(DatasetReader::decodeLevel(reader.hierarchy(), 1, 0, raw.data(), raw.size(), g, error));
  const std::string prefix = dir_ + "/packs/pack_0000.tsp: byte " +
                             std::to_string(reader.hierarchy().nodes[1].levels[0].offset) + ": node 1 level 0: ";
  EXPECT_EQ(error.rfind(prefix, 0), 0u) << error;
  EXPECT_NE(error.find("checksum mismatch"), std::string::npos) << error;
  EXPECT_FALSE(DatasetReader::decodeLevel(reader.hierarchy(), 1, 0, raw.data(), raw.size() - 1, g, error));
  EXPECT_NE(error.find("the hierarchy says"), std::string::npos) << error;
  EXPECT_FALSE(DatasetReader::decodeLevel(reader.hierarchy(), 1, 7, raw.data(), raw.size(), g, error));
  EXPECT_NE(error.find("does not exist"), std::string::npos) << error;
}

TEST_F(DatasetRejection, TruncatedOrMissingPackFile) {
  const std::string pack = dir_ + "/packs/pack_0000.tsp";
  std::vector<std::uint8_t> b = test::readFile(pack);
  b.resize(b.size() - 1);
  test::writeBytes(pack, b);
  DatasetReader reader;
  std::string error;
  EXPECT_FALSE(reader.open(dir_, error));
  EXPECT_NE(error.find(pack + ": byte "), std::string::npos) << error;
  EXPECT_NE(error.find("truncated or replaced"), std::string::npos) << error;
  fs::remove(pack);
  EXPECT_FALSE(reader.open(dir_, error));
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
}

TEST_F(DatasetRejection, NotADataset) {
  DatasetReader reader;
  std::string error;
  EXPECT_FALSE(reader.open(scratch_ / "nothing-here", error));
  EXPECT_NE(error.find("hierarchy.tsh: cannot open"), std::string::npos) << error;
}

TEST(PayloadRejection, HeaderFieldsThatLie) {
  const Mesh m = test::boxMesh(Box3{{0, 0, 0}, {1, 1, 1}});
  PayloadOptions po;
  EncodedPayload enc;
  std::string error;
  ASSERT_TRUE(encodePayload(MeshView::of(m), Box3{{0, 0, 0}, {1, 1, 1}}, po, enc, error)) << error;
  PayloadExpectation ex;
  ex.box = Box3{{0, 0, 0}, {1, 1, 1}};
  ex.vertex_count = enc.vertex_count;
  ex.triangle_count = enc.triangle_count;
  ex.has_normals = true;
  NodeGeometry g;
  ASSERT_TRUE(decodePayload(enc.bytes.data(), enc.bytes.size(), ex, g, error)) << error;
  const auto refused = [&](std::vector<std::uint8_t> b, PayloadExpectation e, const std::string& what) {
    EXPECT_FALSE(decodePayload(b.data(), b.size(), e, g, error)) << what;
    EXPECT_NE(error.find(what), std::string::npos) << error;
  };
  refused({enc.bytes.begin(), enc.bytes.begin() + 10}, ex, "ends inside its 28-byte header");
  PayloadExpectation other = ex;
  other.vertex_count += 1;
  refused(enc.bytes, other, "vertex count");
  other = ex;
  other.has_colors = true;
  refused(enc.bytes, other, "differ from the dataset's");
  std::vector<std::uint8_t> b = enc.bytes;
  b[8] |= 0x80;
  refused(b, ex, "unknown payload flags");
  b = enc.bytes;
  b[12] += 1;  // positions stream one byte longer than the body holds
  refused(b, ex, "payload byte 28");
  b = enc.bytes;
  b.push_back(0);
  refused(b, ex, enc.bytes[8] & kPayloadZstd ? "trailing bytes after the zstd frame" : "stream lengths add up");
}

}  // namespace
}  // namespace tessera::dataset
