// Spill files: records come back as written, by either read(), and a file
// that ends inside a record is an error rather than a silently shorter cell.
#include <gtest/gtest.h>

#include <numeric>

#include "preprocess/builder/spill_file.h"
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

}  // namespace
}  // namespace tessera::builder
