// The bounded vertex store of the OBJ and PLY sources: records read back
// exactly as appended, in memory and spilled, through an LRU cache far
// smaller than the file; the spill directory is created and removed as
// documented; and a source whose vertices spill gives bit for bit the stream
// of the in-memory path, with the same reports and error messages.
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "input/mesh_reader.h"
#include "input/sources.h"
#include "input/vertex_store.h"
#include "mesh_generators.h"
#include "source_testing.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::drain;
using test::errorOf;
using test::TempDir;

// A record of 20 bytes that names its index, so a wrong block shows.
struct Rec {
  std::uint64_t index;
  double value;
  std::uint32_t check;
};
static_assert(sizeof(Rec) == 24);

Rec makeRec(std::uint64_t i) {
  return {i, 0.5 * static_cast<double>(i) - 3.0, static_cast<std::uint32_t>(i * 2654435761u)};
}

// Appends `count` records, reading back random earlier ones between appends
// (as faces do), then reads all of them in random order.
void exercise(RecordStore& store, std::uint64_t count) {
  std::mt19937_64 rng(3);
  for (std::uint64_t i = 0; i < count; ++i) {
    const Rec r = makeRec(i);
    store.append(&r);
    if (i % 3 == 0) {
      // Mostly near the end, sometimes anywhere.
      const std::uint64_t back = rng() % 8 == 0 ? rng() % (i + 1) : i - rng() % std::min<std::uint64_t>(i + 1, 200);
      Rec got{};
      store.get(back, &got);
      ASSERT_EQ(got.index, back);
      ASSERT_EQ(got.check, makeRec(back).check);
    }
  }
  ASSERT_EQ(store.size(), count);
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t i = rng() % count;
    Rec got{};
    store.get(i, &got);
    ASSERT_EQ(got.index, i);
    ASSERT_EQ(got.value, makeRec(i).value);
    ASSERT_EQ(got.check, makeRec(i).check);
  }
}

TEST(RecordStore, StaysInMemoryWithinTheBudget) {
  TempDir dir;
  VertexSpillStats stats;
  VertexStoreOptions options;
  options.block_bytes = 4096;  // 128 records of 24 bytes: 3072 bytes
  options.spill_dir = dir.path("spill");
  options.stats = &stats;
  MemoryBudget budget{options.memory_bytes};
  RecordStore store(sizeof(Rec), options, &budget, "records");
  exercise(store, 50'000);
  EXPECT_FALSE(store.spilled());
  EXPECT_FALSE(stats.spilled());
  EXPECT_EQ(stats.peak_memory_bytes, (50'000 + 127) / 128 * 3072);
  EXPECT_FALSE(std::filesystem::exists(dir.path("spill")));
}

TEST(RecordStore, SpillsBeyondTheBudgetAndReadsBackEveryRecord) {
  for (std::uint64_t memory : {std::uint64_t{0}, std::uint64_t{64} << 10}) {
    SCOPED_TRACE(memory);
    TempDir dir;
    VertexSpillStats stats;
    VertexStoreOptions options;
    options.memory_bytes = memory;
    options.block_bytes = 1000;  // 32 records: 768 bytes
    options.spill_dir = dir.path("spill/vertices");
    options.stats = &stats;
    MemoryBudget budget{memory};
    {
      RecordStore store(sizeof(Rec), options, &budget, "records");
      exercise(store, 100'000);
      EXPECT_TRUE(store.spilled());
      // The file is unlinked and the directory the store made is gone while
      // the store still reads from it.
      EXPECT_FALSE(std::filesystem::exists(dir.path("spill/vertices")));
      EXPECT_TRUE(std::filesystem::is_empty(dir.path("spill")));
    }
    // Every full block but the last, which is still being appended.
    EXPECT_EQ(stats.bytes_spilled, (100'000 / 32 - 1) * 768u);
    EXPECT_GT(stats.block_reads, 1000u);  // the random reads miss a cache of a few blocks
    EXPECT_LE(stats.block_reads, stats.block_lookups);
    // The memory is the budget, or the minimum cache where the budget is less.
    EXPECT_LE(stats.peak_memory_bytes, std::max<std::uint64_t>(memory, RecordStore::kMinCacheBlocks * 768));
  }
}

TEST(RecordStore, LeavesAnExistingDirectoryAndRefusesAnUnusableOne) {
  TempDir dir;
  VertexStoreOptions options;
  options.memory_bytes = 0;
  options.spill_dir = dir.path("");
  MemoryBudget budget;
  {
    RecordStore store(sizeof(Rec), options, &budget, "records");
    exercise(store, 5000);
    EXPECT_TRUE(store.spilled());
  }
  EXPECT_TRUE(std::filesystem::is_directory(dir.path("")));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path("")));

  const std::string file = dir.write("plain", "not a directory");
  options.spill_dir = file + "/sub";
  RecordStore store(sizeof(Rec), options, &budget, "records");
  const Rec r = makeRec(0);
  const std::string msg = errorOf([&] { store.append(&r); });
  EXPECT_NE(msg.find(file + "/sub: cannot create the directory for the spill file of records"), std::string::npos)
      << msg;
}

// The same file drained in memory and with every vertex spilled through a
// cache of a few tiny blocks: the same bits, the same report.
void expectSpilledStreamIsIdentical(const std::string& path, std::size_t block_bytes) {
  SCOPED_TRACE(path);
  auto in_memory = openTriangleSource(path);
  const test::Drained a = drain(*in_memory, 1000);
  ASSERT_GT(a.triangles.size(), 0u);

  const std::string spill_dir = path + ".spill";
  VertexSpillStats stats;
  VertexStoreOptions options;
  options.memory_bytes = 0;
  options.block_bytes = block_bytes;
  options.spill_dir = spill_dir;
  options.stats = &stats;
  auto spilled = openTriangleSource(path, options);
  const test::Drained b = drain(*spilled, 777);
  EXPECT_TRUE(stats.spilled());
  EXPECT_GT(stats.block_reads, 0u);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.normals.size(), b.normals.size());
  EXPECT_EQ(a.colors.size(), b.colors.size());
  EXPECT_EQ(test::hashOf(a), test::hashOf(b));
  EXPECT_EQ(in_memory->report().summary(), spilled->report().summary());
  EXPECT_EQ(in_memory->hasNormals(), spilled->hasNormals());
  EXPECT_EQ(in_memory->hasColors(), spilled->hasColors());
  EXPECT_FALSE(std::filesystem::exists(spill_dir));
}

TEST(VertexSpill, ObjStreamIsIdenticalWhenVerticesSpill) {
  TempDir dir;
  for (bool shuffled : {false, true}) {
    const std::string path = dir.path(shuffled ? "shuffled.obj" : "rows.obj");
    test::writeGridObj(path, test::GridMesh{90, shuffled}, 17);
    expectSpilledStreamIsIdentical(path, 512);
    // The out-of-range faces are counted, not fatal, as in memory.
    VertexStoreOptions options;
    options.memory_bytes = 0;
    options.spill_dir = dir.path("spill");
    auto source = openTriangleSource(path, options);
    drain(*source, 4096);
    EXPECT_EQ(source->report().bad_index_dropped, (89u * 89u + 16u) / 17u);
    EXPECT_EQ(source->report().triangles, 2u * 89u * 89u);
  }
  // Vertices and faces interleaved: faces name the block being appended.
  std::string obj;
  for (int i = 0; i < 3000; ++i) {
    obj += "v " + std::to_string(i) + " " + std::to_string(i % 11) + " " + std::to_string((i * 7) % 5) + "\n";
    if (i >= 2) obj += "f -1 -2 -3\n";
    if (i >= 40 && i % 5 == 0) obj += "f -40 " + std::to_string(i - 10) + " " + std::to_string(i + 1) + "\n";
  }
  expectSpilledStreamIsIdentical(dir.write("interleaved.obj", obj), 256);
}

TEST(VertexSpill, BinaryPlyStreamIsIdenticalWhenVerticesSpill) {
  TempDir dir;
  for (bool shuffled : {false, true}) {
    const std::string path = dir.path(shuffled ? "shuffled.ply" : "rows.ply");
    test::writeGridPly(path, test::GridMesh{100, shuffled});
    expectSpilledStreamIsIdentical(path, 1024);
  }
}

TEST(VertexSpill, ErrorsNameTheSameByteOffsetWhenVerticesSpill) {
  TempDir dir;
  const std::string whole = dir.path("whole.ply");
  const std::uint64_t faces_at = test::writeGridPly(whole, test::GridMesh{60, false});
  std::string bytes;
  {
    std::ifstream in(whole, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  // Cut inside the faces (after every vertex has spilled) and inside the
  // vertices.
  for (std::uint64_t cut : {faces_at + 5000, faces_at - 100}) {
    SCOPED_TRACE(cut);
    const std::string path = dir.write("cut.ply", bytes.substr(0, cut));
    const std::string in_memory = errorOf([&] { drain(*openTriangleSource(path), 500); });
    ASSERT_NE(in_memory.find("byte "), std::string::npos) << in_memory;
    ASSERT_NE(in_memory.find("truncated?)"), std::string::npos) << in_memory;
    VertexStoreOptions options;
    options.memory_bytes = 0;
    options.block_bytes = 256;
    options.spill_dir = dir.path("spill");
    VertexSpillStats stats;
    options.stats = &stats;
    EXPECT_EQ(errorOf([&] { drain(*openTriangleSource(path, options), 500); }), in_memory);
    EXPECT_TRUE(stats.spilled());
    EXPECT_FALSE(std::filesystem::exists(dir.path("spill")));
  }
}

}  // namespace
}  // namespace tessera
