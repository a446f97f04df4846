// `mocap-demo --headless --seconds N [--actors 2]`: one actor (what `./mocap demo` runs) or two,
// calibrated from their gym motion on the spot and tracked live on the bus. The run must end well and its last line must be
// DESIGN.md's JSON summary with sane values: every frame through every stage, no drops, latencies,
// scores in range. Accuracy thresholds are the tracker's and calibrator's tests, not this one.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/util/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::testing {
namespace {

using namespace std::chrono_literals;

// Whether a TCP listener could bind 127.0.0.1:port now (SO_REUSEADDR, as ZeroMQ's listeners).
bool Bindable(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  const int on = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
  ::close(fd);
  return ok;
}

// A base port for the demo, which takes it, +1, +50 and +51, all free now. Not one the kernel
// hands out: an ephemeral port (32768 and up) sits next to those it gives the next socket, such
// as the other demo test's run beside this one under `ctest -j`, whose studio once took this
// run's tracker port. Below that range, in slots of 100 started from the process id, two runs
// side by side take slots of their own.
int FreePort() {
  constexpr int kFirst = 20000, kSlots = 120;
  const int start = static_cast<int>(::getpid() % kSlots);
  for (int i = 0; i < kSlots; ++i) {
    const int base = kFirst + 100 * ((start + i) % kSlots);
    if (Bindable(base) && Bindable(base + 1) && Bindable(base + 50) && Bindable(base + 51))
      return base;
  }
  return kFirst;
}

std::string LastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

void ExpectALiveRunEndingWithTheJsonSummary(int actors) {
  const int port = FreePort();
  const std::filesystem::path work = ScratchDir() / "demo";
  const RunResult demo = mocap::testing::Run(
      Binary("mocap-demo"),
      {"--headless", "--seconds", "4", "--actors", std::to_string(actors), "--work", work.string(),
       "--port", std::to_string(port)},
      600s);
  ASSERT_EQ(demo.exit_code, 0) << demo.out << demo.err;
  // While it runs it prints rates, per-stage latency and labelling accuracy.
  EXPECT_NE(demo.out.find("markers "), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("stages p50"), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("labels "), std::string::npos) << demo.out;
  for (int a = 1; a <= actors; ++a) {
    const std::string actor = "actor" + std::to_string(a);
    EXPECT_TRUE(std::filesystem::exists(work / (actor + ".skeleton.json"))) << actor;
  }

  const nlohmann::json j = nlohmann::json::parse(LastLine(demo.out), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << "last line is not JSON:\n" << demo.out;
  for (const char* key : {"frames", "drops", "latency_ms", "label_accuracy", "joint_error_mm"})
    ASSERT_TRUE(j.contains(key)) << key << " missing from " << j.dump();
  const int64_t expected = j["frames"]["expected"];
  EXPECT_EQ(expected, 4 * 120);
  // The studio waits for both of its subscribers (the tracker and the demo) before frame 0 and
  // holds its bus open after the last one, so every frame reaches the demo, and the tracker
  // answers every frame with one pose per actor.
  const int64_t studio = j["frames"]["studio"], poses = j["frames"]["tracker"];
  EXPECT_EQ(studio, expected);
  EXPECT_EQ(poses, actors * expected);
  EXPECT_EQ(j["drops"].get<int64_t>(), 0);
  EXPECT_EQ(j["actors"].get<int>(), actors);
  EXPECT_EQ(j["tracker_exit"].get<int>(), 0);
  const double p50 = j["latency_ms"]["p50"], p99 = j["latency_ms"]["p99"];
  EXPECT_GT(p50, 0);
  EXPECT_GE(p99, p50);
  EXPECT_LT(p50, 1000) << "a second from capture to pose is not live";
  EXPECT_TRUE(j["latency_ms"]["stages_p50"].contains("tracker.total")) << j.dump();
  const double accuracy = j["label_accuracy"], joints = j["joint_error_mm"];
  EXPECT_GE(accuracy, 0);
  EXPECT_LE(accuracy, 1);
  EXPECT_TRUE(std::isfinite(joints));
  EXPECT_GE(joints, 0);
}

// What `./mocap demo` runs.
TEST(DemoE2e, OneActorCalibratedAndTrackedLiveEndsWithTheJsonSummary) {
  ExpectALiveRunEndingWithTheJsonSummary(1);
}

TEST(DemoE2e, TwoActorsCalibratedAndTrackedLiveEndWithTheJsonSummary) {
  ExpectALiveRunEndingWithTheJsonSummary(2);
}

}  // namespace
}  // namespace mocap::testing
