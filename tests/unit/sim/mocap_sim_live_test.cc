// mocap-sim --live: the scenario's observed cloud on `markers`, frame after frame, exactly the
// cloud MakeScenario builds for the same options.
#include <gtest/gtest.h>

#include <csignal>
#include <memory>
#include <vector>

#include "mocap/v1/markers.pb.h"
#include "services/runtime/bus.h"
#include "services/sim/scenario.h"
#include "tests/util/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::sim {
namespace {

TEST(SimLive, PublishesTheObservedCloudOnMarkersInRealTime) {
  const std::string endpoint = "ipc://" + (testing::ScratchDir() / "sim.ipc").string();
  testing::ChildProcess sim(testing::Binary("mocap-sim"),
                            {"walk", "--live", "--seed", "5", "--seconds", "1", "--ghost-rate",
                             "0.05", "--occlusion", "0.1", "--loop", "--truth", "--bus-pub",
                             endpoint, "--control", "none"});
  runtime::Subscriber::Options options;
  options.endpoints = {endpoint};
  Result<std::unique_ptr<runtime::Subscriber>> sub = runtime::Subscriber::Connect(options);
  ASSERT_TRUE(sub.ok()) << sub.status().message();

  ScenarioOptions o;
  o.name = "walk";
  o.seed = 5;
  o.seconds = 1;
  o.ghost_rate = 0.05;
  o.occlusion = 0.1;
  const Scenario s = MakeScenario(o).value();

  v1::MarkerFrame frame;
  int64_t previous = -1;
  for (int i = 0; i < 40; ++i) {
    const Status st = sub.value()->Receive("markers", &frame, std::chrono::seconds(10));
    ASSERT_TRUE(st.ok()) << st.message() << "\n" << sim.Stderr();
    const int64_t n = frame.header().frame_number();
    if (previous >= 0) {
      EXPECT_EQ(n, previous + 1);
    }
    previous = n;
    const int f = static_cast<int>(n % s.frame_count);
    ASSERT_EQ(frame.markers_size(), static_cast<int>(s.observed[f].size())) << "frame " << n;
    for (int k = 0; k < frame.markers_size(); ++k) {
      EXPECT_EQ(frame.markers(k).position().x(), s.observed[f][k].position.x());
      EXPECT_EQ(frame.markers(k).label(), "");
    }
    EXPECT_GT(frame.header().capture_time_ns(), 0);
    EXPECT_EQ(frame.header().source_id(), "mocap-sim/walk");
  }
  v1::MarkerFrame truth;
  ASSERT_TRUE(sub.value()->Receive("truth.markers", &truth, std::chrono::seconds(10)).ok());
  EXPECT_EQ(truth.markers_size(), 41);
  EXPECT_EQ(truth.markers(0).label(), "truth/LFHD");
  sim.Signal(SIGINT);
  EXPECT_EQ(sim.Wait(std::chrono::seconds(10)), 0) << sim.Stderr();
}

// Subscribers that connect after the studio started its process still get frame 0 with
// --wait-subscriber (ZeroMQ drops what is sent before a subscription arrives), both of them with
// --subscribers 2, and every frame up to the last (the bus is held open after it).
TEST(SimLive, WaitSubscriberDeliversEveryFrameFromZeroToLateSubscribers) {
  const std::string endpoint = "ipc://" + (testing::ScratchDir() / "sim-wait.ipc").string();
  testing::ChildProcess sim(testing::Binary("mocap-sim"),
                            {"walk", "--live", "--seed", "3", "--seconds", "1", "--speed", "2",
                             "--wait-subscriber", "60", "--subscribers", "2", "--bus-pub", endpoint,
                             "--control", "none"});
  // Bound and waiting: the publisher is up before either subscriber connects.
  ASSERT_TRUE(sim.WaitForOutput("mocap-sim: publishing", std::chrono::seconds(60))) << sim.Stderr();
  ScenarioOptions o;
  o.name = "walk";
  o.seed = 3;
  o.seconds = 1;
  const int frames = MakeScenario(o).value().frame_count;

  // Both subscribe at once (the studio waits for two); each keeps the frame numbers it gets.
  std::vector<std::unique_ptr<runtime::Subscriber>> subs;
  std::vector<std::vector<int64_t>> received(2);
  for (int i = 0; i < 2; ++i) {
    runtime::Subscriber::Options options;
    options.endpoints = {endpoint};
    Result<std::unique_ptr<runtime::Subscriber>> sub = runtime::Subscriber::Connect(options);
    ASSERT_TRUE(sub.ok()) << sub.status().message();
    sub.value()->On<v1::MarkerFrame>("markers", [&received, i](const v1::MarkerFrame& f, const runtime::Delivery&) {
      received[i].push_back(f.header().frame_number());
    });
    subs.push_back(std::move(sub.value()));
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while ((received[0].size() < static_cast<size_t>(frames) || received[1].size() < static_cast<size_t>(frames)) &&
         std::chrono::steady_clock::now() < deadline) {
    subs[0]->Poll(std::chrono::milliseconds(20));
    subs[1]->Poll(std::chrono::milliseconds(20));
  }
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(received[i].size(), static_cast<size_t>(frames)) << "subscriber " << i << "\n" << sim.Stderr();
    for (int k = 0; k < frames; ++k) ASSERT_EQ(received[i][k], k) << "subscriber " << i;
  }
  EXPECT_EQ(subs[0]->drops(), 0u);
  EXPECT_EQ(subs[1]->drops(), 0u);
  EXPECT_EQ(sim.Wait(std::chrono::seconds(20)), 0) << sim.Stderr();
  EXPECT_NE(sim.Stdout().find("published " + std::to_string(frames) + " frames"), std::string::npos)
      << sim.Stdout();
}

TEST(SimLive, WaitSubscriberGivesUpAfterItsTimeAndPlaysAnyway) {
  const std::string endpoint = "ipc://" + (testing::ScratchDir() / "sim-nobody.ipc").string();
  testing::ChildProcess sim(testing::Binary("mocap-sim"),
                            {"walk", "--live", "--seconds", "0.5", "--speed", "5",
                             "--wait-subscriber", "0.2", "--hold", "0", "--bus-pub", endpoint,
                             "--control", "none"});
  EXPECT_EQ(sim.Wait(std::chrono::seconds(60)), 0) << sim.Stderr();
  EXPECT_NE(sim.Stderr().find("0 of 1 subscriber(s) to `markers` after 0.2 s, playing anyway"),
            std::string::npos) << sim.Stderr();
  EXPECT_NE(sim.Stdout().find("published 60 frames"), std::string::npos) << sim.Stdout();
}

TEST(SimLive, BadWaitFlagsAreRefused) {
  const std::string endpoint = "ipc://" + (testing::ScratchDir() / "sim-bad.ipc").string();
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--subscribers", "0"}, {"--wait-subscriber", "-1"}}) {
    std::vector<std::string> args = {"walk", "--live", "--bus-pub", endpoint, "--control", "none"};
    args.insert(args.end(), extra.begin(), extra.end());
    testing::ChildProcess sim(testing::Binary("mocap-sim"), args);
    EXPECT_EQ(sim.Wait(std::chrono::seconds(20)), 2) << extra[0];
    EXPECT_NE(sim.Stderr().find(extra[0]), std::string::npos) << sim.Stderr();
  }
}

TEST(SimLive, BadScenarioExitsWithTheValidNames) {
  testing::ChildProcess sim(testing::Binary("mocap-sim"),
                            {"dance", "--live", "--bus-pub",
                             "ipc://" + (testing::ScratchDir() / "x.ipc").string(), "--control", "none"});
  const std::optional<int> code = sim.Wait(std::chrono::seconds(20));
  ASSERT_TRUE(code.has_value());
  EXPECT_NE(*code, 0);
  EXPECT_NE(sim.Stderr().find("valid: tpose"), std::string::npos) << sim.Stderr();
}

}  // namespace
}  // namespace mocap::sim
