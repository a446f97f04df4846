#include "services/runtime/live_playback.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "services/runtime/clock.h"

namespace mocap::runtime {

namespace {

int64_t Nanoseconds(double seconds) { return static_cast<int64_t>(std::llround(seconds * 1e9)); }

std::string Progress(int64_t frame, int64_t frame_count, int64_t late) {
  return "frame " + std::to_string(frame) + " of " + std::to_string(frame_count) + ", late " +
         std::to_string(late);
}

}  // namespace

Status LivePlayback::Options::Validate() const {
  if (frame_count <= 0) return InvalidArgument("live playback: no frames to play");
  if (Status s = pacing.Validate(); !s.ok()) return s;
  if (topic.empty()) return InvalidArgument("live playback: empty topic to wait for subscribers of");
  if (!(wait_subscriber_s >= 0) || !std::isfinite(wait_subscriber_s))
    return InvalidArgument("live playback: wait for subscribers " + std::to_string(wait_subscriber_s) +
                           " s must be >= 0");
  if (subscribers < 1)
    return InvalidArgument("live playback: " + std::to_string(subscribers) + " subscribers to wait for (>= 1)");
  if (!(hold_s >= 0) || !std::isfinite(hold_s))
    return InvalidArgument("live playback: hold " + std::to_string(hold_s) + " s must be >= 0");
  return Status::Ok();
}

Result<LivePlayback::Summary> PlayLive(Service& service, const LivePlayback::Options& options,
                                       const LivePlayback::PublishFrame& publish) {
  if (Status s = options.Validate(); !s.ok()) return s;
  LivePlayback::Summary summary;
  service.OnStatus([&](mocap::v1::ServiceStatus* status) {
    status->set_message("waiting for " + std::to_string(options.subscribers) + " subscriber(s) to `" +
                        options.topic + "`");
  });
  if (options.wait_subscriber_s > 0) {
    summary.subscriber_wait = service.WaitForSubscribers(
        options.topic, options.subscribers, std::chrono::nanoseconds(Nanoseconds(options.wait_subscriber_s)));
    if (summary.subscriber_wait == Service::SubscriberWait::kStopped) {
      summary.stopped = true;
      service.OnStatus(nullptr);
      return summary;
    }
    if (summary.subscriber_wait == Service::SubscriberWait::kTimedOut)
      std::fprintf(stderr, "%s: %llu of %d subscriber(s) to `%s` after %g s, playing anyway\n",
                   options.program.c_str(),
                   static_cast<unsigned long long>(service.bus().subscriptions_to(options.topic)),
                   options.subscribers, options.topic.c_str(), options.wait_subscriber_s);
  }

  ServiceClock clock(service);
  FramePacer pacer(options.pacing, &clock);
  service.OnStatus([&](mocap::v1::ServiceStatus* status) {
    status->set_message(Progress(pacer.frames(), options.frame_count, pacer.summary().late));
  });
  pacer.Start();
  for (;;) {
    if (!options.loop && pacer.frames() >= options.frame_count) break;
    const std::optional<int64_t> number = pacer.NextFrame();
    if (!number) {
      summary.stopped = true;
      break;
    }
    if (!service.producing()) continue;
    publish(*number % options.frame_count, *number);
    ++summary.published;
  }
  summary.pacing = pacer.summary();
  // The handler must not outlive the pacer it reads.
  const std::string last = Progress(pacer.frames(), options.frame_count, pacer.summary().late);
  service.OnStatus([last](mocap::v1::ServiceStatus* status) { status->set_message(last); });

  // The bus closes without lingering: give the last frames time to leave.
  const int64_t hold_until = MonotonicNs() + Nanoseconds(options.hold_s);
  while (!summary.stopped && MonotonicNs() < hold_until)
    if (!service.Poll(std::chrono::nanoseconds(hold_until - MonotonicNs()))) break;
  return summary;
}

}  // namespace mocap::runtime
