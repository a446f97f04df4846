// The bus over real ZeroMQ sockets: typed round trips on tcp, ipc and inproc, prefix routing,
// high-water-mark drops counted at both ends, malformed payloads survived and counted.
#include "services/runtime/bus.h"

#include <gtest/gtest.h>
#include <zmq.h>

#include <atomic>

#include "mocap/v1/camera.pb.h"
#include "mocap/v1/markers.pb.h"
#include "services/runtime/context.h"
#include "tests/util/test_paths.h"

namespace mocap::runtime {
namespace {

using namespace std::chrono_literals;
using mocap::v1::BlobFrame;
using mocap::v1::MarkerFrame;

std::string UniqueInproc(const std::string& what) {
  static std::atomic<int> n{0};
  return "inproc://bus-test-" + what + "-" + std::to_string(n++);
}

// Options for one endpoint (designated initializers would trip -Wmissing-field-initializers).
PublishSocket::Options At(const std::string& endpoint, int hwm = 1000,
                          DropPolicy policy = DropPolicy::kDropSlowSubscriber) {
  PublishSocket::Options options;
  options.endpoints = {endpoint};
  options.send_hwm = hwm;
  options.drop_policy = policy;
  return options;
}

std::unique_ptr<PublishSocket> Bind(PublishSocket::Options options) {
  auto socket = PublishSocket::Bind(options);
  EXPECT_TRUE(socket.ok()) << socket.status().message();
  return socket.ok() ? std::move(socket.value()) : nullptr;
}

std::unique_ptr<Subscriber> Connect(std::vector<std::string> endpoints, int hwm = 1000) {
  Subscriber::Options options;
  options.endpoints = std::move(endpoints);
  options.receive_hwm = hwm;
  auto sub = Subscriber::Connect(options);
  EXPECT_TRUE(sub.ok()) << sub.status().message();
  return sub.ok() ? std::move(sub.value()) : nullptr;
}

MarkerFrame Frame(int64_t number, int markers) {
  MarkerFrame frame;
  frame.mutable_header()->set_frame_number(number);
  frame.mutable_header()->set_capture_time_ns(WallTimeNs());
  for (int i = 0; i < markers; ++i) {
    auto* m = frame.add_markers();
    m->mutable_position()->set_x(number + 0.25 * i);
    m->mutable_position()->set_y(-i);
    m->mutable_position()->set_z(1.5);
    m->set_residual_m(0.001 * i);
    m->add_cameras(i);
  }
  return frame;
}

// ZeroMQ's slow joiner: a subscription takes a moment to reach the publisher, and what is sent
// before is not delivered. Publish until the subscriber has one, with a deadline.
template <typename T>
Status PublishUntilReceived(Publisher<T>& pub, T& message, Subscriber& sub,
                            std::string_view prefix, T* out, std::chrono::seconds deadline = 5s) {
  const int64_t end = MonotonicNs() + std::chrono::nanoseconds(deadline).count();
  while (MonotonicNs() < end) {
    pub.Publish(message);
    if (sub.Receive(prefix, out, 20ms).ok()) return Status::Ok();
  }
  return Unavailable("nothing received within the deadline");
}

// Polls until `done` holds or five seconds pass.
bool PollUntil(Subscriber& sub, const std::function<bool()>& done) {
  const int64_t end = MonotonicNs() + 5'000'000'000;
  while (!done()) {
    if (MonotonicNs() > end) return false;
    sub.Poll(20ms);
  }
  return true;
}

void ExpectRoundTrip(const std::string& endpoint) {
  PublishSocket::Options options = At(endpoint);
  options.source_id = "cam-rig";
  options.stage = "test";
  auto pub_socket = Bind(options);
  ASSERT_NE(pub_socket, nullptr);
  auto sub = Connect({pub_socket->endpoints().front()});
  ASSERT_NE(sub, nullptr);
  auto pub = pub_socket->Advertise<MarkerFrame>("markers");
  MarkerFrame sent = Frame(42, 5);
  MarkerFrame got;
  ASSERT_TRUE(PublishUntilReceived(pub, sent, *sub, "markers", &got).ok());
  // Everything after the first delivery arrives in order and whole.
  for (int i = 0; i < 50; ++i) {
    sent = Frame(100 + i, i % 7);
    ASSERT_TRUE(pub.Publish(sent));
    Delivery d;
    ASSERT_TRUE(sub->Receive("markers", &got, 2s, &d).ok());
    EXPECT_EQ(d.topic, "markers");
    EXPECT_EQ(d.gap, 0u);
    EXPECT_EQ(got.SerializeAsString(), sent.SerializeAsString());
    EXPECT_EQ(got.header().sequence(), sent.header().sequence());
    EXPECT_EQ(got.header().source_id(), "cam-rig");
    ASSERT_EQ(got.header().stages_size(), 1);  // updated in place, not appended per publish
    EXPECT_EQ(got.header().stages(0).stage(), "test");
    EXPECT_GT(got.header().stages(0).publish_time_ns(), 0);
  }
  EXPECT_EQ(sub->malformed(), 0u);
}

TEST(RuntimeBus, TypedRoundTripTcp) { ExpectRoundTrip("tcp://127.0.0.1:*"); }

TEST(RuntimeBus, TypedRoundTripInproc) { ExpectRoundTrip(UniqueInproc("roundtrip")); }

TEST(RuntimeBus, TypedRoundTripIpc) {
  ExpectRoundTrip("ipc://" + (testing::ScratchDir() / "bus.sock").string());
}

TEST(RuntimeBus, SequencePerTopicStartsAtZeroAndCounts) {
  auto socket = Bind(At(UniqueInproc("seq")));
  auto a = socket->Advertise<MarkerFrame>("a");
  auto b = socket->Advertise<MarkerFrame>("b");
  auto a_again = socket->Advertise<MarkerFrame>("a");  // same topic, same counter
  MarkerFrame m;
  a.Publish(m);
  EXPECT_EQ(m.header().sequence(), 0u);
  b.Publish(m);
  EXPECT_EQ(m.header().sequence(), 0u);
  a_again.Publish(m);
  EXPECT_EQ(m.header().sequence(), 1u);
  a.Publish(m);
  EXPECT_EQ(m.header().sequence(), 2u);
}

TEST(RuntimeBus, PrefixFilteringAndLongestPrefixWins) {
  auto socket = Bind(At(UniqueInproc("prefix")));
  auto sub = Connect({socket->endpoints().front()});
  std::vector<std::string> cam_topics, cam3_topics;
  sub->On<BlobFrame>("cam.", [&](const BlobFrame&, const Delivery& d) {
    cam_topics.emplace_back(d.topic);
  });
  sub->On<BlobFrame>("cam.3.", [&](const BlobFrame& f, const Delivery& d) {
    EXPECT_EQ(f.camera_id(), "3");
    cam3_topics.emplace_back(d.topic);
  });
  auto cam1 = socket->Advertise<BlobFrame>("cam.1.blobs");
  auto cam3 = socket->Advertise<BlobFrame>("cam.3.blobs");
  auto markers = socket->Advertise<MarkerFrame>("markers");  // nobody subscribed
  auto sentinel = socket->Advertise<BlobFrame>("cam.end");
  BlobFrame f1, f3, end;
  f1.set_camera_id("1");
  f3.set_camera_id("3");
  MarkerFrame m = Frame(1, 2);
  // Wait until the subscription is through, using the sentinel topic.
  BlobFrame got;
  ASSERT_TRUE(PublishUntilReceived(sentinel, end, *sub, "cam.end", &got).ok());
  for (int i = 0; i < 10; ++i) {
    cam1.Publish(f1);
    cam3.Publish(f3);
    markers.Publish(m);
  }
  sentinel.Publish(end);
  ASSERT_TRUE(sub->Receive("cam.end", &got, 2s).ok());
  EXPECT_EQ(cam_topics, std::vector<std::string>(10, "cam.1.blobs"));
  EXPECT_EQ(cam3_topics, std::vector<std::string>(10, "cam.3.blobs"));
  // "markers" was filtered at the publisher: never seen here.
  for (const TopicReport& r : sub->Report(false)) EXPECT_NE(r.topic, "markers");
}

// What a burst did to one topic, as both ends saw it.
struct BurstOutcome {
  uint64_t first_sequence = 0, last_sequence = 0;  // first and last received
  uint64_t received = 0;                           // well-formed messages taken off the socket
  uint64_t subscriber_drops = 0;                   // sequence gaps
  uint64_t refused = 0;                            // Publish() returned false
  uint64_t publisher_drops = 0;                    // the publisher's own count
};

// Sends `count` messages in a burst without reading, then publishes until one more arrives: a
// gap shows only when a later message of the same topic does.
BurstOutcome Burst(PublishSocket& socket, Subscriber& sub, int count) {
  BurstOutcome out;
  auto data = socket.Advertise<MarkerFrame>("data");
  MarkerFrame m = Frame(1, 4), got;
  EXPECT_TRUE(PublishUntilReceived(data, m, sub, "data", &got).ok());
  out.first_sequence = got.header().sequence();
  for (int i = 0; i < count; ++i) out.refused += data.Publish(m) ? 0 : 1;
  const uint64_t burst_end = m.header().sequence();
  const int64_t end = MonotonicNs() + 5'000'000'000;
  bool tail = false;
  while (!tail && MonotonicNs() < end) {
    out.refused += data.Publish(m) ? 0 : 1;
    // Read everything queued, until a message from after the burst arrives.
    while (!tail && sub.Receive("data", &got, 20ms).ok()) tail = got.header().sequence() > burst_end;
  }
  EXPECT_TRUE(tail);
  out.last_sequence = got.header().sequence();
  for (const TopicReport& r : sub.Report(false)) {
    if (r.topic != "data") continue;
    out.received = r.messages;
    out.subscriber_drops = r.drops;
  }
  for (const TopicReport& r : socket.Report(false))
    if (r.topic == "data") out.publisher_drops = r.drops;
  return out;
}

TEST(RuntimeBus, HighWaterMarkDropsCountedAsSequenceGaps) {
  auto socket = Bind(At(UniqueInproc("hwm"), 10));
  auto sub = Connect({socket->endpoints().front()}, /*hwm=*/10);
  constexpr int kBurst = 2000;
  const BurstOutcome out = Burst(*socket, *sub, kBurst);
  EXPECT_EQ(out.refused, 0u);  // the default policy never refuses: the slow subscriber loses
  EXPECT_GT(out.subscriber_drops, kBurst / 2u);
  // Every message sent between the first and the last received is either received or counted
  // as dropped: nothing is lost silently.
  EXPECT_EQ(out.received + out.subscriber_drops, out.last_sequence - out.first_sequence + 1);
  EXPECT_EQ(sub->drops(), out.subscriber_drops);
}

TEST(RuntimeBus, RefusingPublisherCountsItsOwnDrops) {
  auto socket = Bind(At(UniqueInproc("nodrop"), 10, DropPolicy::kRefuseWhenAnyFull));
  auto sub = Connect({socket->endpoints().front()}, /*hwm=*/10);
  constexpr int kBurst = 2000;
  const BurstOutcome out = Burst(*socket, *sub, kBurst);
  EXPECT_GT(out.refused, kBurst / 2u);
  EXPECT_EQ(out.publisher_drops, out.refused);
  // Refused messages took a sequence number, so the subscriber counts exactly those as missing.
  EXPECT_EQ(out.subscriber_drops, out.refused);
  EXPECT_EQ(out.received + out.subscriber_drops, out.last_sequence - out.first_sequence + 1);
}

TEST(RuntimeBus, MalformedPayloadsAreCountedAndSurvived) {
  const std::string endpoint = UniqueInproc("malformed");
  auto socket = Bind(At(endpoint));
  auto sub = Connect({endpoint});
  int good = 0;
  sub->On<MarkerFrame>("markers", [&](const MarkerFrame& f, const Delivery&) {
    EXPECT_EQ(f.markers_size(), 3);
    ++good;
  });
  auto markers = socket->Advertise<MarkerFrame>("markers");
  MarkerFrame m = Frame(7, 3), got;
  ASSERT_TRUE(PublishUntilReceived(markers, m, *sub, "markers", &got).ok());
  // Not protobuf at all; valid protobuf without a Header; a Header that is cut short.
  ASSERT_TRUE(socket->SendRaw("markers", "\xff\xff\xff garbage"));
  MarkerFrame headerless;
  headerless.add_markers();
  ASSERT_TRUE(socket->SendRaw("markers", headerless.SerializeAsString()));
  const std::string whole = Frame(8, 3).SerializeAsString();
  ASSERT_TRUE(socket->SendRaw("markers", whole.substr(0, 5)));
  ASSERT_TRUE(markers.Publish(m));
  ASSERT_TRUE(PollUntil(*sub, [&] { return good == 1; }));
  EXPECT_EQ(sub->malformed(), 3u);
  EXPECT_EQ(good, 1);
  // And it carries on.
  ASSERT_TRUE(markers.Publish(m));
  ASSERT_TRUE(PollUntil(*sub, [&] { return good == 2; }));
  uint64_t topic_malformed = 0;
  for (const TopicReport& r : sub->Report(false))
    if (r.topic == "markers") topic_malformed += r.malformed;
  EXPECT_EQ(topic_malformed, 3u);
}

TEST(RuntimeBus, WrongNumberOfFramesIsMalformed) {
  const std::string endpoint = UniqueInproc("frames");
  // A foreign publisher that does not follow the [topic, payload] contract.
  zmq::socket_t raw(ProcessContext(), zmq::socket_type::pub);
  raw.bind(endpoint);
  auto sub = Connect({endpoint});
  auto publish_good = [&] {
    const std::string payload = Frame(1, 1).SerializeAsString();
    raw.send(zmq::buffer(std::string_view("markers")), zmq::send_flags::sndmore);
    raw.send(zmq::buffer(payload), zmq::send_flags::none);
  };
  MarkerFrame got;
  const int64_t end = MonotonicNs() + 5'000'000'000;
  bool joined = false;
  while (!joined && MonotonicNs() < end) {
    publish_good();
    joined = sub->Receive("markers", &got, 20ms).ok();
  }
  ASSERT_TRUE(joined);
  raw.send(zmq::buffer(std::string_view("markers")), zmq::send_flags::none);  // one frame
  raw.send(zmq::buffer(std::string_view("markers")), zmq::send_flags::sndmore);  // three
  raw.send(zmq::buffer(std::string_view("a")), zmq::send_flags::sndmore);
  raw.send(zmq::buffer(std::string_view("b")), zmq::send_flags::none);
  publish_good();
  ASSERT_TRUE(sub->Receive("markers", &got, 2s).ok());
  EXPECT_EQ(sub->malformed(), 2u);
}

TEST(RuntimeBus, ReceiveTimeoutNamesTopicAndUnreachableEndpoint) {
  // Nothing listens on this port: bind and close an ephemeral socket to find a free one.
  std::string endpoint;
  {
    auto probe = Bind(At("tcp://127.0.0.1:*"));
    endpoint = probe->endpoints().front();
  }
  auto sub = Connect({endpoint});
  MarkerFrame got;
  const Status s = sub->Receive("markers", &got, 300ms);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("'markers'"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(endpoint), std::string::npos) << s.message();
}

TEST(RuntimeBus, MalformedEndpointsRejectedWithTheEndpointNamed) {
  auto pub = PublishSocket::Bind(At("tcp:/127.0.0.1:6000"));
  ASSERT_FALSE(pub.ok());
  EXPECT_NE(pub.status().message().find("tcp:/127.0.0.1:6000"), std::string::npos);
  Subscriber::Options options;
  options.endpoints = {"tcp://127.0.0.1:notaport"};
  auto sub = Subscriber::Connect(options);
  ASSERT_FALSE(sub.ok());
  EXPECT_NE(sub.status().message().find("notaport"), std::string::npos) << sub.status().message();
}

TEST(RuntimeBus, BindingABusyPortIsAClearError) {
  auto first = Bind(At("tcp://127.0.0.1:*"));
  auto second = PublishSocket::Bind(At(first->endpoints().front()));
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find(first->endpoints().front()), std::string::npos);
}

TEST(RuntimeBus, RawHandlerGetsPayloadAndHeader) {
  auto socket = Bind(At(UniqueInproc("raw")));
  auto sub = Connect({socket->endpoints().front()});
  std::string payload;
  int64_t frame_number = -1;
  sub->OnRaw("", [&](std::string_view p, const mocap::v1::Header& h, const Delivery&) {
    payload = std::string(p);
    frame_number = h.frame_number();
  });
  auto pub = socket->Advertise<MarkerFrame>("markers");
  MarkerFrame m = Frame(77, 2);
  const int64_t end = MonotonicNs() + 5'000'000'000;
  while (frame_number < 0 && MonotonicNs() < end) {
    pub.Publish(m);
    sub->Poll(20ms);
  }
  EXPECT_EQ(frame_number, 77);
  EXPECT_EQ(payload, m.SerializeAsString());
}

TEST(RuntimeBus, ParseHeaderFindsFieldOneAnywhere) {
  MarkerFrame m = Frame(5, 3);
  m.mutable_header()->set_source_id("x");
  mocap::v1::Header h;
  ASSERT_TRUE(ParseHeader(m.SerializeAsString(), &h));
  EXPECT_EQ(h.frame_number(), 5);
  EXPECT_EQ(h.source_id(), "x");
  EXPECT_FALSE(ParseHeader("", &h));
  EXPECT_FALSE(ParseHeader("\xff\xff\xff", &h));
  MarkerFrame no_header;
  no_header.add_markers();
  EXPECT_FALSE(ParseHeader(no_header.SerializeAsString(), &h));
}

TEST(RuntimeBus, ReportsRatesBytesAndLatency) {
  auto socket = Bind(At(UniqueInproc("report")));
  auto sub = Connect({socket->endpoints().front()});
  auto pub = socket->Advertise<MarkerFrame>("markers");
  MarkerFrame m = Frame(1, 3), got;
  ASSERT_TRUE(PublishUntilReceived(pub, m, *sub, "markers", &got).ok());
  (void)sub->Report(true);
  for (int i = 0; i < 20; ++i) {
    m.mutable_header()->set_capture_time_ns(WallTimeNs() - 5'000'000);  // 5 ms ago
    pub.Publish(m);
    ASSERT_TRUE(sub->Receive("markers", &got, 2s).ok());
  }
  const auto reports = sub->Report(true);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].latency.samples, 20u);
  EXPECT_GE(reports[0].latency.p50_ms, 5.0 * 0.99);
  EXPECT_LT(reports[0].latency.p50_ms, 1000.0);
  EXPECT_GT(reports[0].rate_hz, 0);
  EXPECT_GT(reports[0].bytes, 0u);
  EXPECT_LE(reports[0].bytes, reports[0].messages * m.ByteSizeLong());
}

}  // namespace
}  // namespace mocap::runtime
