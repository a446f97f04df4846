// A Service in this process (inproc bus and control socket), driven from the test thread over
// its real control socket and heartbeat topic.
#include "services/runtime/service.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "mocap/v1/markers.pb.h"
#include "services/runtime/context.h"
#include "services/runtime/control.h"

namespace mocap::runtime {
namespace {

using namespace std::chrono_literals;
using mocap::v1::ControlRequest;

// Runs a Service on its own thread; Init happens on the test thread before.
class RunningService {
 public:
  explicit RunningService(const std::string& id, std::vector<std::string> extra_args = {},
                          const std::function<void(Service&)>& setup = nullptr)
      : bus_("inproc://service-test-" + id), control_(bus_ + ".control") {
    Service::Options options;
    options.name = "svc" + id;
    options.handle_signals = false;
    service_ = std::make_unique<Service>(options);
    service_->OnReset([this] {
      ++resets;
      return Status::Ok();
    });
    service_->OnReload([this](const std::string& arg) {
      reload_argument = arg;
      return arg == "bad.json" ? InvalidArgument("bad.json: unreadable") : Status::Ok();
    });
    service_->Every(5ms, [this] { ++ticks; });
    std::vector<std::string> args = {"svc", "--bus-pub", bus_, "--status-interval", "0.05",
                                     "--log-level", "warning"};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    init_result_ = service_->Init(static_cast<int>(argv.size()), argv.data());
    if (!init_result_ && setup) setup(*service_);
    if (!init_result_) thread_ = std::thread([this] { exit_code = service_->Run(); });
  }
  ~RunningService() {
    service_->RequestStop();
    if (thread_.joinable()) thread_.join();
  }
  bool started() const { return !init_result_.has_value(); }
  Result<mocap::v1::ControlReply> Send(ControlRequest::Command command, std::string arg = "") {
    ControlRequest request;
    request.set_command(command);
    request.set_argument(std::move(arg));
    return SendControl(control_, request, 2000ms);
  }
  Service& service() { return *service_; }
  void Join() { thread_.join(); }
  const std::string& bus() const { return bus_; }

  std::atomic<int> resets{0};
  std::atomic<int> ticks{0};
  std::string reload_argument;
  std::atomic<int> exit_code{-1};

 private:
  std::string bus_, control_;
  std::unique_ptr<Service> service_;
  std::optional<int> init_result_;
  std::thread thread_;
};

TEST(RuntimeService, AnswersStatus) {
  RunningService s("status");
  ASSERT_TRUE(s.started());
  auto reply = s.Send(ControlRequest::COMMAND_STATUS);
  ASSERT_TRUE(reply.ok()) << reply.status().message();
  EXPECT_TRUE(reply->ok());
  EXPECT_EQ(reply->status().service(), "svcstatus");
  EXPECT_EQ(reply->status().state(), mocap::v1::SERVICE_STATE_RUNNING);
  EXPECT_EQ(reply->status().control_endpoint(), s.bus() + ".control");
  EXPECT_GT(reply->status().pid(), 0u);
}

TEST(RuntimeService, ResetAndReloadReachTheirHandlers) {
  RunningService s("reset");
  ASSERT_TRUE(s.started());
  auto reset = s.Send(ControlRequest::COMMAND_RESET);
  ASSERT_TRUE(reset.ok());
  EXPECT_TRUE(reset->ok());
  EXPECT_EQ(s.resets, 1);
  auto reload = s.Send(ControlRequest::COMMAND_RELOAD, "rig.json");
  ASSERT_TRUE(reload.ok());
  EXPECT_TRUE(reload->ok());
  EXPECT_EQ(s.reload_argument, "rig.json");
  auto failed = s.Send(ControlRequest::COMMAND_RELOAD, "bad.json");
  ASSERT_TRUE(failed.ok());
  EXPECT_FALSE(failed->ok());
  EXPECT_EQ(failed->error(), "bad.json: unreadable");
}

TEST(RuntimeService, StopAndStartToggleProducing) {
  RunningService s("startstop");
  ASSERT_TRUE(s.started());
  auto stop = s.Send(ControlRequest::COMMAND_STOP);
  ASSERT_TRUE(stop.ok());
  EXPECT_TRUE(stop->ok());
  EXPECT_EQ(stop->status().state(), mocap::v1::SERVICE_STATE_IDLE);
  auto start = s.Send(ControlRequest::COMMAND_START);
  ASSERT_TRUE(start.ok());
  EXPECT_EQ(start->status().state(), mocap::v1::SERVICE_STATE_RUNNING);
}

TEST(RuntimeService, UnknownAndMalformedRequestsAnsweredNotOk) {
  RunningService s("bad");
  ASSERT_TRUE(s.started());
  auto unknown = s.Send(static_cast<ControlRequest::Command>(99));
  ASSERT_TRUE(unknown.ok());
  EXPECT_FALSE(unknown->ok());
  EXPECT_NE(unknown->error().find("unknown control command 99"), std::string::npos);
  auto unspecified = s.Send(ControlRequest::COMMAND_UNSPECIFIED);
  ASSERT_TRUE(unspecified.ok());
  EXPECT_FALSE(unspecified->ok());
  // Garbage bytes on the control socket: a clear refusal, and the service lives on.
  zmq::socket_t req(ProcessContext(), zmq::socket_type::req);
  req.connect(s.bus() + ".control");
  req.send(zmq::buffer(std::string_view("\xff\xff\xff")), zmq::send_flags::none);
  zmq::message_t frame;
  ASSERT_TRUE(req.recv(frame));
  mocap::v1::ControlReply reply;
  ASSERT_TRUE(reply.ParseFromArray(frame.data(), static_cast<int>(frame.size())));
  EXPECT_FALSE(reply.ok());
  EXPECT_NE(reply.error().find("does not parse as mocap.v1.ControlRequest"), std::string::npos);
  EXPECT_TRUE(s.Send(ControlRequest::COMMAND_STATUS).ok());
}

TEST(RuntimeService, ShutdownCommandEndsRunPromptly) {
  RunningService s("shutdown");
  ASSERT_TRUE(s.started());
  const int64_t t0 = MonotonicNs();
  auto reply = s.Send(ControlRequest::COMMAND_SHUTDOWN);
  ASSERT_TRUE(reply.ok());
  EXPECT_TRUE(reply->ok());
  s.Join();
  EXPECT_LT(MonotonicNs() - t0, 1'000'000'000);
  EXPECT_EQ(s.exit_code, 0);
}

TEST(RuntimeService, HeartbeatCarriesTopicStatsAndTimersRun) {
  // The service subscribes to a publisher of ours; its heartbeat reports that topic.
  PublishSocket::Options feed_options;
  feed_options.endpoints = {"inproc://service-test-feed"};
  auto feed = PublishSocket::Bind(feed_options);
  ASSERT_TRUE(feed.ok());
  std::atomic<int> frames{0};
  RunningService s("heartbeat", {"--bus-sub", "inproc://service-test-feed"}, [&](Service& svc) {
    svc.subscriber().On<mocap::v1::MarkerFrame>(
        "markers", [&](const mocap::v1::MarkerFrame&, const Delivery&) { ++frames; });
  });
  ASSERT_TRUE(s.started());
  Subscriber::Options options;
  options.endpoints = {s.bus()};
  auto watcher = Subscriber::Connect(options);
  ASSERT_TRUE(watcher.ok());
  auto markers = feed.value()->Advertise<mocap::v1::MarkerFrame>("markers");
  mocap::v1::ServiceStatus status;
  bool seen = false;
  const int64_t end = MonotonicNs() + 10'000'000'000;
  while (!seen && MonotonicNs() < end) {
    mocap::v1::MarkerFrame m;
    m.mutable_header()->set_capture_time_ns(WallTimeNs());
    markers.Publish(m);
    if (!watcher.value()->Receive("status.svcheartbeat", &status, 20ms).ok()) continue;
    for (const auto& t : status.subscribed())
      if (t.topic() == "markers" && t.messages() > 0) seen = true;
  }
  ASSERT_TRUE(seen) << status.DebugString();
  EXPECT_EQ(status.service(), "svcheartbeat");
  EXPECT_EQ(status.header().frame_number(), -1);
  bool has_status_topic = false;
  for (const auto& t : status.published()) has_status_topic |= t.topic() == "status.svcheartbeat";
  EXPECT_TRUE(has_status_topic);
  EXPECT_GT(frames, 0);
  // The 5 ms timer fires from the loop (waiting on the condition, with a deadline).
  const int64_t tick_deadline = MonotonicNs() + 5'000'000'000;
  while (s.ticks < 3 && MonotonicNs() < tick_deadline) std::this_thread::yield();
  EXPECT_GE(s.ticks, 3);
}

TEST(RuntimeService, BadFlagsAndConfigReturnExitCodeTwo) {
  auto init = [](std::vector<std::string> args) {
    Service::Options options;
    options.name = "svc";
    options.default_bus_pub = "inproc://service-test-flags";
    options.handle_signals = false;
    Service service(options);
    args.insert(args.begin(), "svc");
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    return service.Init(static_cast<int>(argv.size()), argv.data());
  };
  EXPECT_EQ(init({"--bus-pub", "tcp:/nowhere"}), 2);
  EXPECT_EQ(init({"--status-interval", "-1"}), 2);
  EXPECT_EQ(init({"--log-level", "loud"}), 2);
  EXPECT_EQ(init({"--no-such-flag"}), 2);
  EXPECT_EQ(init({"--config", "no/such/file.yaml"}), 2);
  EXPECT_EQ(init({"--help"}), 0);
}

}  // namespace
}  // namespace mocap::runtime
