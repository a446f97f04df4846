#include "services/runtime/service.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>
#include <zmq.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <cstring>
#include <deque>
#include <iostream>

#include "mocap/v1/control.pb.h"
#include "services/runtime/clock.h"
#include "services/runtime/context.h"
#include "services/runtime/endpoint.h"
#include "services/runtime/log.h"

namespace mocap::runtime {

namespace {

// Signals reach the loop through a pipe that stays readable once written: every Service in the
// process wakes from its poll at once and sees the stop.
int g_signal_pipe[2] = {-1, -1};
std::atomic<int> g_signal{0};

void OnSignal(int signal) {
  g_signal = signal;
  const char byte = 1;
  ssize_t ignored = ::write(g_signal_pipe[1], &byte, 1);
  (void)ignored;
}

void InstallSignalHandlers() {
  if (g_signal_pipe[0] < 0) {
    if (::pipe(g_signal_pipe) != 0) return;
    ::fcntl(g_signal_pipe[1], F_SETFL, O_NONBLOCK);
    ::fcntl(g_signal_pipe[0], F_SETFL, O_NONBLOCK);
  }
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  // A second SIGINT while the first is being handled kills the process the default way.
  action.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// Finds `--config FILE` or `--config=FILE` before the real parse, so the file can set the
// defaults that flags then override.
std::string FindConfigFlag(int argc, const char* const* argv, bool* wants_help) {
  std::string file;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "-h" || arg == "--help") *wants_help = true;
    if (arg == "--config" && i + 1 < argc) file = argv[i + 1];
    if (arg.starts_with("--config=")) file = std::string(arg.substr(9));
  }
  return file;
}

std::string HostName() {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  return host;
}

const char* SignalName(int signal) {
  return signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "signal";
}

struct Timer {
  int64_t period_ns;
  int64_t next_ns;
  std::function<void()> task;
};

struct StageLatencies {
  std::string stage;
  LatencyHistogram histogram;
};

}  // namespace

void ToProto(const TopicReport& report, mocap::v1::TopicStats* stats) {
  stats->set_topic(report.topic);
  stats->set_messages(report.messages);
  stats->set_rate_hz(report.rate_hz);
  stats->set_bytes(report.bytes);
  stats->set_drops(report.drops);
  stats->set_malformed(report.malformed);
}

struct Service::Impl {
  Options options;
  CLI::App app;
  ConfigSchema schema;

  // Settings (defaults, then config file, then flags).
  std::string name;
  std::string config_file;
  std::string control;
  std::vector<std::string> bus_pub;
  std::vector<std::string> bus_sub;
  double status_interval_s;
  std::string log_level = "info";

  std::unique_ptr<PublishSocket> publisher;
  std::unique_ptr<Subscriber> subscriber;
  // The control socket lives in its own context (unless it is inproc, which must share the
  // process context with its clients): terminating that context when the service is destroyed
  // waits for the last reply, e.g. to a shutdown command, to leave before the process exits.
  std::unique_ptr<zmq::context_t> control_context;
  std::unique_ptr<zmq::socket_t> control_socket;
  std::string control_bound;
  Publisher<mocap::v1::ServiceStatus> status_topic;
  int wake_fd = -1;

  std::function<Status(const std::string&)> on_reload;
  std::function<Status()> on_reset, on_start, on_stop;
  std::function<void(mocap::v1::ServiceStatus*)> on_status;
  std::vector<Timer> timers;
  std::deque<StageLatencies> latencies;

  std::atomic<bool> stop{false};
  int signal_seen = 0;
  bool producing = true;
  mocap::v1::ServiceState state = mocap::v1::SERVICE_STATE_STARTING;
  std::string message;
  int64_t start_ns = MonotonicNs();
  int64_t next_status_ns = 0;
  std::string host = HostName();
  mocap::v1::ServiceStatus status_message;  // reused for every heartbeat

  explicit Impl(Options o)
      : options(std::move(o)), app(options.description), name(options.name),
        status_interval_s(options.status_interval_s) {
    if (!options.default_bus_pub.empty()) {
      bus_pub = {options.default_bus_pub};
    } else if (Result<ServiceEndpoints> e = DefaultEndpoint(options.name); e.ok()) {
      bus_pub = {e->data};
    } else {
      bus_pub = {"tcp://127.0.0.1:*"};
    }
    bus_sub = options.default_bus_sub;
    app.name(options.name);
    app.add_option("--name", name, "instance name; the heartbeat topic is status.<name>");
    app.add_option("--config", config_file, "YAML or JSON config file (keys: see --help)");
    app.add_option("--control", control,
                   "control socket endpoint (default: data port + 50; 'none' disables it)");
    app.add_option("--bus-pub", bus_pub, "endpoints the publisher binds")->delimiter(',');
    app.add_option("--bus-sub", bus_sub, "endpoints the subscriber connects to")->delimiter(',');
    app.add_option("--status-interval", status_interval_s, "heartbeat period, seconds");
    app.add_option("--log-level", log_level, "debug, info, warning, error, off");
    schema.Bind("name", &name, "instance name");
    schema.Bind("control", &control, "control socket endpoint");
    schema.Bind("bus.pub", &bus_pub, "endpoints the publisher binds");
    schema.Bind("bus.sub", &bus_sub, "endpoints the subscriber connects to");
    schema.Bind("status_interval_s", &status_interval_s, "heartbeat period, seconds");
    schema.Bind("log_level", &log_level, "debug, info, warning, error, off");
  }

  ~Impl() {
    if (wake_fd >= 0) ::close(wake_fd);
  }

  Status Validate() {
    if (name.empty()) return InvalidArgument("--name: empty service name");
    if (!(status_interval_s > 0) || !std::isfinite(status_interval_s))
      return InvalidArgument("--status-interval " + std::to_string(status_interval_s) +
                             ": must be a positive number of seconds");
    Result<LogLevel> level = ParseLogLevel(log_level);
    if (!level.ok()) return level.status().WithContext("--log-level");
    SetLogLevel(level.value());
    if (bus_pub.empty()) return InvalidArgument("--bus-pub: no endpoint to publish on");
    for (const std::string& e : bus_pub)
      if (Status s = ValidateEndpoint(e, EndpointUse::kBind); !s.ok()) return s.WithContext("--bus-pub");
    for (const std::string& e : bus_sub)
      if (Status s = ValidateEndpoint(e, EndpointUse::kConnect); !s.ok()) return s.WithContext("--bus-sub");
    if (!control.empty() && control != "none")
      if (Status s = ValidateEndpoint(control, EndpointUse::kBind); !s.ok()) return s.WithContext("--control");
    return Status::Ok();
  }

  Status OpenSockets() {
    PublishSocket::Options pub;
    pub.endpoints = bus_pub;
    pub.send_hwm = options.send_hwm;
    pub.source_id = name;
    pub.stage = options.stage.empty() ? name : options.stage;
    Result<std::unique_ptr<PublishSocket>> bound = PublishSocket::Bind(pub);
    if (!bound.ok()) return bound.status();
    publisher = std::move(bound.value());
    status_topic = publisher->Advertise<mocap::v1::ServiceStatus>("status." + name);

    if (control != "none") {
      if (control.empty()) {
        Result<std::string> derived = ControlEndpointFor(publisher->endpoints().front());
        if (!derived.ok()) return derived.status();
        control = derived.value();
      }
      zmq::context_t* context = &ProcessContext();
      if (!control.starts_with("inproc://")) {
        control_context = std::make_unique<zmq::context_t>(1);
        context = control_context.get();
      }
      control_socket = std::make_unique<zmq::socket_t>(*context, zmq::socket_type::rep);
      const int linger = 500;  // ms a last reply may take to leave at exit
      zmq_setsockopt(control_socket->handle(), ZMQ_LINGER, &linger, sizeof linger);
      if (zmq_bind(control_socket->handle(), control.c_str()) != 0)
        return Unavailable("cannot bind control endpoint " + control + ": " +
                           zmq_strerror(zmq_errno()));
      char last[256] = {};
      size_t size = sizeof last;
      zmq_getsockopt(control_socket->handle(), ZMQ_LAST_ENDPOINT, last, &size);
      control_bound = last;
    }

    Subscriber::Options sub;
    sub.endpoints = bus_sub;
    sub.receive_hwm = options.receive_hwm;
    sub.name = name;
    Result<std::unique_ptr<Subscriber>> connected = Subscriber::Connect(sub);
    if (!connected.ok()) return connected.status();
    subscriber = std::move(connected.value());
    wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    return Status::Ok();
  }

  void FillStatus(mocap::v1::ServiceStatus* s, bool new_interval) {
    s->Clear();
    mocap::v1::Header* h = s->mutable_header();
    h->set_frame_number(-1);
    h->set_capture_time_ns(WallTimeNs());
    s->set_service(name);
    s->set_host(host);
    s->set_pid(static_cast<uint32_t>(::getpid()));
    s->set_state(state);
    s->set_uptime_ns(MonotonicNs() - start_ns);
    for (const TopicReport& r : publisher->Report(new_interval)) ToProto(r, s->add_published());
    for (const TopicReport& r : subscriber->Report(new_interval)) {
      ToProto(r, s->add_subscribed());
      if (r.latency.samples == 0) continue;
      mocap::v1::StageLatency* l = s->add_latencies();
      l->set_stage("capture->" + name + " (" + r.topic + ")");
      l->set_p50_ms(r.latency.p50_ms);
      l->set_p99_ms(r.latency.p99_ms);
      l->set_max_ms(r.latency.max_ms);
      l->set_samples(r.latency.samples);
    }
    for (StageLatencies& stage : latencies) {
      const LatencyHistogram::Summary summary = stage.histogram.Summarise();
      if (new_interval) stage.histogram.Reset();
      if (summary.samples == 0) continue;
      mocap::v1::StageLatency* l = s->add_latencies();
      l->set_stage(stage.stage);
      l->set_p50_ms(summary.p50_ms);
      l->set_p99_ms(summary.p99_ms);
      l->set_max_ms(summary.max_ms);
      l->set_samples(summary.samples);
    }
    s->set_control_endpoint(control_bound);
    s->set_message(message);
    if (on_status) on_status(s);
  }

  void PublishStatus() {
    FillStatus(&status_message, /*new_interval=*/true);
    status_topic.Publish(status_message);
  }

  Status RunHandler(const std::function<Status()>& handler, const char* what) {
    if (!handler) return FailedPrecondition(std::string(what) + " is not supported by " + name);
    return handler();
  }

  void HandleControl() {
    void* s = control_socket->handle();
    zmq::message_t frame;
    if (!control_socket->recv(frame, zmq::recv_flags::dontwait)) return;
    bool extra_frames = false;
    while (frame.more()) {
      extra_frames = true;
      (void)control_socket->recv(frame, zmq::recv_flags::none);
    }
    mocap::v1::ControlRequest request;
    mocap::v1::ControlReply reply;
    Status result;
    if (extra_frames || !request.ParseFromArray(frame.data(), static_cast<int>(frame.size()))) {
      result = InvalidArgument("control request of " + std::to_string(frame.size()) +
                               " bytes does not parse as mocap.v1.ControlRequest");
      MOCAP_LOG(kWarning) << result.message();
    } else {
      result = Execute(request);
    }
    reply.set_ok(result.ok());
    reply.set_error(result.message());
    FillStatus(reply.mutable_status(), /*new_interval=*/false);
    const std::string bytes = reply.SerializeAsString();
    zmq_send(s, bytes.data(), bytes.size(), 0);
  }

  Status Execute(const mocap::v1::ControlRequest& request) {
    using R = mocap::v1::ControlRequest;
    switch (request.command()) {
      case R::COMMAND_STATUS: return Status::Ok();
      case R::COMMAND_RELOAD:
        if (!on_reload) return FailedPrecondition("reload is not supported by " + name);
        MOCAP_LOG(kInfo) << "reload requested" << (request.argument().empty() ? "" : ": ")
                         << request.argument();
        return on_reload(request.argument());
      case R::COMMAND_RESET:
        MOCAP_LOG(kInfo) << "reset requested";
        return RunHandler(on_reset, "reset");
      case R::COMMAND_SHUTDOWN:
        MOCAP_LOG(kInfo) << "shutdown requested over the control socket";
        stop = true;
        return Status::Ok();
      case R::COMMAND_START: {
        const Status s = on_start ? on_start() : Status::Ok();
        if (s.ok()) {
          producing = true;
          state = mocap::v1::SERVICE_STATE_RUNNING;
        }
        return s;
      }
      case R::COMMAND_STOP: {
        const Status s = on_stop ? on_stop() : Status::Ok();
        if (s.ok()) {
          producing = false;
          state = mocap::v1::SERVICE_STATE_IDLE;
        }
        return s;
      }
      default:
        return InvalidArgument("unknown control command " + std::to_string(request.command()));
    }
  }
};

Service::Service(Options options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Service::Service(std::string name, std::string description)
    : Service([&] {
        Options options;
        options.name = std::move(name);
        options.description = std::move(description);
        return options;
      }()) {}
Service::~Service() = default;

CLI::App& Service::cli() { return impl_->app; }
ConfigSchema& Service::config() { return impl_->schema; }

std::optional<int> Service::Init(int argc, const char* const* argv) {
  Impl& m = *impl_;
  SetLogServiceName(m.name);
  bool wants_help = false;
  const std::string config_file = FindConfigFlag(argc, argv, &wants_help);
  if (!config_file.empty() && !wants_help) {
    if (Status s = m.schema.LoadFile(config_file); !s.ok()) {
      std::cerr << m.name << ": config error: " << s.message() << "\n";
      return 2;
    }
  }
  try {
    m.app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {
      std::cout << m.app.help();
      if (!m.schema.keys().empty()) {
        std::cout << "Config file keys:\n";
        for (const std::string& line : m.schema.Describe()) std::cout << "  " << line << "\n";
      }
      return 0;
    }
    std::cerr << m.name << ": " << e.what() << "\n" << "Run with --help for more information.\n";
    return 2;
  }
  SetLogServiceName(m.name);
  if (Status s = m.Validate(); !s.ok()) {
    std::cerr << m.name << ": " << s.message() << "\n";
    return 2;
  }
  if (Status s = m.OpenSockets(); !s.ok()) {
    MOCAP_LOG(kError) << s.message();
    return 1;
  }
  if (m.options.handle_signals) {
    InstallSignalHandlers();
    m.signal_seen = g_signal.load();
  }
  std::string pubs, subs;
  for (const std::string& e : m.publisher->endpoints()) pubs += (pubs.empty() ? "" : ",") + e;
  for (const std::string& e : m.bus_sub) subs += (subs.empty() ? "" : ",") + e;
  MOCAP_LOG(kInfo) << "bus publisher bound to " << pubs;
  MOCAP_LOG(kInfo) << "control socket bound to " << (m.control_bound.empty() ? "none" : m.control_bound);
  if (!subs.empty()) MOCAP_LOG(kInfo) << "subscriber connected to " << subs;
  m.next_status_ns = MonotonicNs();
  return std::nullopt;
}

const std::string& Service::name() const { return impl_->name; }
PublishSocket& Service::bus() { return *impl_->publisher; }
Subscriber& Service::subscriber() { return *impl_->subscriber; }
const std::vector<std::string>& Service::bus_endpoints() const { return impl_->publisher->endpoints(); }
const std::string& Service::control_endpoint() const { return impl_->control_bound; }

void Service::OnReload(std::function<Status(const std::string&)> h) { impl_->on_reload = std::move(h); }
void Service::OnReset(std::function<Status()> h) { impl_->on_reset = std::move(h); }
void Service::OnStart(std::function<Status()> h) { impl_->on_start = std::move(h); }
void Service::OnStop(std::function<Status()> h) { impl_->on_stop = std::move(h); }
void Service::OnStatus(std::function<void(mocap::v1::ServiceStatus*)> h) { impl_->on_status = std::move(h); }

void Service::Every(std::chrono::nanoseconds period, std::function<void()> task) {
  const int64_t p = std::max<int64_t>(1, period.count());
  impl_->timers.push_back({p, MonotonicNs() + p, std::move(task)});
}

bool Service::producing() const { return impl_->producing; }
void Service::SetMessage(std::string message) { impl_->message = std::move(message); }

void Service::RecordLatency(std::string_view stage, int64_t latency_ns) {
  for (StageLatencies& s : impl_->latencies) {
    if (s.stage == stage) {
      s.histogram.Add(latency_ns);
      return;
    }
  }
  impl_->latencies.push_back({std::string(stage), {}});
  impl_->latencies.back().histogram.Add(latency_ns);
}

void Service::RequestStop() {
  impl_->stop = true;
  if (impl_->wake_fd >= 0) {
    const uint64_t one = 1;
    ssize_t ignored = ::write(impl_->wake_fd, &one, sizeof one);
    (void)ignored;
  }
}

bool Service::stop_requested() const { return impl_->stop; }

bool Service::Poll(std::chrono::nanoseconds max_wait) {
  Impl& m = *impl_;
  if (m.publisher == nullptr) return false;  // Init was not called or failed
  if (m.options.handle_signals && g_signal.load() != m.signal_seen) {
    if (!m.stop) MOCAP_LOG(kInfo) << SignalName(g_signal.load()) << " received, stopping";
    m.stop = true;
  }
  if (m.stop) return false;
  const int64_t now = MonotonicNs();
  int64_t deadline = now + std::max<int64_t>(0, max_wait.count());
  deadline = std::min(deadline, m.next_status_ns);
  for (const Timer& t : m.timers) deadline = std::min(deadline, t.next_ns);

  zmq_pollitem_t items[5];
  int n = 0;
  items[n++] = {m.subscriber->native_handle(), 0, ZMQ_POLLIN, 0};
  items[n++] = {m.publisher->native_handle(), 0, ZMQ_POLLIN, 0};
  const int control_index = m.control_socket ? n : -1;
  if (m.control_socket) items[n++] = {m.control_socket->handle(), 0, ZMQ_POLLIN, 0};
  items[n++] = {nullptr, m.wake_fd, ZMQ_POLLIN, 0};
  if (m.options.handle_signals && g_signal_pipe[0] >= 0)
    items[n++] = {nullptr, g_signal_pipe[0], ZMQ_POLLIN, 0};
  // zmq_poll counts in milliseconds: poll for the whole milliseconds, then sleep the remainder
  // when nothing came, so timers keep sub-millisecond precision.
  const int64_t wait_ns = std::max<int64_t>(0, deadline - now);
  const int fired = zmq_poll(items, n, static_cast<long>(wait_ns / 1'000'000));
  if (fired == 0 && deadline > MonotonicNs()) {
    const int64_t rest = deadline - MonotonicNs();
    if (rest > 0 && rest < 2'000'000) {
      timespec t{0, static_cast<long>(rest)};
      ::nanosleep(&t, nullptr);
    }
  }
  if (m.options.handle_signals && g_signal.load() != m.signal_seen) {
    if (!m.stop) MOCAP_LOG(kInfo) << SignalName(g_signal.load()) << " received, stopping";
    m.stop = true;
  }
  if (m.wake_fd >= 0) {
    uint64_t drained = 0;
    ssize_t ignored = ::read(m.wake_fd, &drained, sizeof drained);
    (void)ignored;
  }
  if (m.stop) return false;
  if (control_index >= 0 && (items[control_index].revents & ZMQ_POLLIN)) m.HandleControl();
  if (items[0].revents & ZMQ_POLLIN) m.subscriber->Poll(std::chrono::milliseconds(0));
  if (items[1].revents & ZMQ_POLLIN) (void)m.publisher->subscriptions_seen();

  const int64_t after = MonotonicNs();
  for (Timer& t : m.timers) {
    if (after < t.next_ns) continue;
    t.next_ns += t.period_ns;
    if (t.next_ns <= after) t.next_ns = after + t.period_ns;  // fell behind: do not burst
    t.task();
  }
  if (after >= m.next_status_ns) {
    m.PublishStatus();
    m.next_status_ns = after + static_cast<int64_t>(m.status_interval_s * 1e9);
  }
  return !m.stop;
}

Service::SubscriberWait Service::WaitForSubscribers(std::string_view topic, int count,
                                                    std::chrono::nanoseconds timeout) {
  Impl& m = *impl_;
  if (m.publisher == nullptr) return SubscriberWait::kStopped;
  const int64_t deadline = MonotonicNs() + std::max<int64_t>(0, timeout.count());
  for (;;) {
    if (m.publisher->subscriptions_to(topic) >= static_cast<uint64_t>(std::max(0, count)))
      return SubscriberWait::kSubscribed;
    const int64_t left = deadline - MonotonicNs();
    if (left <= 0) return SubscriberWait::kTimedOut;
    // A subscription wakes the poll at once (the publisher's socket is among its items).
    if (!Poll(std::chrono::nanoseconds(left))) return SubscriberWait::kStopped;
  }
}

int Service::Run() {
  Impl& m = *impl_;
  if (m.publisher == nullptr) {
    std::cerr << m.name << ": Run called before a successful Init\n";
    return 1;
  }
  if (m.state == mocap::v1::SERVICE_STATE_STARTING) m.state = mocap::v1::SERVICE_STATE_RUNNING;
  while (Poll(std::chrono::milliseconds(100))) {
  }
  m.state = mocap::v1::SERVICE_STATE_STOPPING;
  m.PublishStatus();
  MOCAP_LOG(kInfo) << "stopped after " << static_cast<double>(MonotonicNs() - m.start_ns) * 1e-9
                   << " s";
  return 0;
}

mocap::v1::ServiceStatus Service::CurrentStatus() {
  mocap::v1::ServiceStatus status;
  impl_->FillStatus(&status, /*new_interval=*/false);
  return status;
}

}  // namespace mocap::runtime
