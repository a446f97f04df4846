// Starting mocap-runtime-testservice on ephemeral ports and reading back where it bound.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <regex>
#include <string>
#include <vector>

#include "services/runtime/bus.h"
#include "tests/util/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::testing {

struct LiveService {
  std::unique_ptr<ChildProcess> process;
  std::string bus;      // data endpoint as bound
  std::string control;  // control endpoint as bound
};

// The endpoint a service logged as "<what> bound to ENDPOINT", "" when it did not.
inline std::string BoundEndpoint(const std::string& log, const std::string& what) {
  std::smatch m;
  if (std::regex_search(log, m, std::regex(what + R"( bound to (\S+))"))) return m[1];
  return "";
}

// Starts the test service with `args` after ephemeral bus and control endpoints, and waits until
// it has logged both. On failure `bus` is empty and the test has failed.
inline LiveService StartTestService(std::vector<std::string> args = {}) {
  LiveService live;
  std::vector<std::string> all = {"--bus-pub", "tcp://127.0.0.1:*", "--control", "tcp://127.0.0.1:*"};
  all.insert(all.end(), args.begin(), args.end());
  live.process = std::make_unique<ChildProcess>(Binary("mocap-runtime-testservice"), all);
  if (!live.process->WaitForOutput("control socket bound to", std::chrono::seconds(20))) {
    ADD_FAILURE() << "test service did not start: " << live.process->Stderr();
    return live;
  }
  const std::string log = live.process->Stderr();
  live.bus = BoundEndpoint(log, "bus publisher");
  live.control = BoundEndpoint(log, "control socket");
  EXPECT_FALSE(live.bus.empty()) << log;
  EXPECT_FALSE(live.control.empty()) << log;
  return live;
}

// A tcp endpoint on loopback where nothing listens (bound once, then closed): for a process that
// never answers, or that others connect to before it starts.
inline std::string UnusedEndpoint() {
  mocap::runtime::PublishSocket::Options options;
  auto probe = mocap::runtime::PublishSocket::Bind(options);
  return probe.ok() ? probe.value()->endpoints().front() : "tcp://127.0.0.1:1";
}

}  // namespace mocap::testing
