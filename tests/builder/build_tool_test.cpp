// tessera-build as a user meets it on a small file: the summary says where
// the normals came from and what was read, progress counts bytes, and a
// budget too small for one worker per hardware thread falls back to fewer
// (said in the summary) before it refuses.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

namespace fs = std::filesystem;

namespace {

struct ToolRun {
  int status = -1;
  std::string output;  // stdout and stderr
};

ToolRun buildTool(const std::string& args) {
  ToolRun r;
  const std::string cmd = std::string(TESSERA_BUILD_TOOL) + " " + args + " 2>&1";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class BuildTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tessera-build-tool-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    obj_ = (dir_ / "one.obj").string();
    std::ofstream(obj_) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string obj_;
};

TEST_F(BuildTool, SummarySaysWhatWasReadAndWhereTheNormalsCameFrom) {
  const ToolRun r = buildTool(obj_ + " -o " + (dir_ / "d.tess").string() + " --no-visibility");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("read             1 triangles kept, none dropped"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("dropped on read"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("normals          computed (crease angle 40 deg)"), std::string::npos) << r.output;
  // Progress of a file is in bytes, with a rate (not the "0 units/s" of a
  // phase timed from its own only call).
  EXPECT_EQ(r.output.find("units/s"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("read: 100%  0 B/s"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("B/s"), std::string::npos) << r.output;

  const ToolRun none = buildTool(obj_ + " -o " + (dir_ / "n.tess").string() + " --no-visibility --normals none");
  ASSERT_EQ(none.status, 0) << none.output;
  EXPECT_NE(none.output.find("normals          none (--normals none)"), std::string::npos) << none.output;
}

TEST_F(BuildTool, ASmallBudgetFallsBackToFewerThreadsThenRefuses) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one hardware thread: nothing to fall back from";
  // 256 MiB holds the GL context, the program and one worker (232 MiB), not
  // two (304 MiB).
  const ToolRun r = buildTool(obj_ + " -o " + (dir_ / "d.tess").string() + " --memory 256M");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("fits 1 worker thread, not one per hardware thread"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1 worker thread\n"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir_ / "d.tess"));
  // Threads asked for are kept, so that budget refuses two.
  const ToolRun two = buildTool(obj_ + " -o " + (dir_ / "t.tess").string() + " --memory 256M --threads 2");
  EXPECT_NE(two.status, 0) << two.output;
  EXPECT_NE(two.output.find("under the floor"), std::string::npos) << two.output;
  // Under one worker's floor nothing fits: refused, nothing written.
  const ToolRun tiny = buildTool(obj_ + " -o " + (dir_ / "x.tess").string() + " --memory 160M");
  EXPECT_NE(tiny.status, 0) << tiny.output;
  EXPECT_NE(tiny.output.find("under the floor of 232 MiB for 1 worker thread with"), std::string::npos) << tiny.output;
  EXPECT_FALSE(fs::exists(dir_ / "x.tess"));
}

}  // namespace
