// Spill files: records come back as written, by either read(), and a file
// that ends inside a record is an error rather than a silently shorter cell.
// SpillSegments: a stream written in pieces, out of order and from several
// threads, comes back in order, cut into files of the set size.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <mutex>
#include <numeric>
#include <random>
#include <thread>

#include "builder/spill_file.h"
#include "tests/common/test_dir.h"

namespace tessera::builder {
namespace {

struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_spill_test") {}
};

constexpr std::size_t kRecord = 36;

std::string writeFile(const TempDir& dir, const std::vector<std::uint8_t>& bytes) {
  const std::string path = (dir.path / "c0.spill").string();
  SpillWriter out;
  std::string error;
  EXPECT_TRUE(out.open(path, 4096, error)) << error;
  EXPECT_TRUE(out.append(bytes.data(), bytes.size(), error)) << error;
  EXPECT_TRUE(out.close(error)) << error;
  return path;
}

std::vector<std::uint8_t> pattern(std::size_t n) {
  std::vector<std::uint8_t> v(n);
  std::iota(v.begin(), v.end(), std::uint8_t{7});
  return v;
}

TEST(SpillFile, RecordsComeBackByBothReads) {
  TempDir dir;
  const std::vector<std::uint8_t> bytes = pattern(5 * kRecord);
  const std::string path = writeFile(dir, bytes);
  std::string error;
  {
    SpillReader in;
    ASSERT_TRUE(in.open(path, kRecord, error)) << error;
    std::vector<std::uint8_t> got, all;
    for (long long n; (n = in.read(got, 2, error)) > 0;) all.insert(all.end(), got.begin(), got.end());
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_EQ(all, bytes);
  }
  {
    SpillReader in;
    ASSERT_TRUE(in.open(path, kRecord, error)) << error;
    EXPECT_EQ(in.bytesLeft(), bytes.size());
    std::vector<std::uint8_t> all(bytes.size());
    EXPECT_EQ(in.read(all.data(), 5, error), 5) << error;
    EXPECT_EQ(in.bytesLeft(), 0u);
    EXPECT_EQ(all, bytes);
    EXPECT_EQ(in.read(all.data(), 5, error), 0);
  }
}

TEST(SpillFile, AFileEndingInsideARecordIsAnErrorForBothReads) {
  TempDir dir;
  const std::string path = writeFile(dir, pattern(3 * kRecord + 5));
  std::string error;
  {
    SpillReader in;
    ASSERT_TRUE(in.open(path, kRecord, error)) << error;
    std::vector<std::uint8_t> got;
    long long n = 0;
    while ((n = in.read(got, 2, error)) > 0) {
    }
    EXPECT_EQ(n, -1);
    EXPECT_NE(error.find("ends inside a record"), std::string::npos) << error;
  }
  {
    error.clear();
    SpillReader in;
    ASSERT_TRUE(in.open(path, kRecord, error)) << error;
    std::vector<std::uint8_t> all(4 * kRecord);
    EXPECT_EQ(in.read(all.data(), 4, error), -1);
    EXPECT_NE(error.find("ends inside a record"), std::string::npos) << error;
  }
}

std::vector<std::uint8_t> readWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(SpillSegments, PiecesWrittenOutOfOrderByTwoThreadsComeBackInOrder) {
  TempDir dir;
  constexpr std::size_t kRecords = 1000, kPerFile = 128;  // 7 full files and one of 104 records
  std::vector<std::uint8_t> stream(kRecords * kRecord);
  std::mt19937 rng(5);
  for (auto& b : stream) b = static_cast<std::uint8_t>(rng());
  // Pieces of 1..97 records, some across a file's end, shuffled.
  std::vector<std::pair<std::size_t, std::size_t>> pieces;
  for (std::size_t at = 0; at < kRecords;) {
    const std::size_t n = std::min<std::size_t>(kRecords - at, 1 + rng() % 97);
    pieces.emplace_back(at, n);
    at += n;
  }
  std::shuffle(pieces.begin(), pieces.end(), rng);
  int next_name = 0;
  std::mutex names;
  SpillSegments segments(kRecord, kPerFile, [&] {
    std::lock_guard<std::mutex> lock(names);
    return (dir.path / ("s" + std::to_string(next_name++) + ".spill")).string();
  });
  std::string errors[2];
  std::thread threads[2];
  for (int t = 0; t < 2; ++t) {
    threads[t] = std::thread([&, t] {
      for (std::size_t p = static_cast<std::size_t>(t); p < pieces.size(); p += 2) {
        const auto [at, n] = pieces[p];
        if (!segments.write(at, stream.data() + at * kRecord, n, errors[t])) return;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(errors[0], "");
  EXPECT_EQ(errors[1], "");
  std::vector<std::string> paths;
  std::string error;
  ASSERT_TRUE(segments.close(paths, error)) << error;
  ASSERT_EQ(paths.size(), 8u);
  std::vector<std::uint8_t> back;
  for (std::size_t f = 0; f < paths.size(); ++f) {
    const std::vector<std::uint8_t> bytes = readWhole(paths[f]);
    EXPECT_EQ(bytes.size(), (f + 1 < paths.size() ? kPerFile : kRecords - 7 * kPerFile) * kRecord) << paths[f];
    back.insert(back.end(), bytes.begin(), bytes.end());
  }
  EXPECT_TRUE(back == stream) << "the files do not hold the stream in order";
}

TEST(SpillSegments, AStreamWithAGapIsAnError) {
  TempDir dir;
  int next_name = 0;
  SpillSegments segments(kRecord, 4, [&] { return (dir.path / ("g" + std::to_string(next_name++))).string(); });
  const std::vector<std::uint8_t> bytes = pattern(4 * kRecord);
  std::string error;
  ASSERT_TRUE(segments.write(0, bytes.data(), 2, error)) << error;  // file 0 half written
  ASSERT_TRUE(segments.write(8, bytes.data(), 4, error)) << error;  // file 2; file 1 never
  std::vector<std::string> paths;
  EXPECT_FALSE(segments.close(paths, error));
  EXPECT_NE(error.find("never written (2 of 4)"), std::string::npos) << error;
}

TEST(SpillSegments, AWriteThatFailsNamesTheFile) {
  TempDir dir;
  const std::string missing = (dir.path / "no_such_dir" / "x.spill").string();
  SpillSegments segments(kRecord, 4, [&] { return missing; });
  const std::vector<std::uint8_t> bytes = pattern(kRecord);
  std::string error;
  EXPECT_FALSE(segments.write(0, bytes.data(), 1, error));
  EXPECT_NE(error.find(missing + ": create spill file: "), std::string::npos) << error;
}

}  // namespace
}  // namespace tessera::builder
