// The command line: defaults, every option parsed, and bad values refused
// with status 1.
#include "client/client_options.h"

#include <gtest/gtest.h>

namespace tessera::client {
namespace {

int parse(std::vector<const char*> args, ClientOptions& options) {
  args.insert(args.begin(), "tessera-client");
  return parseClientOptions(static_cast<int>(args.size()), args.data(), options);
}

TEST(ClientOptions, Defaults) {
  ClientOptions o;
  ASSERT_EQ(parse({"--wall", "w.json"}, o), -1);
  EXPECT_EQ(o.wall_path, "w.json");
  EXPECT_EQ(o.port, 7450);
  EXPECT_EQ(o.bind_address, "127.0.0.1");  // loopback unless told otherwise
  EXPECT_DOUBLE_EQ(o.connect_timeout_s, 60.0);
  EXPECT_DOUBLE_EQ(o.rate_hz, 30.0);
  EXPECT_EQ(o.max_frames, 0);
  EXPECT_FALSE(o.near_m.has_value());  // from the scene's size
  EXPECT_FALSE(o.far_m.has_value());
  EXPECT_FALSE(o.orbit);
  EXPECT_EQ(o.pace, Pace::kLockstep);
  EXPECT_EQ(o.out_dir, "out");
  EXPECT_EQ(o.mosaic_every, 10);
  EXPECT_FALSE(o.headless());  // no path: interactive
}

TEST(ClientOptions, EveryOption) {
  ClientOptions o;
  ASSERT_EQ(parse({"--wall",
                   "w.json",
                   "--port",
                   "0",
                   "--bind",
                   "127.0.0.1",
                   "--connect-timeout",
                   "2.5",
                   "--path",
                   "p.path",
                   "--rate",
                   "60",
                   "--frames",
                   "12",
                   "--near",
                   "0.5",
                   "--far",
                   "900",
                   "--pace",
                   "realtime",
                   "--capture-frames",
                   "0,5,11",
                   "--capture-last",
                   "--keep-servers",
                   "--stall-timeout",
                   "9",
                   "--out",
                   "o",
                   "--mosaic-every",
                   "0",
                   "--summary-json",
                   "s.json",
                   "--eye",
                   "-150",
                   "-120",
                   "60",
                   "--target=1,2,3",
                   "--up",
                   "0",
                   "0",
                   "1",
                   "--fov",
                   "70",
                   "--quit-servers-on-exit"},
                  o),
            -1);
  EXPECT_EQ(o.port, 0);
  EXPECT_EQ(o.bind_address, "127.0.0.1");
  EXPECT_DOUBLE_EQ(o.connect_timeout_s, 2.5);
  EXPECT_TRUE(o.headless());
  EXPECT_DOUBLE_EQ(o.rate_hz, 60.0);
  EXPECT_EQ(o.max_frames, 12);
  EXPECT_DOUBLE_EQ(*o.near_m, 0.5);
  EXPECT_DOUBLE_EQ(*o.far_m, 900.0);
  EXPECT_EQ(o.pace, Pace::kRealtime);
  EXPECT_EQ(o.capture_frames, (std::vector<int>{0, 5, 11}));
  EXPECT_TRUE(o.capture_last);
  EXPECT_TRUE(o.keep_servers);
  EXPECT_DOUBLE_EQ(o.stall_timeout_s, 9.0);
  EXPECT_EQ(o.out_dir, "o");
  EXPECT_EQ(o.mosaic_every, 0);
  EXPECT_EQ(o.summary_json, "s.json");
  ASSERT_TRUE(o.eye.has_value());
  EXPECT_EQ(*o.eye, glm::dvec3(-150.0, -120.0, 60.0));
  EXPECT_EQ(*o.target, glm::dvec3(1.0, 2.0, 3.0));
  EXPECT_EQ(*o.up, glm::dvec3(0.0, 0.0, 1.0));
  EXPECT_DOUBLE_EQ(*o.fov_deg, 70.0);
  EXPECT_TRUE(o.quit_servers_on_exit);
}

TEST(ClientOptions, OrbitIsHeadlessAndWritesItsPath) {
  ClientOptions o;
  ASSERT_EQ(parse({"--wall", "w.json", "--orbit", "--write-path", "orbit.path", "--near", "0.001"}, o), -1);
  EXPECT_TRUE(o.orbit);
  EXPECT_TRUE(o.headless());
  EXPECT_EQ(o.write_path, "orbit.path");
  EXPECT_DOUBLE_EQ(*o.near_m, 0.001);
  EXPECT_FALSE(o.far_m.has_value());
}

TEST(ClientOptions, InteractiveWithAPath) {
  ClientOptions o;
  ASSERT_EQ(parse({"--wall", "w.json", "--path", "p.path", "--interactive"}, o), -1);
  EXPECT_FALSE(o.headless());
}

TEST(ClientOptions, BadArgumentsExitWithOne) {
  for (const std::vector<const char*>& args : std::vector<std::vector<const char*>>{
           {},
           {"--wall", "w.json", "--port", "70000"},
           {"--wall", "w.json", "--rate", "0"},
           {"--wall", "w.json", "--pace", "sometimes"},
           {"--wall", "w.json", "--near", "5", "--far", "1"},
           {"--wall", "w.json", "--fov", "180"},
           {"--wall", "w.json", "--eye", "1", "2"},
           {"--wall", "w.json", "--frames", "-3"},
           {"--wall", "w.json", "--no-such-option"},
           {"--wall", "w.json", "--orbit", "--path", "p.path"},
           {"--wall", "w.json", "--orbit", "--interactive"},
           {"--wall", "w.json", "--write-path", "o.path"},  // interactive: --record-path
       }) {
    ClientOptions o;
    EXPECT_EQ(parse(args, o), 1) << (args.empty() ? "(no arguments)" : args.back());
  }
}

TEST(ClientOptions, HelpExitsWithZero) {
  ClientOptions o;
  testing::internal::CaptureStdout();
  EXPECT_EQ(parse({"--help"}, o), 0);
  const std::string help = testing::internal::GetCapturedStdout();
  for (const char* option : {"--wall",
                             "--port",
                             "--bind",
                             "--connect-timeout",
                             "--path",
                             "--interactive",
                             "--rate",
                             "--frames",
                             "--near",
                             "--far",
                             "--pace",
                             "--capture-frames",
                             "--capture-last",
                             "--keep-servers",
                             "--stall-timeout",
                             "--out",
                             "--mosaic-every",
                             "--summary-json",
                             "--eye",
                             "--target",
                             "--up",
                             "--fov",
                             "--quit-servers-on-exit",
                             "--orbit",
                             "--write-path",
                             "R re-fits"}) {
    EXPECT_NE(help.find(option), std::string::npos) << option;
  }
}

}  // namespace
}  // namespace tessera::client
