// mocap-bus: look at the bus from the command line, as `ros2 topic` does for ROS.
//
//   mocap-bus list    [--endpoint E]... [--seconds S]        topics seen, with types and rates
//   mocap-bus echo    TOPIC [--count N] [--seconds S]        messages as JSON, one per line
//   mocap-bus hz      TOPIC [--seconds S] [--json]           arrival rate and interval jitter
//   mocap-bus latency TOPIC [--seconds S] [--json]           header capture time -> now
//   mocap-bus control SERVICE|ENDPOINT COMMAND [ARGUMENT]    status, reload, reset, shutdown, ...
//
// TOPIC is a topic name or a pattern with `*` ("cam.*.blobs"). --endpoint takes endpoints or
// service names from the default table (endpoint.h); without it, every default endpoint.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>

#include <google/protobuf/util/json_util.h>

#include "services/runtime/bus.h"
#include "services/runtime/clock.h"
#include "services/runtime/control.h"
#include "services/runtime/endpoint.h"
#include "services/runtime/log.h"
#include "services/runtime/topic_types.h"

namespace {

using namespace mocap::runtime;

volatile std::sig_atomic_t g_interrupted = 0;
void OnInterrupt(int) { g_interrupted = 1; }

struct CommonFlags {
  std::vector<std::string> endpoints;
  double seconds = 0;
  uint64_t count = 0;
  bool json = false;
};

void AddCommon(CLI::App* cmd, CommonFlags* flags, double default_seconds) {
  flags->seconds = default_seconds;
  cmd->add_option("--endpoint,-e", flags->endpoints,
                  "endpoint or service name to connect to (repeatable; default: every default "
                  "endpoint)");
  cmd->add_option("--seconds,-s", flags->seconds, "stop after this many seconds (0: no limit)")
      ->capture_default_str();
}

// Connects a subscriber to the endpoints of `flags` (or the whole default table).
mocap::Result<std::unique_ptr<Subscriber>> Connect(const CommonFlags& flags) {
  Subscriber::Options options;
  options.name = "mocap-bus";
  if (flags.endpoints.empty()) {
    for (const ServiceEndpoints& e : DefaultEndpointTable()) options.endpoints.push_back(e.data);
  }
  for (const std::string& e : flags.endpoints) {
    mocap::Result<std::string> resolved = ResolveEndpoint(e, EndpointUse::kConnect);
    if (!resolved.ok()) return resolved.status().WithContext("--endpoint");
    options.endpoints.push_back(resolved.value());
  }
  return Subscriber::Connect(options);
}

std::string Endpoints(Subscriber& sub) {
  if (sub.endpoints().size() > 4) {
    int connected = 0;
    for (const auto& c : sub.Connections())
      connected += c.state == Subscriber::ConnectionState::kConnected;
    return std::to_string(sub.endpoints().size()) + " default endpoints (" +
           std::to_string(connected) + " connected)";
  }
  return sub.DescribeConnections();
}

// Runs the receive loop: `on_message` for each message whose topic matches `pattern`,
// `every_second` once a second, until the time, the count or Ctrl-C ends it. Returns the matching
// messages seen.
struct Loop {
  Subscriber* sub;
  std::string pattern;
  const CommonFlags* flags;
  std::map<std::string, uint64_t> seen_topics;
  uint64_t matched = 0;
  double elapsed_s = 0;

  void Run(const std::function<void(std::string_view, std::string_view, const mocap::v1::Header&,
                                    const Delivery&)>& on_message,
           const std::function<void()>& every_second) {
    sub->OnRaw("", [&](std::string_view payload, const mocap::v1::Header& header,
                       const Delivery& d) {
      ++seen_topics[std::string(d.topic)];
      if (!TopicMatches(pattern, d.topic)) return;
      if (flags->count > 0 && matched >= flags->count) return;
      ++matched;
      on_message(d.topic, payload, header, d);
    });
    const int64_t start = MonotonicNs();
    int64_t next_tick = start + 1'000'000'000;
    bool warned = false;
    while (!g_interrupted) {
      const int64_t now = MonotonicNs();
      elapsed_s = static_cast<double>(now - start) * 1e-9;
      if (flags->seconds > 0 && elapsed_s >= flags->seconds) break;
      if (flags->count > 0 && matched >= flags->count) break;
      sub->Poll(std::chrono::milliseconds(50));
      if (MonotonicNs() >= next_tick) {
        next_tick += 1'000'000'000;
        if (every_second) every_second();
      }
      if (!warned && matched == 0 && elapsed_s > 3) {
        warned = true;
        std::cerr << "mocap-bus: no messages on '" << pattern << "' yet from " << Endpoints(*sub)
                  << "\n";
      }
    }
    elapsed_s = static_cast<double>(MonotonicNs() - start) * 1e-9;
  }

  // The error for "nothing came": which topics did come, and the connection state.
  int ReportNothing() {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%.1f", elapsed_s);
    std::cerr << "mocap-bus: no messages on '" << pattern << "' within " << seconds << " s from "
              << sub->DescribeConnections();
    if (!seen_topics.empty()) {
      std::cerr << "; topics seen:";
      for (const auto& [topic, n] : seen_topics) std::cerr << " " << topic;
    }
    if (sub->malformed() > 0) std::cerr << "; " << sub->malformed() << " malformed messages";
    std::cerr << "\n";
    return 1;
  }
};

std::string Ms(double ms) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", ms);
  return text;
}

int List(const CommonFlags& flags) {
  auto sub = Connect(flags);
  if (!sub.ok()) {
    std::cerr << "mocap-bus: " << sub.status().message() << "\n";
    return 2;
  }
  struct Seen {
    uint64_t messages = 0, bytes = 0;
  };
  std::map<std::string, Seen> topics;
  Loop loop{sub.value().get(), "*", &flags, {}, 0, 0};
  loop.Run([&](std::string_view topic, std::string_view payload, const mocap::v1::Header&,
               const Delivery&) {
    Seen& s = topics[std::string(topic)];
    ++s.messages;
    s.bytes += payload.size();
  }, nullptr);
  if (topics.empty()) return loop.ReportNothing();
  std::printf("%-28s %-26s %10s %10s %12s\n", "topic", "type", "messages", "rate_hz", "bytes/s");
  for (const auto& [topic, s] : topics) {
    const auto* type = MessageTypeForTopic(topic);
    std::printf("%-28s %-26s %10llu %10.2f %12.0f\n", topic.c_str(),
                type ? type->full_name().c_str() : "(unknown)",
                static_cast<unsigned long long>(s.messages),
                static_cast<double>(s.messages) / loop.elapsed_s,
                static_cast<double>(s.bytes) / loop.elapsed_s);
  }
  const uint64_t drops = sub.value()->drops(), malformed = sub.value()->malformed();
  if (drops > 0 || malformed > 0)
    std::printf("(%llu messages lost to sequence gaps, %llu malformed)\n",
                static_cast<unsigned long long>(drops), static_cast<unsigned long long>(malformed));
  return 0;
}

int Echo(const std::string& pattern, const CommonFlags& flags, bool pretty, bool with_topic) {
  auto sub = Connect(flags);
  if (!sub.ok()) {
    std::cerr << "mocap-bus: " << sub.status().message() << "\n";
    return 2;
  }
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = pretty;
  options.preserve_proto_field_names = true;
  std::map<std::string, std::unique_ptr<google::protobuf::Message>> messages;
  std::map<std::string, bool> reported;
  Loop loop{sub.value().get(), pattern, &flags, {}, 0, 0};
  std::string json;
  loop.Run([&](std::string_view topic_view, std::string_view payload, const mocap::v1::Header&,
               const Delivery&) {
    const std::string topic(topic_view);
    auto it = messages.find(topic);
    if (it == messages.end()) {
      auto made = NewMessageForTopic(topic);
      if (!made.ok()) {
        if (!reported[topic]) std::cerr << "mocap-bus: " << made.status().message() << "\n";
        reported[topic] = true;
        return;
      }
      it = messages.emplace(topic, std::move(made.value())).first;
    }
    google::protobuf::Message& message = *it->second;
    if (!message.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
      std::cerr << "mocap-bus: payload on '" << topic << "' (" << payload.size()
                << " bytes) does not parse as " << message.GetDescriptor()->full_name() << "\n";
      return;
    }
    json.clear();
    (void)google::protobuf::util::MessageToJsonString(message, &json, options);
    if (with_topic) std::cout << "{\"topic\":\"" << topic << "\",\"message\":" << json << "}\n";
    else std::cout << json << "\n";
    std::cout.flush();
  }, nullptr);
  if (loop.matched == 0) return loop.ReportNothing();
  return 0;
}

int Hz(const std::string& pattern, const CommonFlags& flags) {
  auto sub = Connect(flags);
  if (!sub.ok()) {
    std::cerr << "mocap-bus: " << sub.status().message() << "\n";
    return 2;
  }
  struct Rate {
    uint64_t total = 0, drops = 0;
    int64_t first_ns = 0, last_ns = 0;
    // Current one-second window: count and interval statistics.
    uint64_t window = 0, intervals = 0;
    double sum = 0, sum2 = 0, min = 1e300, max = 0;
  };
  std::map<std::string, Rate> rates;
  Loop loop{sub.value().get(), pattern, &flags, {}, 0, 0};
  loop.Run([&](std::string_view topic, std::string_view, const mocap::v1::Header&,
               const Delivery& d) {
    Rate& r = rates[std::string(topic)];
    const int64_t now = MonotonicNs();
    if (r.total > 0) {
      const double dt = static_cast<double>(now - r.last_ns) * 1e-6;
      r.sum += dt;
      r.sum2 += dt * dt;
      ++r.intervals;
      r.min = std::min(r.min, dt);
      r.max = std::max(r.max, dt);
    } else {
      r.first_ns = now;
    }
    r.last_ns = now;
    ++r.total;
    ++r.window;
    r.drops += d.gap;
  }, [&] {
    for (auto& [topic, r] : rates) {
      if (r.window == 0) {
        std::printf("%s: no messages in the last second\n", topic.c_str());
        continue;
      }
      if (r.intervals == 0) {
        std::printf("%s: 1 message in the last second\n", topic.c_str());
        r.window = 0;
        continue;
      }
      const double n = static_cast<double>(r.intervals);
      const double mean = r.sum / n;
      const double var = std::max(0.0, r.sum2 / n - mean * mean);
      std::printf("%s: %.2f Hz  interval min %s ms  max %s ms  std %s ms  window %llu\n",
                  topic.c_str(), mean > 0 ? 1e3 / mean : 0.0, Ms(r.min).c_str(), Ms(r.max).c_str(),
                  Ms(std::sqrt(var)).c_str(), static_cast<unsigned long long>(r.window));
      r.window = r.intervals = 0;
      r.sum = r.sum2 = 0;
      r.min = 1e300;
      r.max = 0;
    }
    std::fflush(stdout);
  });
  if (loop.matched == 0) return loop.ReportNothing();
  for (const auto& [topic, r] : rates) {
    const double span = static_cast<double>(r.last_ns - r.first_ns) * 1e-9;
    const double hz = r.total > 1 && span > 0 ? static_cast<double>(r.total - 1) / span : 0;
    if (flags.json) {
      std::printf("{\"topic\":\"%s\",\"messages\":%llu,\"rate_hz\":%.3f,\"drops\":%llu,\"seconds\":%.3f}\n",
                  topic.c_str(), static_cast<unsigned long long>(r.total), hz,
                  static_cast<unsigned long long>(r.drops), span);
    } else {
      std::printf("%s: average %.2f Hz over %.1f s (%llu messages, %llu lost to sequence gaps)\n",
                  topic.c_str(), hz, span, static_cast<unsigned long long>(r.total),
                  static_cast<unsigned long long>(r.drops));
    }
  }
  return 0;
}

int Latency(const std::string& pattern, const CommonFlags& flags) {
  auto sub = Connect(flags);
  if (!sub.ok()) {
    std::cerr << "mocap-bus: " << sub.status().message() << "\n";
    return 2;
  }
  LatencyHistogram window, total;
  // Per stage: capture -> the stage's publish time, over the whole run.
  std::vector<std::pair<std::string, std::unique_ptr<LatencyHistogram>>> stages;
  uint64_t without_capture_time = 0;
  Loop loop{sub.value().get(), pattern, &flags, {}, 0, 0};
  loop.Run([&](std::string_view, std::string_view, const mocap::v1::Header& header,
               const Delivery& d) {
    if (header.capture_time_ns() <= 0) {
      ++without_capture_time;
      return;
    }
    const int64_t latency = d.receive_time_ns - header.capture_time_ns();
    window.Add(latency);
    total.Add(latency);
    for (const mocap::v1::StageTime& st : header.stages()) {
      auto it = std::find_if(stages.begin(), stages.end(),
                             [&](const auto& s) { return s.first == st.stage(); });
      if (it == stages.end()) {
        stages.emplace_back(st.stage(), std::make_unique<LatencyHistogram>());
        it = stages.end() - 1;
      }
      it->second->Add(st.publish_time_ns() - header.capture_time_ns());
    }
  }, [&] {
    if (window.count() == 0) return;
    const auto s = window.Summarise();
    std::printf("%s: latency p50 %s ms  p99 %s ms  max %s ms  (%llu samples)\n", pattern.c_str(),
                Ms(s.p50_ms).c_str(), Ms(s.p99_ms).c_str(), Ms(s.max_ms).c_str(),
                static_cast<unsigned long long>(s.samples));
    std::fflush(stdout);
    window.Reset();
  });
  if (loop.matched == 0) return loop.ReportNothing();
  if (total.count() == 0) {
    std::cerr << "mocap-bus: " << loop.matched << " messages on '" << pattern
              << "' but none carries a capture time (header.capture_time_ns is 0)\n";
    return 1;
  }
  const auto s = total.Summarise();
  if (flags.json) {
    std::printf("{\"topic\":\"%s\",\"samples\":%llu,\"p50_ms\":%.4f,\"p99_ms\":%.4f,\"max_ms\":%.4f,\"negative\":%llu}\n",
                pattern.c_str(), static_cast<unsigned long long>(s.samples), s.p50_ms, s.p99_ms,
                s.max_ms, static_cast<unsigned long long>(s.negative));
    return 0;
  }
  std::printf("%s: capture -> mocap-bus over %llu messages: p50 %s ms  p99 %s ms  max %s ms\n",
              pattern.c_str(), static_cast<unsigned long long>(s.samples), Ms(s.p50_ms).c_str(),
              Ms(s.p99_ms).c_str(), Ms(s.max_ms).c_str());
  for (const auto& [stage, h] : stages) {
    const auto st = h->Summarise();
    std::printf("  capture -> %s publish: p50 %s ms  p99 %s ms  max %s ms\n", stage.c_str(),
                Ms(st.p50_ms).c_str(), Ms(st.p99_ms).c_str(), Ms(st.max_ms).c_str());
  }
  if (s.negative > 0)
    std::printf("  (%llu samples were negative: the publisher's clock is ahead of this host's)\n",
                static_cast<unsigned long long>(s.negative));
  if (without_capture_time > 0)
    std::printf("  (%llu messages had no capture time)\n",
                static_cast<unsigned long long>(without_capture_time));
  return 0;
}

int Control(const std::string& target, const std::string& command, const std::string& argument,
            int timeout_ms) {
  std::string endpoint = target;
  if (target.find_first_of(":/") == std::string::npos) {
    auto entry = DefaultEndpoint(target);
    if (!entry.ok()) {
      std::cerr << "mocap-bus: " << entry.status().message() << "\n";
      return 2;
    }
    endpoint = entry->control;
  }
  auto parsed = ParseControlCommand(command);
  if (!parsed.ok()) {
    std::cerr << "mocap-bus: " << parsed.status().message() << "\n";
    return 2;
  }
  mocap::v1::ControlRequest request;
  request.set_command(parsed.value());
  request.set_argument(argument);
  auto reply = SendControl(endpoint, request, std::chrono::milliseconds(timeout_ms));
  if (!reply.ok()) {
    std::cerr << "mocap-bus: " << reply.status().message() << "\n";
    return reply.status().code() == mocap::StatusCode::kInvalidArgument ? 2 : 1;
  }
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(reply.value(), &json, options);
  std::cout << json << "\n";
  if (!reply->ok()) {
    std::cerr << "mocap-bus: " << command << " refused: " << reply->error() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  SetLogServiceName("mocap-bus");
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  CLI::App app("mocap-bus: inspect the motion-capture bus (topics, messages, rates, latency)");
  app.require_subcommand(1);

  CommonFlags list_flags, echo_flags, hz_flags, latency_flags;
  std::string echo_topic, hz_topic, latency_topic;
  bool pretty = false, with_topic = false;
  CLI::App* list = app.add_subcommand("list", "topics seen on the endpoints, with types and rates");
  AddCommon(list, &list_flags, 2);
  CLI::App* echo = app.add_subcommand("echo", "print messages of TOPIC as JSON, one per line");
  echo->add_option("topic", echo_topic, "topic or pattern, e.g. markers or 'cam.*.blobs'")->required();
  AddCommon(echo, &echo_flags, 0);
  echo->add_option("--count,-n", echo_flags.count, "stop after N messages");
  echo->add_flag("--pretty", pretty, "indented JSON");
  echo->add_flag("--with-topic", with_topic, "wrap each message as {\"topic\":..., \"message\":...}");
  CLI::App* hz = app.add_subcommand("hz", "arrival rate of TOPIC");
  hz->add_option("topic", hz_topic, "topic or pattern")->required();
  AddCommon(hz, &hz_flags, 0);
  hz->add_option("--count,-n", hz_flags.count, "stop after N messages");
  hz->add_flag("--json", hz_flags.json, "final summary as one JSON line");
  CLI::App* latency = app.add_subcommand("latency", "header capture time to arrival of TOPIC");
  latency->add_option("topic", latency_topic, "topic or pattern")->required();
  AddCommon(latency, &latency_flags, 0);
  latency->add_option("--count,-n", latency_flags.count, "stop after N messages");
  latency->add_flag("--json", latency_flags.json, "final summary as one JSON line");
  std::string target, command, argument;
  int timeout_ms = 2000;
  CLI::App* control = app.add_subcommand("control", "send a command to a service's control socket");
  control->add_option("service", target, "service name (default table) or control endpoint")->required();
  control->add_option("command", command, "status, reload, reset, shutdown, start, stop")->required();
  control->add_option("argument", argument, "optional argument (e.g. a file for reload)");
  control->add_option("--timeout-ms", timeout_ms, "how long to wait for the reply")->capture_default_str();

  CLI11_PARSE(app, argc, argv);
  if (*list) return List(list_flags);
  if (*echo) return Echo(echo_topic, echo_flags, pretty, with_topic);
  if (*hz) return Hz(hz_topic, hz_flags);
  if (*latency) return Latency(latency_topic, latency_flags);
  if (*control) return Control(target, command, argument, timeout_ms);
  return 2;
}
