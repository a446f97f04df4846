// The live playback loop and the wait for subscribers, on a Service in this process (inproc
// bus): which subscriptions count, every frame handed to the publisher once and in order, the
// loop, the stop, the heartbeat's progress message.
#include "services/runtime/live_playback.h"

#include <gtest/gtest.h>

#include <vector>

#include "mocap/v1/markers.pb.h"

namespace mocap::runtime {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<Service> StartedService(const std::string& id) {
  Service::Options options;
  options.name = "playback" + id;
  options.handle_signals = false;
  auto service = std::make_unique<Service>(options);
  const std::vector<std::string> args = {"playback", "--bus-pub", "inproc://live-playback-" + id,
                                         "--control", "none", "--log-level", "warning"};
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  EXPECT_EQ(service->Init(static_cast<int>(argv.size()), argv.data()), std::nullopt);
  return service;
}

std::unique_ptr<Subscriber> SubscriberOf(const Service& service, const std::string& prefix) {
  Subscriber::Options options;
  options.endpoints = service.bus_endpoints();
  auto sub = Subscriber::Connect(options);
  EXPECT_TRUE(sub.ok()) << sub.status().message();
  sub.value()->On<mocap::v1::MarkerFrame>(prefix, [](const mocap::v1::MarkerFrame&, const Delivery&) {});
  return std::move(sub.value());
}

TEST(WaitForSubscribers, CountsSubscriptionsThatSelectTheTopic) {
  auto service = StartedService("count");
  // A subscriber of other topics only is not a consumer of `markers`.
  auto status_only = SubscriberOf(*service, "status.");
  ASSERT_TRUE(service->bus().WaitForSubscriber(5000ms));
  EXPECT_EQ(service->WaitForSubscribers("markers", 1, 100ms), Service::SubscriberWait::kTimedOut);
  EXPECT_EQ(service->bus().subscriptions_to("markers"), 0u);

  auto first = SubscriberOf(*service, "markers");
  EXPECT_EQ(service->WaitForSubscribers("markers", 1, 10s), Service::SubscriberWait::kSubscribed);
  // A second subscriber of the same topic is seen too (not only the first of a prefix), and so
  // is one of every topic ("" selects them all).
  auto second = SubscriberOf(*service, "mark");
  auto everything = SubscriberOf(*service, "");
  EXPECT_EQ(service->WaitForSubscribers("markers", 3, 10s), Service::SubscriberWait::kSubscribed);
  EXPECT_EQ(service->bus().subscriptions_to("markers"), 3u);
  EXPECT_EQ(service->bus().subscriptions_to("truth.markers"), 1u);
  EXPECT_EQ(service->bus().subscriptions_to("status.x"), 2u);
}

TEST(WaitForSubscribers, EndsAtOnceWhenTheServiceStops) {
  auto service = StartedService("stop");
  service->RequestStop();
  EXPECT_EQ(service->WaitForSubscribers("markers", 1, 60s), Service::SubscriberWait::kStopped);
}

TEST(PlayLive, HandsOutEveryFrameOnceInOrderThenHolds) {
  auto service = StartedService("once");
  LivePlayback::Options options;
  options.frame_count = 60;
  options.pacing = {.rate_hz = 600, .speed = 1};
  options.hold_s = 0.05;
  std::vector<int64_t> frames, numbers;
  Result<LivePlayback::Summary> run = PlayLive(*service, options, [&](int64_t frame, int64_t number) {
    frames.push_back(frame);
    numbers.push_back(number);
  });
  ASSERT_TRUE(run.ok()) << run.status().message();
  ASSERT_EQ(frames.size(), 60u);
  for (int k = 0; k < 60; ++k) {
    EXPECT_EQ(frames[k], k);
    EXPECT_EQ(numbers[k], k);
  }
  EXPECT_EQ(run->published, 60);
  EXPECT_EQ(run->pacing.frames, 60);
  EXPECT_FALSE(run->stopped);
  EXPECT_NEAR(run->pacing.rate_hz, 600, 0.25 * 600);
  EXPECT_EQ(service->CurrentStatus().message().rfind("frame 60 of 60, late ", 0), 0u)
      << service->CurrentStatus().message();
}

TEST(PlayLive, LoopsWithFrameNumbersCountingOnUntilTheServiceStops) {
  auto service = StartedService("loop");
  LivePlayback::Options options;
  options.frame_count = 7;
  options.loop = true;
  options.pacing = {.rate_hz = 2000, .speed = 1};
  std::vector<int64_t> frames, numbers;
  Result<LivePlayback::Summary> run = PlayLive(*service, options, [&](int64_t frame, int64_t number) {
    frames.push_back(frame);
    numbers.push_back(number);
    if (number == 29) service->RequestStop();
  });
  ASSERT_TRUE(run.ok()) << run.status().message();
  ASSERT_EQ(frames.size(), 30u);
  for (int k = 0; k < 30; ++k) {
    EXPECT_EQ(frames[k], k % 7);
    EXPECT_EQ(numbers[k], k);
  }
  EXPECT_TRUE(run->stopped);
}

TEST(PlayLive, WaitsForTheSubscriberBeforeFrameZero) {
  auto service = StartedService("wait");
  auto sub = SubscriberOf(*service, "markers");
  auto markers = service->Advertise<mocap::v1::MarkerFrame>("markers");
  LivePlayback::Options options;
  options.frame_count = 20;
  options.pacing = {.rate_hz = 1000, .speed = 1};
  options.wait_subscriber_s = 10;
  options.hold_s = 0.1;
  mocap::v1::MarkerFrame message;
  Result<LivePlayback::Summary> run = PlayLive(*service, options, [&](int64_t, int64_t number) {
    message.mutable_header()->set_frame_number(number);
    markers.Publish(message);
  });
  ASSERT_TRUE(run.ok()) << run.status().message();
  EXPECT_EQ(run->subscriber_wait, Service::SubscriberWait::kSubscribed);
  mocap::v1::MarkerFrame received;
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(sub->Receive("markers", &received, 5000ms).ok()) << "frame " << k;
    EXPECT_EQ(received.header().frame_number(), k);
  }
  EXPECT_EQ(sub->drops(), 0u);
}

TEST(PlayLive, BadOptionsAreRefusedNamingTheField) {
  auto service = StartedService("bad");
  LivePlayback::Options options;
  auto never = [](int64_t, int64_t) { FAIL() << "no frame for bad options"; };
  Result<LivePlayback::Summary> none = PlayLive(*service, options, never);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no frames"), std::string::npos);
  options.frame_count = 10;
  options.subscribers = 0;
  Result<LivePlayback::Summary> zero = PlayLive(*service, options, never);
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.status().message().find("subscribers"), std::string::npos);
  options.subscribers = 1;
  options.pacing.speed = -1;
  Result<LivePlayback::Summary> speed = PlayLive(*service, options, never);
  ASSERT_FALSE(speed.ok());
  EXPECT_NE(speed.status().message().find("speed"), std::string::npos);
}

}  // namespace
}  // namespace mocap::runtime
