#include "calibrator/live_input.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "mocap/v1/markers.pb.h"
#include "services/runtime/bus.h"

namespace mocap::calibrator {
namespace {

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g s", s);
  return text;
}

}  // namespace

Result<PointCloudSequence> CaptureMarkers(const LiveCaptureOptions& options,
                                          const std::atomic<bool>* stop,
                                          LiveCaptureSummary* summary) {
  LiveCaptureSummary local;
  LiveCaptureSummary& s = summary ? *summary : local;
  s = {};
  runtime::Subscriber::Options sub;
  sub.endpoints = {options.endpoint};
  sub.name = "calibrator";
  Result<std::unique_ptr<runtime::Subscriber>> subscriber = runtime::Subscriber::Connect(sub);
  if (!subscriber.ok()) return subscriber.status();
  PointCloudSequence clouds;
  clouds.source = options.endpoint + " (" + options.topic + ")";
  int64_t first_number = 0, last_number = 0, first_time = 0, last_time = 0;
  int last_count = 0;
  subscriber.value()->On<v1::MarkerFrame>(
      options.topic, [&](const v1::MarkerFrame& frame, const runtime::Delivery&) {
        const int64_t number = frame.header().frame_number();
        if (s.frames_received > 0) {
          if (number <= last_number) return;  // a restarted or looping publisher: keep the take
          const int64_t missing = number - last_number - 1;
          s.frames_missing += static_cast<int>(missing);
          for (int64_t k = 0; k < missing; ++k) clouds.frames.emplace_back();
        } else {
          first_number = number;
          first_time = frame.header().capture_time_ns();
        }
        last_number = number;
        last_time = frame.header().capture_time_ns();
        ++s.frames_received;
        std::vector<Eigen::Vector3d>& cloud = clouds.frames.emplace_back();
        cloud.reserve(frame.markers_size());
        for (const v1::Marker& m : frame.markers()) {
          const Eigen::Vector3d p(m.position().x(), m.position().y(), m.position().z());
          if (!p.allFinite()) {
            ++s.bad_points;
            continue;
          }
          cloud.push_back(p);
        }
      });
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto first_deadline =
      start + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double>(options.first_frame_timeout_s));
  auto elapsed_s = [&] {
    return last_time > first_time ? (last_time - first_time) * 1e-9 : 0.0;
  };
  auto wall_since_first = Clock::time_point{}, last_frame_wall = Clock::time_point{};
  while (!(stop && stop->load())) {
    subscriber.value()->Poll(std::chrono::milliseconds(50));
    const auto now = Clock::now();
    if (s.frames_received == 0) {
      if (now > first_deadline)
        return Unavailable("no frame on `" + options.topic + "` from " + options.endpoint +
                           " within " + Seconds(options.first_frame_timeout_s));
      continue;
    }
    if (wall_since_first == Clock::time_point{}) wall_since_first = now;
    if (s.frames_received != last_count) {
      last_count = s.frames_received;
      last_frame_wall = now;
    } else if (std::chrono::duration<double>(now - last_frame_wall).count() >
               options.idle_timeout_s) {
      s.ended_early = true;
      break;
    }
    // Capture times say how much motion was recorded; the wall clock bounds a publisher whose
    // frames carry none.
    const double wall_s = std::chrono::duration<double>(now - wall_since_first).count();
    if (elapsed_s() >= options.seconds || (elapsed_s() == 0 && wall_s >= options.seconds)) break;
  }
  if (s.frames_received == 0)
    return FailedPrecondition("stopped before any frame arrived on `" + options.topic + "`");
  const int64_t numbered = last_number - first_number;
  clouds.rate_hz = numbered > 0 && elapsed_s() > 0 ? numbered / elapsed_s() : options.default_rate_hz;
  return clouds;
}

}  // namespace mocap::calibrator
