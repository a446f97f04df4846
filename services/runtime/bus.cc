#include "services/runtime/bus.h"

#include <zmq.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <deque>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/wire_format_lite.h>

#include "services/runtime/context.h"
#include "services/runtime/endpoint.h"
#include "services/runtime/log.h"

namespace mocap::runtime {

namespace {

using WireFormatLite = google::protobuf::internal::WireFormatLite;

std::string ZmqError() { return zmq_strerror(zmq_errno()); }

double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

int64_t ToNs(std::chrono::milliseconds ms) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(ms).count();
}

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.size() >= prefix.size() && text.compare(0, prefix.size(), prefix) == 0;
}

}  // namespace

bool ParseHeader(std::string_view payload, mocap::v1::Header* header) {
  google::protobuf::io::CodedInputStream input(reinterpret_cast<const uint8_t*>(payload.data()),
                                               static_cast<int>(payload.size()));
  while (true) {
    const uint32_t tag = input.ReadTag();
    if (tag == 0) return false;  // end of payload (or a corrupt tag) without field 1
    if (WireFormatLite::GetTagFieldNumber(tag) == 1) {
      if (WireFormatLite::GetTagWireType(tag) != WireFormatLite::WIRETYPE_LENGTH_DELIMITED)
        return false;
      uint32_t length = 0;
      if (!input.ReadVarint32(&length)) return false;
      const int offset = input.CurrentPosition();
      if (static_cast<size_t>(offset) + length > payload.size()) return false;
      return header->ParseFromArray(payload.data() + offset, static_cast<int>(length));
    }
    if (!WireFormatLite::SkipField(&input, tag)) return false;
  }
}

// ---------------------------------------------------------------------------------------------
// PublishSocket

struct PublishSocket::Impl {
  struct TopicSlot {
    std::string topic;
    uint64_t sequence = 0;
    uint64_t messages = 0;
    uint64_t bytes = 0;
    uint64_t drops = 0;
    uint64_t interval_messages = 0;
  };
  Options options;
  zmq::socket_t socket;
  std::vector<std::string> bound;
  std::deque<TopicSlot> slots;  // deque: slot references stay valid as topics are added
  std::string buffer;           // serialisation buffer, grows to the largest message and stays
  uint64_t subscriptions = 0;
  // Every prefix subscribed so far, with the number of subscriptions to it.
  std::vector<std::pair<std::string, uint64_t>> prefixes;
  int64_t interval_start_ns = MonotonicNs();

  Impl(const Options& o) : options(o), socket(ProcessContext(), zmq::socket_type::xpub) {}

  bool SendFrames(TopicSlot& slot, const void* data, size_t size) {
    void* s = socket.handle();
    if (zmq_send(s, slot.topic.data(), slot.topic.size(), ZMQ_SNDMORE | ZMQ_DONTWAIT) < 0) {
      ++slot.drops;
      if (zmq_errno() != EAGAIN) MOCAP_LOG(kError) << "send on '" << slot.topic << "': " << ZmqError();
      return false;
    }
    // The high-water mark is checked per whole message, so the second frame cannot be refused
    // once the first went; should it be anyway, block rather than leave half a message.
    if (zmq_send(s, data, size, ZMQ_DONTWAIT) < 0 &&
        (zmq_errno() != EAGAIN || zmq_send(s, data, size, 0) < 0)) {
      ++slot.drops;
      MOCAP_LOG(kError) << "send on '" << slot.topic << "': " << ZmqError();
      return false;
    }
    ++slot.messages;
    ++slot.interval_messages;
    slot.bytes += size;
    return true;
  }

  void CountPrefix(std::string_view prefix) {
    for (auto& [known, count] : prefixes)
      if (known == prefix) {
        ++count;
        return;
      }
    prefixes.emplace_back(std::string(prefix), 1);
  }

  void DrainSubscriptions() {
    zmq_msg_t msg;
    zmq_msg_init(&msg);
    while (zmq_msg_recv(&msg, socket.handle(), ZMQ_DONTWAIT) >= 0) {
      const auto* data = static_cast<const uint8_t*>(zmq_msg_data(&msg));
      if (zmq_msg_size(&msg) > 0 && data[0] == 1) {
        ++subscriptions;
        CountPrefix(std::string_view(reinterpret_cast<const char*>(data) + 1, zmq_msg_size(&msg) - 1));
      }
    }
    zmq_msg_close(&msg);
  }
};

PublishSocket::PublishSocket(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PublishSocket::~PublishSocket() = default;

Result<std::unique_ptr<PublishSocket>> PublishSocket::Bind(const Options& options) {
  if (options.endpoints.empty()) return InvalidArgument("publisher: no endpoint to bind");
  for (const std::string& e : options.endpoints)
    if (Status s = ValidateEndpoint(e, EndpointUse::kBind); !s.ok()) return s;
  if (options.send_hwm < 0)
    return InvalidArgument("publisher: send_hwm " + std::to_string(options.send_hwm) + " < 0");
  auto impl = std::make_unique<Impl>(options);
  void* s = impl->socket.handle();
  const int hwm = options.send_hwm;
  const int nodrop = options.drop_policy == DropPolicy::kRefuseWhenAnyFull ? 1 : 0;
  const int linger = 0;
  zmq_setsockopt(s, ZMQ_SNDHWM, &hwm, sizeof hwm);
  zmq_setsockopt(s, ZMQ_XPUB_NODROP, &nodrop, sizeof nodrop);
  zmq_setsockopt(s, ZMQ_LINGER, &linger, sizeof linger);
  // Pass on every subscription, not only the first one to a prefix: a producer waiting for its
  // consumers (see subscriptions_to) must see the second subscriber of `markers` arrive too.
  const int verbose = 1;
  zmq_setsockopt(s, ZMQ_XPUB_VERBOSE, &verbose, sizeof verbose);
  for (const std::string& e : options.endpoints) {
    if (zmq_bind(s, e.c_str()) != 0)
      return Unavailable("cannot bind bus endpoint " + e + ": " + ZmqError());
    char last[256] = {};
    size_t size = sizeof last;
    zmq_getsockopt(s, ZMQ_LAST_ENDPOINT, last, &size);
    impl->bound.emplace_back(last);
  }
  return std::unique_ptr<PublishSocket>(new PublishSocket(std::move(impl)));
}

const std::vector<std::string>& PublishSocket::endpoints() const { return impl_->bound; }

int PublishSocket::Slot(std::string_view topic) {
  for (size_t i = 0; i < impl_->slots.size(); ++i)
    if (impl_->slots[i].topic == topic) return static_cast<int>(i);
  impl_->slots.push_back({});
  impl_->slots.back().topic = std::string(topic);
  return static_cast<int>(impl_->slots.size() - 1);
}

const std::string& PublishSocket::TopicOf(int slot) const { return impl_->slots[slot].topic; }

bool PublishSocket::SendMessage(int slot_index, mocap::v1::Header* header,
                                const google::protobuf::MessageLite& message) {
  Impl::TopicSlot& slot = impl_->slots[slot_index];
  // Every message takes a sequence number, sent or refused, so a subscriber's gap count tells it
  // exactly how many messages of this topic it did not get.
  header->set_sequence(slot.sequence++);
  if (header->source_id().empty() && !impl_->options.source_id.empty())
    header->set_source_id(impl_->options.source_id);
  if (!impl_->options.stage.empty()) {
    mocap::v1::StageTime* stage = nullptr;
    // Update rather than append when the message object is reused frame after frame.
    for (int i = header->stages_size() - 1; i >= 0 && stage == nullptr; --i)
      if (header->stages(i).stage() == impl_->options.stage) stage = header->mutable_stages(i);
    if (stage == nullptr) {
      stage = header->add_stages();
      stage->set_stage(impl_->options.stage);
    }
    stage->set_publish_time_ns(WallTimeNs());
  }
  const size_t size = message.ByteSizeLong();
  if (impl_->buffer.size() < size) impl_->buffer.resize(size);
  message.SerializeWithCachedSizesToArray(reinterpret_cast<uint8_t*>(impl_->buffer.data()));
  return impl_->SendFrames(slot, impl_->buffer.data(), size);
}

bool PublishSocket::SendRaw(std::string_view topic, std::string_view payload) {
  Impl::TopicSlot& slot = impl_->slots[Slot(topic)];
  return impl_->SendFrames(slot, payload.data(), payload.size());
}

bool PublishSocket::WaitForSubscriber(std::chrono::milliseconds timeout) {
  const int64_t deadline = MonotonicNs() + ToNs(timeout);
  impl_->DrainSubscriptions();
  while (impl_->subscriptions == 0) {
    const int64_t left_ms = (deadline - MonotonicNs()) / 1'000'000;
    if (left_ms <= 0) return false;
    zmq_pollitem_t item{impl_->socket.handle(), 0, ZMQ_POLLIN, 0};
    zmq_poll(&item, 1, static_cast<long>(left_ms));
    impl_->DrainSubscriptions();
  }
  return true;
}

uint64_t PublishSocket::subscriptions_seen() {
  impl_->DrainSubscriptions();
  return impl_->subscriptions;
}

uint64_t PublishSocket::subscriptions_to(std::string_view topic) {
  impl_->DrainSubscriptions();
  uint64_t count = 0;
  for (const auto& [prefix, n] : impl_->prefixes)
    if (StartsWith(topic, prefix)) count += n;
  return count;
}

std::vector<TopicReport> PublishSocket::Report(bool start_new_interval) {
  impl_->DrainSubscriptions();
  const int64_t now = MonotonicNs();
  const double interval = std::max(1e-9, Seconds(now - impl_->interval_start_ns));
  std::vector<TopicReport> reports;
  for (Impl::TopicSlot& slot : impl_->slots) {
    TopicReport r;
    r.topic = slot.topic;
    r.messages = slot.messages;
    r.bytes = slot.bytes;
    r.drops = slot.drops;
    r.rate_hz = static_cast<double>(slot.interval_messages) / interval;
    if (start_new_interval) slot.interval_messages = 0;
    reports.push_back(std::move(r));
  }
  if (start_new_interval) impl_->interval_start_ns = now;
  return reports;
}

void* PublishSocket::native_handle() { return impl_->socket.handle(); }

// ---------------------------------------------------------------------------------------------
// Subscriber

class Subscriber::RawRoute final : public Subscriber::Route {
 public:
  explicit RawRoute(RawHandler handler) : handler_(std::move(handler)) {}
  bool Parse(const void* data, size_t size) override {
    payload_ = std::string_view(static_cast<const char*>(data), size);
    return ParseHeader(payload_, &header_);
  }
  const mocap::v1::Header& header() const override { return header_; }
  void Deliver(const Delivery& delivery) override { handler_(payload_, header_, delivery); }

 private:
  RawHandler handler_;
  std::string_view payload_;
  mocap::v1::Header header_;
};

namespace {

// Sequence and counters of one (topic, source) pair: sequences are per publisher and topic.
struct StreamState {
  std::string topic;
  std::string source;
  bool seen = false;
  uint64_t next_sequence = 0;
  uint64_t messages = 0;
  uint64_t bytes = 0;
  uint64_t drops = 0;
  uint64_t malformed = 0;
  uint64_t interval_messages = 0;
  LatencyHistogram interval_latency;
};

}  // namespace

struct Subscriber::Impl {
  Options options;
  zmq::socket_t socket;
  zmq::socket_t monitor;
  std::vector<std::string> endpoints;
  std::vector<Connection> connections;
  std::vector<std::pair<std::string, std::unique_ptr<Route>>> routes;  // longest prefix first
  std::vector<std::string> subscribed;
  std::deque<StreamState> streams;
  zmq_msg_t topic_frame;
  zmq_msg_t payload_frame;
  uint64_t received = 0;
  uint64_t malformed = 0;
  uint64_t drops = 0;
  int64_t interval_start_ns = MonotonicNs();
  mocap::v1::Header scratch_header;  // for messages no route claims
  int receive_timeout_ms = -1;       // ZMQ_RCVTIMEO as last set

  explicit Impl(const Options& o)
      : options(o),
        socket(ProcessContext(), zmq::socket_type::sub),
        monitor(ProcessContext(), zmq::socket_type::pair) {
    zmq_msg_init(&topic_frame);
    zmq_msg_init(&payload_frame);
  }
  ~Impl() {
    zmq_msg_close(&topic_frame);
    zmq_msg_close(&payload_frame);
  }

  void Subscribe(std::string_view prefix) {
    if (std::find(subscribed.begin(), subscribed.end(), prefix) != subscribed.end()) return;
    subscribed.emplace_back(prefix);
    zmq_setsockopt(socket.handle(), ZMQ_SUBSCRIBE, prefix.data(), prefix.size());
  }

  StreamState& Stream(std::string_view topic, std::string_view source) {
    for (StreamState& s : streams)
      if (s.topic == topic && s.source == source) return s;
    streams.emplace_back();
    streams.back().topic = std::string(topic);
    streams.back().source = std::string(source);
    return streams.back();
  }

  // Takes one [topic, payload] message off the socket, waiting up to `timeout_ms` (0: only what
  // is there); false when none came. A message of another shape is consumed whole and
  // `*well_shaped` is false. Waiting in a blocking receive (with ZMQ_RCVTIMEO) rather than in
  // zmq_poll saves the poll's extra system calls on every message.
  bool ReceiveOne(bool* well_shaped, long timeout_ms = 0) {
    void* s = socket.handle();
    if (timeout_ms > 0) {
      const int t = static_cast<int>(std::min<long>(timeout_ms, 1 << 30));
      if (t != receive_timeout_ms) {
        zmq_setsockopt(s, ZMQ_RCVTIMEO, &t, sizeof t);
        receive_timeout_ms = t;
      }
    }
    if (zmq_msg_recv(&topic_frame, s, timeout_ms > 0 ? 0 : ZMQ_DONTWAIT) < 0) return false;
    *well_shaped = false;
    if (!zmq_msg_more(&topic_frame)) return true;
    zmq_msg_recv(&payload_frame, s, 0);
    if (!zmq_msg_more(&payload_frame)) {
      *well_shaped = true;
      return true;
    }
    zmq_msg_t extra;
    zmq_msg_init(&extra);
    do {
      zmq_msg_recv(&extra, s, 0);
    } while (zmq_msg_more(&extra));
    zmq_msg_close(&extra);
    return true;
  }

  std::string_view Topic() const {
    return {static_cast<const char*>(zmq_msg_data(const_cast<zmq_msg_t*>(&topic_frame))),
            zmq_msg_size(const_cast<zmq_msg_t*>(&topic_frame))};
  }

  void CountMalformed(std::string_view topic, const std::string& why) {
    ++malformed;
    StreamState& stream = Stream(topic, "");
    ++stream.malformed;
    const uint64_t every = std::max<uint64_t>(1, options.log_malformed_every);
    if ((stream.malformed - 1) % every == 0)
      MOCAP_LOG(kWarning) << options.name << ": malformed message on '" << topic << "': " << why
                          << " (" << stream.malformed << " so far on this topic; logging every "
                          << every << ")";
  }

  // Counts a well-formed message: sequence gap, bytes, latency. Returns the gap.
  uint64_t CountGood(std::string_view topic, const mocap::v1::Header& header, size_t bytes,
                     int64_t now_ns) {
    ++received;
    StreamState& stream = Stream(topic, header.source_id());
    uint64_t gap = 0;
    if (stream.seen && header.sequence() > stream.next_sequence) {
      gap = header.sequence() - stream.next_sequence;
    } else if (stream.seen && header.sequence() < stream.next_sequence) {
      MOCAP_LOG(kInfo) << options.name << ": '" << topic << "' from '" << header.source_id()
                       << "' restarted at sequence " << header.sequence();
    }
    stream.seen = true;
    stream.next_sequence = header.sequence() + 1;
    stream.drops += gap;
    drops += gap;
    ++stream.messages;
    ++stream.interval_messages;
    stream.bytes += bytes;
    if (header.capture_time_ns() > 0) stream.interval_latency.Add(now_ns - header.capture_time_ns());
    return gap;
  }

  Route* RouteFor(std::string_view topic) {
    for (auto& [prefix, route] : routes)
      if (StartsWith(topic, prefix)) return route.get();
    return nullptr;
  }

  // Parses the current message with `route` (or, without one, just its Header) and counts it.
  // True with `*delivery` filled when the message is well formed.
  bool Accept(bool well_shaped, Route* route, Delivery* delivery) {
    const std::string_view topic = Topic();
    if (!well_shaped) {
      CountMalformed(topic, "expected 2 frames [topic, payload]");
      return false;
    }
    const void* data = zmq_msg_data(&payload_frame);
    const size_t size = zmq_msg_size(&payload_frame);
    const bool ok = route != nullptr
                        ? route->Parse(data, size)
                        : ParseHeader({static_cast<const char*>(data), size}, &scratch_header);
    if (!ok) {
      CountMalformed(topic, "payload of " + std::to_string(size) +
                                " bytes does not parse as a bus message with a Header");
      return false;
    }
    const int64_t now = WallTimeNs();
    delivery->topic = topic;
    delivery->bytes = size;
    delivery->receive_time_ns = now;
    delivery->gap =
        CountGood(topic, route != nullptr ? route->header() : scratch_header, size, now);
    return true;
  }

  void DrainMonitor() {
    zmq_msg_t event, address;
    zmq_msg_init(&event);
    zmq_msg_init(&address);
    while (zmq_msg_recv(&event, monitor.handle(), ZMQ_DONTWAIT) >= 0) {
      if (!zmq_msg_more(&event)) continue;
      zmq_msg_recv(&address, monitor.handle(), 0);
      if (zmq_msg_size(&event) < 6) continue;
      uint16_t id = 0;
      std::memcpy(&id, zmq_msg_data(&event), sizeof id);
      const std::string_view where(static_cast<const char*>(zmq_msg_data(&address)),
                                   zmq_msg_size(&address));
      for (Connection& c : connections) {
        if (c.endpoint != where) continue;
        if (id == ZMQ_EVENT_CONNECTED) c.state = ConnectionState::kConnected;
        if (id == ZMQ_EVENT_DISCONNECTED) c.state = ConnectionState::kDisconnected;
        if (id == ZMQ_EVENT_CONNECT_RETRIED) {
          if (c.state != ConnectionState::kConnected) c.state = ConnectionState::kRetrying;
          ++c.failed_attempts;
        }
      }
    }
    zmq_msg_close(&event);
    zmq_msg_close(&address);
  }
};

Subscriber::Subscriber(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Subscriber::~Subscriber() {
  if (impl_) zmq_socket_monitor(impl_->socket.handle(), nullptr, 0);
}

Result<std::unique_ptr<Subscriber>> Subscriber::Connect(const Options& options) {
  for (const std::string& e : options.endpoints)
    if (Status s = ValidateEndpoint(e, EndpointUse::kConnect); !s.ok())
      return s.WithContext(options.name);
  if (options.receive_hwm < 0)
    return InvalidArgument(options.name + ": receive_hwm " + std::to_string(options.receive_hwm) +
                           " < 0");
  auto impl = std::make_unique<Impl>(options);
  void* s = impl->socket.handle();
  const int hwm = options.receive_hwm;
  const int linger = 0;
  zmq_setsockopt(s, ZMQ_RCVHWM, &hwm, sizeof hwm);
  zmq_setsockopt(s, ZMQ_LINGER, &linger, sizeof linger);
  // Pass on every subscription, not only the first one to a prefix: a producer waiting for its
  // consumers (see subscriptions_to) must see the second subscriber of `markers` arrive too.
  const int verbose = 1;
  zmq_setsockopt(s, ZMQ_XPUB_VERBOSE, &verbose, sizeof verbose);
  // The socket monitor is what tells an unreachable endpoint from a silent one: ZeroMQ connects
  // in the background and never fails a connect call for a missing peer.
  static std::atomic<uint64_t> counter{0};
  const std::string monitor = "inproc://mocap-subscriber-monitor-" + std::to_string(counter++);
  if (zmq_socket_monitor(s, monitor.c_str(),
                         ZMQ_EVENT_CONNECTED | ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_CONNECT_RETRIED) !=
      0)
    return Internal("socket monitor: " + ZmqError());
  impl->monitor.connect(monitor);
  std::unique_ptr<Subscriber> sub(new Subscriber(std::move(impl)));
  for (const std::string& e : options.endpoints)
    if (Status st = sub->AddEndpoint(e); !st.ok()) return st;
  return sub;
}

Status Subscriber::AddEndpoint(const std::string& endpoint) {
  if (Status s = ValidateEndpoint(endpoint, EndpointUse::kConnect); !s.ok())
    return s.WithContext(impl_->options.name);
  if (zmq_connect(impl_->socket.handle(), endpoint.c_str()) != 0)
    return Unavailable(impl_->options.name + ": cannot connect to " + endpoint + ": " + ZmqError());
  impl_->endpoints.push_back(endpoint);
  Connection c;
  c.endpoint = endpoint;
  // inproc has no connection events: it either connects at once or waits for a bind silently.
  if (endpoint.starts_with("inproc://")) c.state = ConnectionState::kConnected;
  impl_->connections.push_back(std::move(c));
  return Status::Ok();
}

const std::vector<std::string>& Subscriber::endpoints() const { return impl_->endpoints; }

void Subscriber::AddRoute(std::string prefix, std::unique_ptr<Route> route) {
  impl_->Subscribe(prefix);
  auto& routes = impl_->routes;
  for (auto& entry : routes) {
    if (entry.first == prefix) {
      entry.second = std::move(route);
      return;
    }
  }
  routes.emplace_back(std::move(prefix), std::move(route));
  std::stable_sort(routes.begin(), routes.end(), [](const auto& a, const auto& b) {
    return a.first.size() > b.first.size();
  });
}

void Subscriber::OnRaw(std::string prefix, RawHandler handler) {
  AddRoute(std::move(prefix), std::make_unique<RawRoute>(std::move(handler)));
}

int Subscriber::Poll(std::chrono::milliseconds timeout) {
  impl_->DrainMonitor();
  // A bounded batch, so a flood on the bus cannot starve the caller's other duties.
  constexpr int kMaxBatch = 1000;
  int handled = 0;
  bool well_shaped = false;
  long wait_ms = static_cast<long>(timeout.count());
  while (handled < kMaxBatch && impl_->ReceiveOne(&well_shaped, wait_ms)) {
    wait_ms = 0;  // only the first message is waited for
    ++handled;
    Route* route = impl_->RouteFor(impl_->Topic());
    Delivery delivery;
    if (impl_->Accept(well_shaped, route, &delivery) && route != nullptr) route->Deliver(delivery);
  }
  return handled;
}

Status Subscriber::ReceiveInto(std::string_view prefix, Route& target,
                               std::chrono::milliseconds timeout, Delivery* delivery) {
  impl_->Subscribe(prefix);
  const int64_t deadline = MonotonicNs() + ToNs(timeout);
  bool well_shaped = false;
  long wait_ms = static_cast<long>(timeout.count());
  while (true) {
    while (impl_->ReceiveOne(&well_shaped, wait_ms)) {
      wait_ms = 0;
      const std::string_view topic = impl_->Topic();
      const bool wanted = StartsWith(topic, prefix);
      Route* route = wanted ? &target : impl_->RouteFor(topic);
      Delivery d;
      if (!impl_->Accept(well_shaped, route, &d)) continue;
      if (wanted) {
        if (delivery != nullptr) *delivery = d;
        return Status::Ok();
      }
      if (route != nullptr) route->Deliver(d);
    }
    const int64_t left_ms = (deadline - MonotonicNs() + 999'999) / 1'000'000;
    if (left_ms <= 0) break;
    wait_ms = static_cast<long>(left_ms);
  }
  return Unavailable("no message on '" + std::string(prefix) + "' within " +
                     std::to_string(timeout.count()) + " ms from " + DescribeConnections());
}

std::vector<TopicReport> Subscriber::Report(bool start_new_interval) {
  const int64_t now = MonotonicNs();
  const double interval = std::max(1e-9, Seconds(now - impl_->interval_start_ns));
  std::vector<TopicReport> reports;
  for (StreamState& s : impl_->streams) {
    auto it = std::find_if(reports.begin(), reports.end(),
                           [&](const TopicReport& r) { return r.topic == s.topic; });
    if (it == reports.end()) {
      reports.emplace_back();
      it = reports.end() - 1;
      it->topic = s.topic;
    }
    it->messages += s.messages;
    it->bytes += s.bytes;
    it->drops += s.drops;
    it->malformed += s.malformed;
    it->rate_hz += static_cast<double>(s.interval_messages) / interval;
  }
  // Sources of one topic share a latency summary: merge their histograms.
  for (TopicReport& r : reports) {
    LatencyHistogram merged;
    for (const StreamState& s : impl_->streams)
      if (s.topic == r.topic) merged.Merge(s.interval_latency);
    r.latency = merged.Summarise();
  }
  if (start_new_interval) {
    for (StreamState& s : impl_->streams) {
      s.interval_messages = 0;
      s.interval_latency.Reset();
    }
    impl_->interval_start_ns = now;
  }
  return reports;
}

uint64_t Subscriber::received() const { return impl_->received; }
uint64_t Subscriber::malformed() const { return impl_->malformed; }
uint64_t Subscriber::drops() const { return impl_->drops; }

std::vector<Subscriber::Connection> Subscriber::Connections() {
  impl_->DrainMonitor();
  return impl_->connections;
}

std::string Subscriber::DescribeConnections() {
  const std::vector<Connection> connections = Connections();
  if (connections.empty()) return "no endpoints";
  std::string text;
  for (const Connection& c : connections) {
    if (!text.empty()) text += ", ";
    text += c.endpoint;
    switch (c.state) {
      case ConnectionState::kConnected: text += " (connected)"; break;
      case ConnectionState::kConnecting: text += " (not connected yet)"; break;
      case ConnectionState::kDisconnected: text += " (disconnected)"; break;
      case ConnectionState::kRetrying:
        text += " (not connected: " + std::to_string(c.failed_attempts) +
                " attempts failed, nothing listening there?)";
        break;
    }
  }
  return text;
}

void* Subscriber::native_handle() { return impl_->socket.handle(); }

}  // namespace mocap::runtime
