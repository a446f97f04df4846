// mocap-sim --live: the scenario's observed cloud on `markers`, frame after frame, exactly the
// cloud MakeScenario builds for the same options.
#include <gtest/gtest.h>

#include <csignal>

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
