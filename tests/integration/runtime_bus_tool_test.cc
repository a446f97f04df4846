// mocap-bus against a live publisher process: echo, hz, latency, list, control, and the errors
// for a wrong topic, an unreachable endpoint, a malformed endpoint and malformed payloads.
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/integration/runtime_test_support.h"

namespace mocap::testing {
namespace {

using namespace std::chrono_literals;
using Json = nlohmann::json;

RunResult Bus(std::vector<std::string> args) { return mocap::testing::Run(Binary("mocap-bus"), args, 60s); }

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) lines.push_back(line);
  return lines;
}

TEST(RuntimeBusTool, EchoPrintsMessagesAsJson) {
  LiveService s = StartTestService({"--markers", "4"});
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"echo", "markers", "--endpoint", s.bus, "--count", "3", "--seconds", "20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 3u) << r.out;
  int64_t previous = -1;
  for (const std::string& line : lines) {
    const Json message = Json::parse(line);
    ASSERT_EQ(message["markers"].size(), 4u) << line;
    EXPECT_DOUBLE_EQ(message["markers"][1]["position"]["y"].get<double>(), 1.0);
    // int64 fields are strings in protobuf's JSON mapping.
    const int64_t frame = std::stoll(message["header"]["frame_number"].get<std::string>());
    EXPECT_GT(frame, previous);
    previous = frame;
    EXPECT_EQ(message["header"]["source_id"], "testservice");
    EXPECT_EQ(message["header"]["stages"][0]["stage"], "testservice");
  }
}

TEST(RuntimeBusTool, HzMeasuresThePublishRate) {
  LiveService s = StartTestService({"--rate", "200"});
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"hz", "markers", "--endpoint", s.bus, "--seconds", "2.5", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_FALSE(lines.empty());
  const Json summary = Json::parse(lines.back());
  EXPECT_EQ(summary["topic"], "markers");
  // Two shared cores: allow for scheduling, but a wrong rate (e.g. 100 or 1000) must fail.
  EXPECT_NEAR(summary["rate_hz"].get<double>(), 200.0, 40.0) << r.out;
  EXPECT_GT(summary["messages"].get<int>(), 200);
  // The once-a-second lines came too.
  EXPECT_NE(r.out.find("markers: "), std::string::npos);
}

TEST(RuntimeBusTool, LatencyFromCaptureTime) {
  LiveService s = StartTestService({"--rate", "200"});
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"latency", "markers", "--endpoint", s.bus, "--count", "100",
                           "--seconds", "30", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json summary = Json::parse(Lines(r.out).back());
  EXPECT_EQ(summary["samples"], 100);
  const double p50 = summary["p50_ms"], p99 = summary["p99_ms"], max = summary["max_ms"];
  EXPECT_GT(p50, 0.0);
  EXPECT_LT(p50, 50.0);  // loopback: well under a frame
  EXPECT_LE(p50, p99);
  EXPECT_LE(p99, max * 1.01);
  // The text form names the stages of the header.
  const RunResult text = Bus({"latency", "markers", "--endpoint", s.bus, "--count", "20", "--seconds", "30"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("capture -> testservice publish"), std::string::npos) << text.out;
}

TEST(RuntimeBusTool, ListShowsTopicsTypesAndRates) {
  LiveService s = StartTestService({"--status-interval", "0.2"});
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"list", "--endpoint", s.bus, "--seconds", "1.5"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("markers"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mocap.v1.MarkerFrame"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("status.testservice"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mocap.v1.ServiceStatus"), std::string::npos) << r.out;
}

TEST(RuntimeBusTool, ControlPrintsTheReply) {
  LiveService s = StartTestService();
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"control", s.control, "status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json reply = Json::parse(Lines(r.out).back());
  EXPECT_EQ(reply["ok"], true);
  EXPECT_EQ(reply["status"]["service"], "testservice");
  const RunResult bad = Bus({"control", s.control, "explode"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("control command 'explode' is not one of"), std::string::npos);
}

TEST(RuntimeBusTool, WrongTopicNamesTheTopicsThatCame) {
  LiveService s = StartTestService();
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"echo", "markrs", "--endpoint", s.bus, "--seconds", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no messages on 'markrs' within"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("topics seen:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" markers"), std::string::npos) << r.err;
}

TEST(RuntimeBusTool, UnreachableEndpointIsReported) {
  const std::string nowhere = UnusedEndpoint();
  const RunResult r = Bus({"hz", "markers", "--endpoint", nowhere, "--seconds", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no messages on 'markers' within"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(nowhere + " (not connected"), std::string::npos) << r.err;
}

TEST(RuntimeBusTool, MalformedEndpointRejected) {
  const RunResult r = Bus({"echo", "markers", "--endpoint", "tcp:/127.0.0.1:6000", "--seconds", "1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bus endpoint 'tcp:/127.0.0.1:6000'"), std::string::npos) << r.err;
  const RunResult name = Bus({"echo", "markers", "--endpoint", "trackr", "--seconds", "1"});
  EXPECT_EQ(name.exit_code, 2);
  EXPECT_NE(name.err.find("no default endpoint for service 'trackr'"), std::string::npos) << name.err;
}

TEST(RuntimeBusTool, MalformedPayloadsAreCountedAndEchoCarriesOn) {
  LiveService s = StartTestService({"--malformed-every", "3", "--rate", "200"});
  ASSERT_FALSE(s.bus.empty());
  const RunResult r = Bus({"echo", "markers", "--endpoint", s.bus, "--count", "10", "--seconds", "30"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(r.out).size(), 10u);
  EXPECT_NE(r.err.find("malformed message on 'markers'"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace mocap::testing
