// What the tracker's and the C3D player's process tests share: starting a service on an
// ephemeral loopback port and reading back where it bound, waiting for a subscription to take
// effect, and reading the batch tool's CSV files.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "mocap/v1/status.pb.h"
#include "services/runtime/bus.h"
#include "tests/integration/runtime_test_support.h"
#include "tests/util/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::testing {

struct StartedService {
  std::unique_ptr<ChildProcess> process;
  std::string bus;  // data endpoint as bound
};

// Starts `binary` with `args` (which should include --bus-pub tcp://127.0.0.1:* or a fixed
// endpoint) and waits until it has logged where its publisher is bound. On failure `bus` is empty
// and the test has failed.
inline StartedService StartService(const std::string& binary, const std::vector<std::string>& args,
                                   std::chrono::seconds timeout = std::chrono::seconds(30)) {
  StartedService s;
  s.process = std::make_unique<ChildProcess>(Binary(binary), args);
  if (!s.process->WaitForOutput("bus publisher bound to", timeout)) {
    ADD_FAILURE() << binary << " did not start:\n" << s.process->Stdout() << s.process->Stderr();
    return s;
  }
  const std::string log = s.process->Stderr() + s.process->Stdout();
  s.bus = BoundEndpoint(log, "bus publisher");
  EXPECT_FALSE(s.bus.empty()) << log;
  return s;
}

// Waits for the heartbeat of `service` on `subscriber`: once it arrives, every subscription this
// subscriber made earlier on the same connection is in effect at the publisher too.
inline bool WaitForHeartbeat(runtime::Subscriber& subscriber, const std::string& service,
                             std::chrono::milliseconds timeout, v1::ServiceStatus* status = nullptr) {
  v1::ServiceStatus s;
  const Status received = subscriber.Receive("status." + service, &s, timeout);
  if (status) *status = s;
  return received.ok();
}

// A CSV file as rows of fields (the header row dropped). Fields never hold commas here.
inline std::vector<std::vector<std::string>> ReadCsvRows(const std::filesystem::path& path,
                                                         const std::string& expected_header) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) {
    ADD_FAILURE() << path << ": empty or unreadable";
    return rows;
  }
  EXPECT_EQ(line, expected_header) << path;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string field;
    while (std::getline(ss, field, ',')) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    rows.push_back(std::move(fields));
  }
  return rows;
}

}  // namespace mocap::testing
