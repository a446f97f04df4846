// The lifecycle every process of the system is built on.
//
// A Service parses the common flags and the config file, binds the bus publisher and the control
// socket, connects the subscriber, installs SIGINT/SIGTERM handlers and runs the loop that moves
// messages, answers control requests and publishes a mocap.v1.ServiceStatus heartbeat on
// `status.<name>`. The program adds its own flags and config keys before Init, registers its
// handlers, and calls Run (or Poll in its own loop). Everything happens on the thread that calls
// Run/Poll; handlers never race with each other. Register subscriber handlers and timers before
// Run or from inside a handler, never from another thread. The loop waits at most 100 ms at a
// time and a signal wakes it at once, so Run returns within 1 s of a stop unless a handler itself
// runs that long. A reply to a shutdown command is delivered before the process exits (the
// control socket is flushed when the Service is destroyed); the final STOPPING heartbeat is sent
// but may be lost if the process exits at once.
//
// Common flags (each also a config file key, in brackets; flags win over the file, the file over
// the defaults):
//   --name NAME              instance name, topic suffix of the heartbeat   [name]
//   --config FILE            YAML or JSON file of keys (see config.h)
//   --control ENDPOINT       control socket, default data port + 50; "none" [control]
//   --bus-pub ENDPOINT,...   endpoints the publisher binds                  [bus.pub]
//   --bus-sub ENDPOINT,...   endpoints the subscriber connects to           [bus.sub]
//   --status-interval SEC    heartbeat period in seconds                    [status_interval_s]
//   --log-level LEVEL        debug, info, warning, error, off               [log_level]
//
// Example: a tracker-like service.
//
//   int main(int argc, char** argv) {
//     mocap::runtime::Service service("tracker", "real-time skeleton tracker");
//     std::string skeleton;
//     double gate_m = 0.05;
//     service.cli().add_option("--skeleton", skeleton, "skeleton file")->required();  // CLI11
//     service.config().Bind("gate_m", &gate_m, "association gate in metres");
//     if (std::optional<int> exit = service.Init(argc, argv)) return *exit;
//     auto pose = service.Advertise<mocap::v1::SkeletonPose>("pose.alice");
//     service.subscriber().On<mocap::v1::MarkerFrame>(
//         "markers", [&](const mocap::v1::MarkerFrame& frame, const mocap::runtime::Delivery&) {
//           if (!service.producing()) return;
//           mocap::v1::SkeletonPose out = Track(frame);   // copy frame.header() into out first
//           pose.Publish(out);
//         });
//     service.OnReset([&] { tracker.Reset(); return mocap::Status::Ok(); });
//     return service.Run();   // returns within 1 s of SIGINT, SIGTERM or a shutdown command
//   }
//
// A producer with its own clock (a simulator at 120 Hz) uses Every, or its own loop:
//   service.Every(std::chrono::nanoseconds(8'333'333), [&] { PublishFrame(); });
//   while (service.Poll(std::chrono::milliseconds(5))) { ... }
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/v1/status.pb.h"
#include "services/base/status.h"
#include "services/runtime/bus.h"
#include "services/runtime/config.h"

namespace CLI {
class App;
}

namespace mocap::runtime {

class Service {
 public:
  struct Options {
    // Default instance name (--name overrides); the heartbeat goes out on `status.<name>`.
    std::string name = "service";
    // One line for --help.
    std::string description;
    // Endpoint the bus publisher binds by default; empty: DefaultEndpoint(name) when the table
    // in endpoint.h knows the name, otherwise an ephemeral port on loopback.
    std::string default_bus_pub;
    // Endpoints the subscriber connects to by default.
    std::vector<std::string> default_bus_sub;
    // Name of the StageTime this service appends to published headers; empty: the name.
    std::string stage;
    // Heartbeat period by default, seconds.
    double status_interval_s = 1.0;
    // High-water marks of the publisher and the subscriber (messages).
    int send_hwm = 1000;
    int receive_hwm = 1000;
    // Install SIGINT/SIGTERM handlers in Init (off for services embedded in a test process).
    bool handle_signals = true;
  };

  explicit Service(Options options);
  // The common case: every other option at its default.
  explicit Service(std::string name, std::string description = "");
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Add program-specific flags and config keys before Init.
  CLI::App& cli();
  ConfigSchema& config();

  // Parses flags and the config file, binds the sockets, installs the signal handlers. Returns
  // nullopt to go on, or the exit code to return from main: 0 after --help, 2 for a bad flag or
  // config file, 1 when a socket cannot be bound. Errors are printed naming flag, file and key.
  std::optional<int> Init(int argc, const char* const* argv);

  const std::string& name() const;
  PublishSocket& bus();
  template <typename T>
  Publisher<T> Advertise(std::string_view topic) {
    return bus().Advertise<T>(topic);
  }
  Subscriber& subscriber();
  // As bound (ephemeral ports resolved); empty control endpoint when disabled.
  const std::vector<std::string>& bus_endpoints() const;
  const std::string& control_endpoint() const;

  // Control handlers. A command without a handler is answered ok=false, "not supported".
  void OnReload(std::function<Status(const std::string& argument)> handler);
  void OnReset(std::function<Status()> handler);
  // Called on start/stop commands; producing() follows them either way.
  void OnStart(std::function<Status()> handler);
  void OnStop(std::function<Status()> handler);
  // Adds service-specific content to every status (heartbeat and status replies).
  void OnStatus(std::function<void(mocap::v1::ServiceStatus*)> handler);
  // Calls `task` every `period` from the loop (a late call is not repeated to catch up).
  void Every(std::chrono::nanoseconds period, std::function<void()> task);

  // False after a stop command until a start command.
  bool producing() const;
  // A note for the status (the last error or warning).
  void SetMessage(std::string message);
  // Records one latency of a named stage of this service (e.g. "capture->tracker"); reported in
  // the heartbeat as p50/p99/max over the interval. Allocation-free after the first use.
  void RecordLatency(std::string_view stage, int64_t latency_ns);

  // How a wait for subscribers ended.
  enum class SubscriberWait { kSubscribed, kTimedOut, kStopped };
  // Waits until `count` subscriptions selecting `topic` have reached the bus publisher (see
  // PublishSocket::subscriptions_to), or `timeout` passes, or the service is stopped; the loop
  // turns meanwhile (control requests, signals, heartbeat). The way around ZeroMQ's slow joiner
  // for a producer whose first frames matter: what is sent before a subscription arrives is
  // lost to that subscriber.
  SubscriberWait WaitForSubscribers(std::string_view topic, int count, std::chrono::nanoseconds timeout);

  // Loops until SIGINT, SIGTERM, a shutdown command or RequestStop; returns the exit code.
  int Run();
  // One turn of the loop: waits up to `max_wait` for messages, control requests, timers and the
  // heartbeat, and handles what came. False once a stop was requested.
  bool Poll(std::chrono::nanoseconds max_wait);
  // Thread-safe and async-signal-safe; the loop wakes at once.
  void RequestStop();
  bool stop_requested() const;

  // The current status (rates over the interval so far).
  mocap::v1::ServiceStatus CurrentStatus();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Copies a TopicReport into its protobuf form.
void ToProto(const TopicReport& report, mocap::v1::TopicStats* stats);

}  // namespace mocap::runtime
