// The bus against raw ZeroMQ: one-way latency and throughput of a 2 KiB message from a publisher
// to a subscriber over tcp loopback, in the same run and with the same arguments.
//
//   BM_BusPubSub     Publisher<CameraImage>::Publish -> Subscriber::Receive<CameraImage> (header
//                    stamping, serialisation, prefix routing, parsing, sequence and latency stats)
//   BM_RawZmqPubSub  cppzmq PUB send [topic, bytes] -> SUB recv, the same number of bytes
//
// Arguments: bytes (payload size), stream (0: lock-step, one message in flight, so the latency
// is the pure one-way time; 1: windows of 64 messages in flight, for throughput; latency then
// includes queueing behind the window). Counters: p50_us / p99_us one-way latency (send stamp
// carried in the message to the receiver's clock), msgs_per_s.
//
//   build/bin/bench_bus --benchmark_min_time=2
#include <benchmark/benchmark.h>
#include <zmq.hpp>

#include <cstring>
#include <string>

#include "mocap/v1/camera.pb.h"
#include "services/runtime/bus.h"
#include "services/runtime/clock.h"

namespace {

using mocap::runtime::LatencyHistogram;
using mocap::runtime::WallTimeNs;

constexpr int kWindow = 64;
const char kTopic[] = "cam.0.image";

void Report(benchmark::State& state, const LatencyHistogram& latency, int64_t messages) {
  state.counters["p50_us"] = static_cast<double>(latency.Percentile(0.50)) * 1e-3;
  state.counters["p99_us"] = static_cast<double>(latency.Percentile(0.99)) * 1e-3;
  state.counters["msgs_per_s"] =
      benchmark::Counter(static_cast<double>(messages), benchmark::Counter::kIsRate);
  state.SetItemsProcessed(messages);
  state.SetBytesProcessed(messages * state.range(0));
}

void BM_BusPubSub(benchmark::State& state) {
  using namespace mocap::runtime;
  PublishSocket::Options out;
  out.endpoints = {"tcp://127.0.0.1:*"};
  out.stage = "bench";
  auto socket = PublishSocket::Bind(out);
  if (!socket.ok()) return state.SkipWithError(socket.status().message().c_str());
  Subscriber::Options in;
  in.endpoints = {socket.value()->endpoints().front()};
  auto sub = Subscriber::Connect(in);
  if (!sub.ok()) return state.SkipWithError(sub.status().message().c_str());
  auto pub = socket.value()->Advertise<mocap::v1::CameraImage>(kTopic);

  mocap::v1::CameraImage image, received;
  image.set_camera_id("0");
  image.set_width(64);
  image.set_height(static_cast<uint32_t>(state.range(0) / 64));
  image.set_pixels(std::string(static_cast<size_t>(state.range(0)), '\x40'));
  // Slow joiner: publish until the subscription is through.
  for (int i = 0; i < 5000; ++i) {
    pub.Publish(image);
    if (sub.value()->Receive(kTopic, &received, std::chrono::milliseconds(5)).ok()) break;
  }
  while (sub.value()->Receive(kTopic, &received, std::chrono::milliseconds(50)).ok()) {
  }

  const bool stream = state.range(1) != 0;
  const int in_flight = stream ? kWindow : 1;
  LatencyHistogram latency;
  int64_t messages = 0;
  for (auto _ : state) {
    for (int i = 0; i < in_flight; ++i) {
      image.mutable_header()->set_capture_time_ns(WallTimeNs());
      pub.Publish(image);
    }
    for (int i = 0; i < in_flight; ++i) {
      if (!sub.value()->Receive(kTopic, &received, std::chrono::seconds(5)).ok())
        return state.SkipWithError("message lost");
      latency.Add(WallTimeNs() - received.header().capture_time_ns());
    }
    messages += in_flight;
  }
  if (sub.value()->drops() > 0) state.SkipWithError("sequence gaps: messages dropped");
  Report(state, latency, messages);
}

void BM_RawZmqPubSub(benchmark::State& state) {
  zmq::context_t context(1);
  zmq::socket_t pub(context, zmq::socket_type::pub);
  zmq::socket_t sub(context, zmq::socket_type::sub);
  pub.set(zmq::sockopt::sndhwm, 1000);
  sub.set(zmq::sockopt::rcvhwm, 1000);
  pub.bind("tcp://127.0.0.1:*");
  sub.connect(pub.get(zmq::sockopt::last_endpoint));
  sub.set(zmq::sockopt::subscribe, kTopic);
  sub.set(zmq::sockopt::rcvtimeo, 5000);

  // The same number of bytes the bus puts on the wire for its message.
  mocap::v1::CameraImage image;
  image.set_camera_id("0");
  image.set_width(64);
  image.set_height(static_cast<uint32_t>(state.range(0) / 64));
  image.set_pixels(std::string(static_cast<size_t>(state.range(0)), '\x40'));
  image.mutable_header()->set_sequence(1000);
  image.mutable_header()->set_capture_time_ns(WallTimeNs());
  image.mutable_header()->add_stages()->set_stage("bench");
  image.mutable_header()->mutable_stages(0)->set_publish_time_ns(WallTimeNs());
  std::string payload(image.ByteSizeLong(), '\x40');
  const std::string_view topic(kTopic);
  zmq::message_t topic_frame, payload_frame;

  auto send = [&] {
    const int64_t now = WallTimeNs();
    std::memcpy(payload.data(), &now, sizeof now);
    pub.send(zmq::buffer(topic), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    pub.send(zmq::buffer(payload), zmq::send_flags::dontwait);
  };
  auto receive = [&]() -> bool {
    if (!sub.recv(topic_frame)) return false;
    if (!sub.recv(payload_frame)) return false;
    return true;
  };
  sub.set(zmq::sockopt::rcvtimeo, 5);
  for (int i = 0; i < 5000; ++i) {
    send();
    if (receive()) break;
  }
  while (receive()) {
  }
  sub.set(zmq::sockopt::rcvtimeo, 5000);

  const bool stream = state.range(1) != 0;
  const int in_flight = stream ? kWindow : 1;
  LatencyHistogram latency;
  int64_t messages = 0;
  for (auto _ : state) {
    for (int i = 0; i < in_flight; ++i) send();
    for (int i = 0; i < in_flight; ++i) {
      if (!receive()) return state.SkipWithError("message lost");
      int64_t sent = 0;
      std::memcpy(&sent, payload_frame.data(), sizeof sent);
      latency.Add(WallTimeNs() - sent);
    }
    messages += in_flight;
  }
  Report(state, latency, messages);
}

BENCHMARK(BM_BusPubSub)->Args({2048, 0})->Args({2048, 1})->ArgNames({"bytes", "stream"})->UseRealTime();
BENCHMARK(BM_RawZmqPubSub)->Args({2048, 0})->Args({2048, 1})->ArgNames({"bytes", "stream"})->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
