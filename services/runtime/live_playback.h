// The loop of a live source: a Service that publishes a sequence of frames (a simulated
// scenario, a recording) on the bus in real time. `mocap-sim --live` and `mocap-c3d play` both
// run it, so that they wait for their consumers, pace, report and stop the same way:
//
//  1. optionally wait (up to `wait_subscriber_s`) until `subscribers` subscriptions to `topic`
//     have arrived, so that a consumer started at the same time gets frame 0 (ZeroMQ's slow
//     joiner drops whatever is sent before a subscription reaches the publisher);
//  2. hand out frame after frame at rate × speed (FramePacer), calling `publish` for each while
//     the service is producing (a stop command skips frames, the clock goes on), from the first
//     frame to the last, or round and round with `loop` (frame numbers keep counting);
//  3. keep the bus open for `hold_s` so that the last frames leave (the bus does not linger).
// The heartbeat's message tells "frame N of M, late L" throughout. It ends early, with
// `stopped`, on SIGINT, SIGTERM or a shutdown command.
//
//   LivePlayback::Options options;
//   options.frame_count = file.frame_count;
//   options.pacing = {.rate_hz = file.point_rate_hz, .speed = 2};
//   options.wait_subscriber_s = 30;
//   Result<LivePlayback::Summary> run = PlayLive(service, options,
//       [&](int64_t frame, int64_t frame_number) {
//         Fill(frame, frame_number, &message);   // frame: 0..frame_count-1
//         markers.Publish(message);
//       });
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "services/base/status.h"
#include "services/runtime/frame_pacer.h"
#include "services/runtime/service.h"

namespace mocap::runtime {

struct LivePlayback {
  struct Options {
    // Frames in the source; frame indices given to `publish` are 0..frame_count-1.
    int64_t frame_count = 0;
    // Start over after the last frame instead of ending (frame numbers keep counting).
    bool loop = false;
    // Rate, speed and the late threshold.
    FramePacer::Options pacing;
    // Topic whose subscribers the playback waits for.
    std::string topic = "markers";
    // Seconds to wait for them before the first frame; 0 starts at once. When the time is up,
    // the playback starts anyway (and says so on stderr).
    double wait_subscriber_s = 0;
    // Subscriptions to `topic` to wait for (one per subscribing process as a rule).
    int subscribers = 1;
    // Seconds to keep the bus open after the last frame (not after a stop).
    double hold_s = 0.5;
    // Prefix of messages on stderr, e.g. "mocap-c3d play".
    std::string program = "live playback";

    // Every field in range; the error names the field.
    Status Validate() const;
  };

  struct Summary {
    // The pacer's account: frames handed out (published or skipped while stopped), late ones.
    FramePacer::Summary pacing;
    // Frames given to `publish`.
    int64_t published = 0;
    // How the wait for subscribers ended (kSubscribed when there was none to do).
    Service::SubscriberWait subscriber_wait = Service::SubscriberWait::kSubscribed;
    // The service was stopped before the playback ended.
    bool stopped = false;
  };

  // Called for every frame due while the service produces: `frame` is the index into the
  // source, `frame_number` counts from 0 across loops.
  using PublishFrame = std::function<void(int64_t frame, int64_t frame_number)>;
};

// Runs the playback on `service` (after its Init); replaces its OnStatus handler. An error only
// for invalid options.
Result<LivePlayback::Summary> PlayLive(Service& service, const LivePlayback::Options& options,
                                       const LivePlayback::PublishFrame& publish);

}  // namespace mocap::runtime
