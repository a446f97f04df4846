// The data bus: typed publish/subscribe of protobuf messages over ZeroMQ.
//
// A message on the bus is exactly two frames, [topic, payload]; the payload is a protobuf message
// whose field 1 is a mocap.v1.Header. A PublishSocket binds one or more endpoints (tcp, ipc or
// inproc) and carries any number of topics; Publisher<T> is one typed topic on it that stamps
// every message's header (per-topic sequence, a StageTime for this stage, the source id). A
// Subscriber connects to a list of endpoints, subscribes by topic prefix and dispatches each
// message to the handler of the longest matching prefix, or hands the next match to Receive<T>.
//
//   PublishSocket::Options out;
//   out.endpoints = {"tcp://127.0.0.1:6200"};
//   out.stage = "tracker";
//   Result<std::unique_ptr<PublishSocket>> socket = PublishSocket::Bind(out);
//   Publisher<mocap::v1::SkeletonPose> pose =
//       socket.value()->Advertise<mocap::v1::SkeletonPose>("pose.alice");
//   pose.Publish(message);                      // never blocks
//
//   Subscriber::Options in;
//   in.endpoints = {"tcp://127.0.0.1:6100"};
//   Result<std::unique_ptr<Subscriber>> sub = Subscriber::Connect(in);
//   sub.value()->On<mocap::v1::MarkerFrame>(
//       "markers", [](const mocap::v1::MarkerFrame& frame, const Delivery& d) { ... });
//   while (running) sub.value()->Poll(std::chrono::milliseconds(100));
//
// (Services get both from Service, see service.h.)
//
// Slow consumers never block producers. Publishers send without waiting; what happens at a
// subscriber's high-water mark is the publisher's DropPolicy:
//  - kDropSlowSubscriber (default, ZeroMQ's PUB semantics): the message is dropped for the full
//    subscriber only; the others still get it. The publisher cannot see this drop, so it is
//    counted where it is observable: the subscriber sees a gap in the topic's header.sequence and
//    counts the missing messages as drops.
//  - kRefuseWhenAnyFull (ZMQ_XPUB_NODROP): the send is refused for every subscriber when any one
//    is full; Publish returns false and the publisher counts a drop. For links where a message
//    must go to all or none (e.g. a recorder that must not see a different stream from a viewer).
//
// Sockets are not thread-safe: use a PublishSocket or a Subscriber from one thread at a time.
// The per-message path allocates nothing in the steady state beyond what ZeroMQ itself does: the
// serialisation buffer and the received frames are reused, and typed handlers parse into a
// message object kept per route.
//
// Bad input never throws or crashes: a payload that does not parse, lacks a Header, or arrives
// with the wrong number of frames is counted as malformed on its topic and logged (the first one
// of a topic, then every Nth), and the subscriber carries on.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/message_lite.h>

#include "mocap/v1/header.pb.h"
#include "services/base/status.h"
#include "services/runtime/clock.h"

namespace mocap::runtime {

// The counters of one topic at one end of the bus.
struct TopicReport {
  std::string topic;
  // Messages since the socket was made (for a subscriber: well-formed ones).
  uint64_t messages = 0;
  // Payload bytes since the socket was made.
  uint64_t bytes = 0;
  // Publisher: sends refused at the high-water mark. Subscriber: sequence gaps.
  uint64_t drops = 0;
  // Subscriber only: messages that did not parse.
  uint64_t malformed = 0;
  // Messages per second over the last reporting interval.
  double rate_hz = 0;
  // Subscriber only: Header.capture_time_ns to arrival, over the last reporting interval.
  LatencyHistogram::Summary latency;
};

enum class DropPolicy {
  kDropSlowSubscriber,
  kRefuseWhenAnyFull,
};

class PublishSocket;

// One typed topic of a PublishSocket; cheap to copy; valid while its socket lives.
template <typename T>
class Publisher {
 public:
  Publisher() = default;
  // Stamps message.header (sequence, this stage's StageTime, source id when empty) and sends
  // [topic, payload] without blocking. False when the message was refused at the high-water
  // mark (kRefuseWhenAnyFull) and counted as a drop.
  bool Publish(T& message);
  bool valid() const { return socket_ != nullptr; }
  const std::string& topic() const;

 private:
  friend class PublishSocket;
  Publisher(PublishSocket* socket, int slot) : socket_(socket), slot_(slot) {}
  PublishSocket* socket_ = nullptr;
  int slot_ = -1;
};

class PublishSocket {
 public:
  struct Options {
    // Endpoints to bind. `tcp://127.0.0.1:*` takes an ephemeral port; endpoints() tells which.
    std::vector<std::string> endpoints = {"tcp://127.0.0.1:*"};
    // Messages queued per subscriber before the drop policy applies (ZMQ_SNDHWM).
    int send_hwm = 1000;
    // What happens when a subscriber's queue is full (see the header comment).
    DropPolicy drop_policy = DropPolicy::kDropSlowSubscriber;
    // Written to header.source_id when a published message has none.
    std::string source_id;
    // Name of the StageTime appended to (or updated in) header.stages; empty: no stage time.
    std::string stage;
  };

  // Binds every endpoint; an error names the endpoint and ZeroMQ's reason.
  static Result<std::unique_ptr<PublishSocket>> Bind(const Options& options);
  ~PublishSocket();
  PublishSocket(const PublishSocket&) = delete;
  PublishSocket& operator=(const PublishSocket&) = delete;

  // The endpoints as bound, with ephemeral ports resolved (`tcp://127.0.0.1:41234`).
  const std::vector<std::string>& endpoints() const;

  template <typename T>
  Publisher<T> Advertise(std::string_view topic) {
    return Publisher<T>(this, Slot(topic));
  }

  // Sends an already serialised payload as is (no header stamping), counted on `topic`; for
  // replaying recorded messages. False when refused at the high-water mark.
  bool SendRaw(std::string_view topic, std::string_view payload);

  // Waits until a subscription reaches this socket (any subscriber connected and subscribed) or
  // the timeout passes. The way around ZeroMQ's slow joiner: messages sent before a subscriber
  // has subscribed are not delivered to it.
  bool WaitForSubscriber(std::chrono::milliseconds timeout);
  // Subscriptions received so far (each prefix a connection subscribes to counts, also when
  // another connection subscribed to it before).
  uint64_t subscriptions_seen();
  // Subscriptions received so far that select `topic` (their prefix is a prefix of it): with
  // one subscription per topic and subscriber, the subscribers `topic` reaches. Subscriptions
  // are counted as they come, never uncounted when a subscriber leaves.
  uint64_t subscriptions_to(std::string_view topic);

  // Counters of every topic; when `start_new_interval`, rates restart from now.
  std::vector<TopicReport> Report(bool start_new_interval);

  // The underlying ZeroMQ socket, for polling it along with others.
  void* native_handle();

 private:
  template <typename T>
  friend class Publisher;
  int Slot(std::string_view topic);
  const std::string& TopicOf(int slot) const;
  bool SendMessage(int slot, mocap::v1::Header* header, const google::protobuf::MessageLite& m);

  struct Impl;
  explicit PublishSocket(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// What a handler learns about a message besides its content.
struct Delivery {
  std::string_view topic;
  // Payload size in bytes.
  size_t bytes = 0;
  // Wall time when the subscriber took the message off the socket, ns since the epoch.
  int64_t receive_time_ns = 0;
  // Messages of this topic and source missed just before this one (a sequence gap).
  uint64_t gap = 0;
};

class Subscriber {
 public:
  struct Options {
    // Endpoints to connect to (validated; a connect to an absent endpoint is retried in the
    // background, see Connections()).
    std::vector<std::string> endpoints;
    // Messages queued before further ones are dropped (ZMQ_RCVHWM).
    int receive_hwm = 1000;
    // The first malformed message of a topic is logged, then every Nth.
    uint64_t log_malformed_every = 100;
    // Name used in log lines about this subscriber.
    std::string name = "subscriber";
  };

  // Validates and connects to every endpoint.
  static Result<std::unique_ptr<Subscriber>> Connect(const Options& options);
  ~Subscriber();
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  // Connects to one more endpoint.
  Status AddEndpoint(const std::string& endpoint);
  const std::vector<std::string>& endpoints() const;

  // Subscribes to `prefix` ("" for every topic) and calls `handler` for each well-formed
  // message whose topic starts with it (the longest matching prefix wins).
  template <typename T>
  void On(std::string prefix, std::function<void(const T&, const Delivery&)> handler);

  // Like On, for the payload as bytes (recorders, bridges, mocap-bus); the Header is parsed, so
  // sequence gaps and latency are counted as for typed handlers.
  using RawHandler = std::function<void(std::string_view payload, const mocap::v1::Header& header,
                                        const Delivery& delivery)>;
  void OnRaw(std::string prefix, RawHandler handler);

  // Receives and dispatches every message that has arrived, first waiting up to `timeout` for
  // one. Returns the number of messages taken off the socket (malformed ones included).
  int Poll(std::chrono::milliseconds timeout);

  // Waits up to `timeout` for the next well-formed message whose topic starts with `prefix`
  // (subscribing to it if needed) and parses it into `*out`. Other messages arriving meanwhile
  // go to their handlers. Unavailable, naming the prefix, the endpoints and their connection
  // state, when none comes in time.
  template <typename T>
  Status Receive(std::string_view prefix, T* out, std::chrono::milliseconds timeout,
                 Delivery* delivery = nullptr);

  // Counters per topic; when `start_new_interval`, rates and latencies restart from now.
  std::vector<TopicReport> Report(bool start_new_interval);
  uint64_t received() const;
  uint64_t malformed() const;
  uint64_t drops() const;

  // What the subscriber knows of its connections (from ZeroMQ's socket monitor).
  enum class ConnectionState { kConnecting, kConnected, kRetrying, kDisconnected };
  struct Connection {
    std::string endpoint;
    ConnectionState state = ConnectionState::kConnecting;
    // Connection attempts that failed (nobody listening, host unreachable).
    uint64_t failed_attempts = 0;
  };
  std::vector<Connection> Connections();
  // One line per endpoint, e.g. "tcp://127.0.0.1:6100 (not connected: 12 attempts refused)".
  std::string DescribeConnections();

  void* native_handle();

 private:
  // A handler behind a topic prefix, with the message object it parses into.
  class Route {
   public:
    virtual ~Route() = default;
    // Parses the payload; false when it does not parse or has no Header.
    virtual bool Parse(const void* data, size_t size) = 0;
    virtual const mocap::v1::Header& header() const = 0;
    virtual void Deliver(const Delivery& delivery) = 0;
  };
  template <typename T>
  class TypedRoute;
  template <typename T>
  class TargetRoute;
  class RawRoute;

  void AddRoute(std::string prefix, std::unique_ptr<Route> route);
  Status ReceiveInto(std::string_view prefix, Route& route, std::chrono::milliseconds timeout,
                     Delivery* delivery);

  struct Impl;
  explicit Subscriber(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Reads the Header from field 1 of any serialised bus payload without knowing its type. False
// when the payload is not valid protobuf up to field 1 or has no field 1.
bool ParseHeader(std::string_view payload, mocap::v1::Header* header);

// ---------------------------------------------------------------------------------------------
// Template definitions.

template <typename T>
bool Publisher<T>::Publish(T& message) {
  return socket_->SendMessage(slot_, message.mutable_header(), message);
}

template <typename T>
const std::string& Publisher<T>::topic() const {
  return socket_->TopicOf(slot_);
}

template <typename T>
class Subscriber::TypedRoute final : public Subscriber::Route {
 public:
  explicit TypedRoute(std::function<void(const T&, const Delivery&)> handler)
      : handler_(std::move(handler)) {}
  bool Parse(const void* data, size_t size) override {
    return message_.ParseFromArray(data, static_cast<int>(size)) && message_.has_header();
  }
  const mocap::v1::Header& header() const override { return message_.header(); }
  void Deliver(const Delivery& delivery) override { handler_(message_, delivery); }

 private:
  T message_;
  std::function<void(const T&, const Delivery&)> handler_;
};

template <typename T>
class Subscriber::TargetRoute final : public Subscriber::Route {
 public:
  explicit TargetRoute(T* target) : target_(target) {}
  bool Parse(const void* data, size_t size) override {
    return target_->ParseFromArray(data, static_cast<int>(size)) && target_->has_header();
  }
  const mocap::v1::Header& header() const override { return target_->header(); }
  void Deliver(const Delivery&) override {}

 private:
  T* target_;
};

template <typename T>
void Subscriber::On(std::string prefix, std::function<void(const T&, const Delivery&)> handler) {
  AddRoute(std::move(prefix), std::make_unique<TypedRoute<T>>(std::move(handler)));
}

template <typename T>
Status Subscriber::Receive(std::string_view prefix, T* out, std::chrono::milliseconds timeout,
                           Delivery* delivery) {
  TargetRoute<T> route(out);
  return ReceiveInto(prefix, route, timeout, delivery);
}

}  // namespace mocap::runtime
