// Real-time pacing of a frame producer: a simulator, a file player, anything that must hand out
// frames at a fixed rate rather than as fast as it can.
//
// Frame n is due at start + n / (rate × speed), on an absolute schedule counted from Start():
// the time spent producing a frame does not push the next one back, so the average rate holds
// over any number of frames (no drift, whatever the producer's jitter). A frame handed out more
// than `late_after_periods` periods after its due time counts as late; a producer slower than the
// rate is told so by a late count that keeps growing, and when it catches up again the frames
// it owes come at once until the schedule is met.
//
// The pacer reads the time and waits through a PacerClock, so that a service keeps answering
// control requests and signals while it waits (ServiceClock), and so that tests can drive it
// with a clock of their own.
//
//   ServiceClock clock(service);
//   FramePacer pacer({.rate_hz = 120, .speed = 1}, &clock);
//   pacer.Start();
//   while (std::optional<int64_t> frame = pacer.NextFrame()) Publish(*frame);
//   // NextFrame returns nullopt once the service stops (SIGINT, SIGTERM, shutdown command).
#pragma once

#include <cstdint>
#include <optional>

#include "services/base/status.h"

namespace mocap::runtime {

class Service;

// Where a FramePacer reads the time and how it waits.
class PacerClock {
 public:
  virtual ~PacerClock() = default;
  // Monotonic nanoseconds.
  virtual int64_t NowNs() = 0;
  // Waits up to `ns` nanoseconds (0: only handles what is pending; returning earlier is
  // allowed). False when the producer must stop.
  virtual bool Wait(int64_t ns) = 0;
};

// The monotonic clock, waiting with nanosleep; never asks to stop.
class SleepingClock : public PacerClock {
 public:
  int64_t NowNs() override;
  bool Wait(int64_t ns) override;
};

// The monotonic clock, waiting in Service::Poll: messages, control requests, timers and the
// heartbeat are handled while the producer waits, and the producer stops when the service does.
class ServiceClock : public PacerClock {
 public:
  explicit ServiceClock(Service& service) : service_(service) {}
  int64_t NowNs() override;
  bool Wait(int64_t ns) override;

 private:
  Service& service_;
};

class FramePacer {
 public:
  struct Options {
    // Frames per second of the source (a scenario's rate, a C3D file's POINT:RATE), Hz.
    double rate_hz = 120;
    // Playback speed factor: frames are handed out at rate_hz × speed.
    double speed = 1;
    // A frame handed out more than this many periods after its due time counts as late.
    double late_after_periods = 1;

    // Rates and speed positive and finite, the late threshold >= 0; the error names the field.
    Status Validate() const;
  };

  struct Summary {
    // Frames handed out since Start.
    int64_t frames = 0;
    // Of them, frames handed out more than `late_after_periods` periods after their due time.
    int64_t late = 0;
    // Largest delay of a frame behind its due time, nanoseconds.
    int64_t max_lateness_ns = 0;
    // Start to the release of the last frame, seconds.
    double elapsed_s = 0;
    // Frames per second from the first frame's release to the last one's (0 below 2 frames).
    double rate_hz = 0;
  };

  // `clock` must outlive the pacer. Options are expected valid (see Options::Validate).
  FramePacer(Options options, PacerClock* clock);

  // Starts the schedule: frame 0 is due now. Calling it again starts over at frame 0.
  void Start();
  // Waits until the next frame is due (handling what the clock handles meanwhile, at least
  // once per frame) and returns its index, 0-based; nullopt once the clock asks to stop (no
  // frame is handed out then). Starts the schedule if Start was not called.
  std::optional<int64_t> NextFrame();

  // Due time of frame `frame` on the clock, nanoseconds.
  int64_t DueNs(int64_t frame) const;
  // Seconds between frames: 1 / (rate_hz × speed).
  double period_s() const { return period_ns_ * 1e-9; }
  // Frames handed out so far (the index of the next one).
  int64_t frames() const { return summary_.frames; }
  const Summary& summary() const { return summary_; }

 private:
  Options options_;
  PacerClock* clock_;
  double period_ns_;
  int64_t start_ns_ = 0;
  bool started_ = false;
  int64_t first_release_ns_ = 0;
  Summary summary_;
};

}  // namespace mocap::runtime
