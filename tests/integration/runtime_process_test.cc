// A real service process: graceful stop on SIGINT/SIGTERM and on a shutdown command within 1 s,
// control commands answered, flag and config file errors reported naming what and where.
#include <signal.h>

#include <fstream>

#include "services/runtime/clock.h"
#include "services/runtime/control.h"
#include "tests/integration/runtime_test_support.h"

namespace mocap::testing {
namespace {

using namespace std::chrono_literals;
using mocap::v1::ControlRequest;
using runtime::MonotonicNs;

Result<mocap::v1::ControlReply> Send(const LiveService& s, ControlRequest::Command command,
                                     std::string argument = "") {
  ControlRequest request;
  request.set_command(command);
  request.set_argument(std::move(argument));
  return runtime::SendControl(s.control, request, 5000ms);
}

// Waits until the service answers on its control socket, i.e. its loop is running.
void WaitUntilAnswering(const LiveService& s) {
  ASSERT_TRUE(Send(s, ControlRequest::COMMAND_STATUS).ok());
}

void ExpectStopsWithinOneSecond(int signal, const char* name) {
  LiveService s = StartTestService();
  ASSERT_FALSE(s.bus.empty());
  WaitUntilAnswering(s);
  const int64_t t0 = MonotonicNs();
  s.process->Signal(signal);
  const std::optional<int> status = s.process->Wait(1000ms);
  const double seconds = static_cast<double>(MonotonicNs() - t0) * 1e-9;
  ASSERT_TRUE(status.has_value()) << "still running 1 s after " << name;
  EXPECT_EQ(*status, 0) << s.process->Stderr();
  EXPECT_LT(seconds, 1.0);
  EXPECT_NE(s.process->Stderr().find(std::string(name) + " received, stopping"), std::string::npos)
      << s.process->Stderr();
}

TEST(RuntimeProcess, StopsWithinOneSecondOnSigint) { ExpectStopsWithinOneSecond(SIGINT, "SIGINT"); }

TEST(RuntimeProcess, StopsWithinOneSecondOnSigterm) {
  ExpectStopsWithinOneSecond(SIGTERM, "SIGTERM");
}

TEST(RuntimeProcess, ShutdownCommandStopsWithinOneSecond) {
  LiveService s = StartTestService();
  ASSERT_FALSE(s.bus.empty());
  const int64_t t0 = MonotonicNs();
  auto reply = Send(s, ControlRequest::COMMAND_SHUTDOWN);
  ASSERT_TRUE(reply.ok()) << reply.status().message();
  EXPECT_TRUE(reply->ok());
  const std::optional<int> status = s.process->Wait(1000ms);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 0);
  EXPECT_LT(MonotonicNs() - t0, 1'000'000'000);
}

TEST(RuntimeProcess, ControlCommandsAnswered) {
  LiveService s = StartTestService({"--rate", "200"});
  ASSERT_FALSE(s.bus.empty());
  auto status = Send(s, ControlRequest::COMMAND_STATUS);
  ASSERT_TRUE(status.ok()) << status.status().message();
  EXPECT_TRUE(status->ok());
  EXPECT_EQ(status->status().service(), "testservice");
  EXPECT_EQ(status->status().state(), mocap::v1::SERVICE_STATE_RUNNING);
  EXPECT_EQ(status->status().pid(), static_cast<uint32_t>(s.process->pid()));
  EXPECT_EQ(status->status().control_endpoint(), s.control);
  // Reset runs the service's handler before the reply is built: its frame counter is back at 0.
  auto reset = Send(s, ControlRequest::COMMAND_RESET);
  ASSERT_TRUE(reset.ok());
  EXPECT_TRUE(reset->ok());
  EXPECT_EQ(reset->status().message(), "frame 0");
  auto refused = Send(s, ControlRequest::COMMAND_RELOAD, "fail");
  ASSERT_TRUE(refused.ok());
  EXPECT_FALSE(refused->ok());
  EXPECT_EQ(refused->error(), "reload of 'fail' refused on purpose");
  auto stop = Send(s, ControlRequest::COMMAND_STOP);
  ASSERT_TRUE(stop.ok());
  EXPECT_EQ(stop->status().state(), mocap::v1::SERVICE_STATE_IDLE);
  s.process->Signal(SIGINT);
  EXPECT_EQ(s.process->Wait(2000ms), 0);
}

TEST(RuntimeProcess, ControlOfAnAbsentServiceTimesOutNamingTheEndpoint) {
  const std::string nowhere = UnusedEndpoint();
  ControlRequest request;
  request.set_command(ControlRequest::COMMAND_STATUS);
  auto reply = runtime::SendControl(nowhere, request, 300ms);
  ASSERT_FALSE(reply.ok());
  EXPECT_NE(reply.status().message().find("no reply from control endpoint " + nowhere),
            std::string::npos);
}

std::filesystem::path WriteConfig(const std::string& name, const std::string& text) {
  const auto path = ScratchDir() / name;
  std::ofstream(path) << text;
  return path;
}

TEST(RuntimeProcess, ConfigFileSetsKeysAndFlagsWin) {
  const auto config = WriteConfig("ok.yaml", "name: configured\nrate_hz: 50\nstatus_interval_s: 0.5\n");
  {
    LiveService s = StartTestService({"--config", config.string()});
    ASSERT_FALSE(s.bus.empty());
    auto status = Send(s, ControlRequest::COMMAND_STATUS);
    ASSERT_TRUE(status.ok());
    EXPECT_EQ(status->status().service(), "configured");
  }
  LiveService s = StartTestService({"--config", config.string(), "--name", "flagged"});
  ASSERT_FALSE(s.bus.empty());
  auto status = Send(s, ControlRequest::COMMAND_STATUS);
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(status->status().service(), "flagged");
}

struct BadInput {
  std::vector<std::string> args;
  std::string expected;  // in stderr
};

TEST(RuntimeProcess, BadConfigAndFlagsReportedWithExitCodeTwo) {
  const auto typo = WriteConfig("typo.yaml", "rate_hz: 10\nrate: 20\n");
  const auto type = WriteConfig("type.yaml", "rate_hz: fast\n");
  const auto syntax = WriteConfig("syntax.yaml", "rate_hz: [1,\n");
  const auto json = WriteConfig("bad.json", "{\"rate_hz\": 10,}");
  const std::vector<BadInput> cases = {
      {{"--config", "no/such/service.yaml"}, "config file 'no/such/service.yaml' does not exist"},
      {{"--config", typo.string()}, typo.string() + ":2:1: unknown key 'rate'"},
      {{"--config", type.string()}, type.string() + ":1:10: key 'rate_hz': expected a number, got string \"fast\""},
      {{"--config", syntax.string()}, syntax.string() + ":2:1: YAML syntax error"},
      {{"--config", json.string()}, json.string() + ": JSON parse error"},
      {{"--bus-pub", "tcp:/127.0.0.1:6000"}, "bus endpoint 'tcp:/127.0.0.1:6000'"},
      {{"--bus-sub", "tcp://127.0.0.1:*"}, "cannot connect to a wildcard"},
      {{"--log-level", "chatty"}, "log level 'chatty' is not one of"},
      {{"--rate", "often"}, "--rate"},
  };
  for (const BadInput& c : cases) {
    std::vector<std::string> args = {"--bus-pub", "tcp://127.0.0.1:*", "--control", "none"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    if (c.args[0] == "--bus-pub") args.erase(args.begin(), args.begin() + 2);
    const RunResult r = mocap::testing::Run(Binary("mocap-runtime-testservice"), args, 20s);
    EXPECT_EQ(r.exit_code, 2) << c.args[0] << " " << c.args[1] << ": " << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << "expected '" << c.expected
                                                         << "' in: " << r.err;
  }
}

TEST(RuntimeProcess, BusyPortIsReportedWithExitCodeOne) {
  LiveService first = StartTestService();
  ASSERT_FALSE(first.bus.empty());
  const RunResult r = mocap::testing::Run(Binary("mocap-runtime-testservice"),
                          {"--bus-pub", first.bus, "--control", "none"}, 20s);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot bind bus endpoint " + first.bus), std::string::npos) << r.err;
}

}  // namespace
}  // namespace mocap::testing
