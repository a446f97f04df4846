// mocap-c3d play: a real recording published on `markers` by a real process and received by a
// real subscriber over loopback TCP: every frame once and in order, at the file's rate times
// --rate, each frame exactly the file's valid points in metres, without labels, shuffled anew.
#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <iostream>
#include <map>

#include "mocap/v1/markers.pb.h"
#include "services/formats/c3d.h"
#include "services/runtime/bus.h"
#include "tests/integration/tracker_test_support.h"

namespace mocap::testing {
namespace {

using namespace std::chrono_literals;

struct Received {
  int64_t frame_number = 0;
  int64_t receive_ns = 0;
  int64_t capture_ns = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::string> labels;
};

// Subscribes to `markers` at `endpoint` and collects frames until `count` have come, the player
// has exited and gone quiet, or `timeout` passes.
std::vector<Received> Collect(const std::string& endpoint, size_t count, ChildProcess& player,
                              std::chrono::seconds timeout, uint64_t* drops) {
  runtime::Subscriber::Options options;
  options.endpoints = {endpoint};
  options.receive_hwm = 100000;
  auto sub = runtime::Subscriber::Connect(options);
  EXPECT_TRUE(sub.ok()) << sub.status().message();
  std::vector<Received> frames;
  if (!sub.ok()) return frames;
  sub.value()->On<v1::MarkerFrame>("markers", [&](const v1::MarkerFrame& f, const runtime::Delivery& d) {
    Received& r = frames.emplace_back();
    r.frame_number = f.header().frame_number();
    r.receive_ns = d.receive_time_ns;
    r.capture_ns = f.header().capture_time_ns();
    for (const v1::Marker& m : f.markers()) {
      r.points.emplace_back(m.position().x(), m.position().y(), m.position().z());
      r.labels.push_back(m.label());
    }
  });
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int quiet_polls = 0;
  while (frames.size() < count && std::chrono::steady_clock::now() < deadline) {
    const int got = sub.value()->Poll(100ms);
    quiet_polls = got ? 0 : quiet_polls + 1;
    if (!player.Running() && quiet_polls > 5) break;
  }
  *drops = sub.value()->drops();
  return frames;
}

std::vector<Eigen::Vector3d> ValidPoints(const formats::C3dFile& file, int frame) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < file.point_count; ++i)
    if (file.IsValid(frame, i)) points.push_back(file.PositionMetres(frame, i));
  return points;
}

// Indices into `file_points` of `received` (exact equality); -1 where a point is not in the file.
std::vector<int> MatchPoints(const std::vector<Eigen::Vector3d>& file_points,
                             const std::vector<Eigen::Vector3d>& received) {
  std::vector<int> match(received.size(), -1);
  std::vector<bool> used(file_points.size(), false);
  for (size_t k = 0; k < received.size(); ++k)
    for (size_t i = 0; i < file_points.size(); ++i)
      if (!used[i] && file_points[i] == received[k]) {
        match[k] = static_cast<int>(i);
        used[i] = true;
        break;
      }
  return match;
}

TEST(C3dPlay, PublishesEveryFrameOfARecordingShuffledAtTheFileRate) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject01/01_01.c3d");
  const formats::C3dFile file = formats::ReadC3d(path).value();
  ASSERT_EQ(file.frame_count, 2751);
  ASSERT_EQ(file.units, "mm");
  const double speed = 5;  // 600 Hz: the whole trial in 4.6 s
  StartedService player = StartService(
      "mocap-c3d", {"play", path.string(), "--rate", "5", "--seed", "11", "--wait-subscriber", "30",
                    "--bus-pub", "tcp://127.0.0.1:*", "--control", "none"});
  ASSERT_FALSE(player.bus.empty());
  uint64_t drops = 0;
  const std::vector<Received> frames =
      Collect(player.bus, file.frame_count, *player.process, 120s, &drops);
  ASSERT_EQ(frames.size(), static_cast<size_t>(file.frame_count)) << player.process->Stdout();
  EXPECT_EQ(drops, 0u);
  EXPECT_EQ(player.process->Wait(10s), 0) << player.process->Stderr();

  int in_file_order = 0, same_order_as_previous = 0;
  std::vector<int> previous;
  for (int f = 0; f < file.frame_count; ++f) {
    const Received& r = frames[f];
    ASSERT_EQ(r.frame_number, f);
    const std::vector<Eigen::Vector3d> expected = ValidPoints(file, f);
    // Missing samples left out: exactly the valid points, each once.
    ASSERT_EQ(r.points.size(), expected.size()) << "frame " << f;
    const std::vector<int> match = MatchPoints(expected, r.points);
    for (size_t k = 0; k < match.size(); ++k) {
      ASSERT_GE(match[k], 0) << "frame " << f << ": point " << k << " is not a point of the file";
      EXPECT_EQ(r.labels[k], "") << "frame " << f;
    }
    std::vector<int> identity(match.size());
    for (size_t k = 0; k < identity.size(); ++k) identity[k] = static_cast<int>(k);
    in_file_order += match == identity;
    same_order_as_previous += match == previous;
    previous = match;
  }
  // 40-odd points: a shuffle that leaves them in order is a 1 in 10^49 event.
  EXPECT_EQ(in_file_order, 0);
  EXPECT_EQ(same_order_as_previous, 0) << "the order must be drawn anew every frame";
  // Units converted: CMU's millimetres are metres on the bus (a person in a room).
  EXPECT_LT(frames[0].points[0].norm(), 20.0);
  EXPECT_GT(frames[0].points[0].norm(), 0.01);

  // Real time at the file's rate times --rate, over the whole trial: as stamped by the player
  // (its capture times) and as seen by the subscriber (looser: a stall of the test process at
  // either end shifts it).
  const double target = file.point_rate_hz * speed;
  const double stamped = (file.frame_count - 1) / ((frames.back().capture_ns - frames.front().capture_ns) * 1e-9);
  const double received = (file.frame_count - 1) / ((frames.back().receive_ns - frames.front().receive_ns) * 1e-9);
  std::cout << "rate " << stamped << " Hz stamped, " << received << " Hz received, target " << target << " Hz\n";
  EXPECT_NEAR(stamped, target, 0.02 * target);
  EXPECT_NEAR(received, target, 0.15 * target);
}

TEST(C3dPlay, NoShuffleKeepsThePointOrderAndLoopKeepsCounting) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject85_gapfilled/85_02.c3d");
  const formats::C3dFile file = formats::ReadC3d(path).value();
  StartedService player = StartService(
      "mocap-c3d", {"play", path.string(), "--rate", "5", "--no-shuffle", "--loop",
                    "--wait-subscriber", "30", "--bus-pub", "tcp://127.0.0.1:*", "--control", "none"});
  ASSERT_FALSE(player.bus.empty());
  uint64_t drops = 0;
  const size_t count = file.frame_count + 50;
  const std::vector<Received> frames = Collect(player.bus, count, *player.process, 120s, &drops);
  // One Poll may hand over several frames: the looping player can be ahead of `count`.
  ASSERT_GE(frames.size(), count) << "drops " << drops << "\n" << player.process->Stderr();
  for (size_t k = 0; k < count; ++k) {
    ASSERT_EQ(frames[k].frame_number, static_cast<int64_t>(k));
    EXPECT_EQ(frames[k].points, ValidPoints(file, static_cast<int>(k % file.frame_count))) << k;
  }
  // Its heartbeat tells how far it is and counts what it published on `markers`.
  runtime::Subscriber::Options options;
  options.endpoints = {player.bus};
  auto status_sub = runtime::Subscriber::Connect(options).value();
  v1::ServiceStatus status;
  ASSERT_TRUE(WaitForHeartbeat(*status_sub, "c3d-play", 10s, &status));
  EXPECT_EQ(status.message().rfind("frame ", 0), 0u) << status.message();
  bool counted = false;
  for (const v1::TopicStats& t : status.published())
    counted |= t.topic() == "markers" && t.messages() >= count && t.drops() == 0;
  EXPECT_TRUE(counted) << status.DebugString();

  // A looping player runs until told to stop; SIGTERM stops it within a second.
  const auto t0 = std::chrono::steady_clock::now();
  player.process->Signal(SIGTERM);
  EXPECT_EQ(player.process->Wait(5s), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
}

TEST(C3dPlay, BadFilesAndFlagsExitWithAMessageNamingThem) {
  const RunResult missing = mocap::testing::Run(Binary("mocap-c3d"), {"play", "no/such/take.c3d", "--control", "none"});
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE((missing.out + missing.err).find("no/such/take.c3d"), std::string::npos) << missing.err;

  const std::filesystem::path junk = ScratchDir() / "junk.c3d";
  std::ofstream(junk) << "not a c3d file at all";
  const RunResult bad = mocap::testing::Run(Binary("mocap-c3d"), {"play", junk.string(), "--control", "none",
                                                   "--bus-pub", "tcp://127.0.0.1:*"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("junk.c3d"), std::string::npos) << bad.err;

  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject85_gapfilled/85_02.c3d");
  const RunResult rate = mocap::testing::Run(Binary("mocap-c3d"), {"play", path.string(), "--rate", "0",
                                                    "--control", "none", "--bus-pub", "tcp://127.0.0.1:*"});
  EXPECT_EQ(rate.exit_code, 2);
  EXPECT_NE(rate.err.find("--rate"), std::string::npos) << rate.err;
}

}  // namespace
}  // namespace mocap::testing
