#include "services/runtime/frame_pacer.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "services/runtime/clock.h"
#include "services/runtime/service.h"

namespace mocap::runtime {

int64_t SleepingClock::NowNs() { return MonotonicNs(); }

bool SleepingClock::Wait(int64_t ns) {
  if (ns <= 0) return true;
  timespec t{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  ::nanosleep(&t, nullptr);
  return true;
}

int64_t ServiceClock::NowNs() { return MonotonicNs(); }

bool ServiceClock::Wait(int64_t ns) {
  return service_.Poll(std::chrono::nanoseconds(std::max<int64_t>(0, ns)));
}

Status FramePacer::Options::Validate() const {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    return InvalidArgument("frame pacer: rate " + std::to_string(rate_hz) + " Hz is not a positive rate");
  if (!(speed > 0) || !std::isfinite(speed))
    return InvalidArgument("frame pacer: speed " + std::to_string(speed) + " is not a positive factor");
  if (!(late_after_periods >= 0) || !std::isfinite(late_after_periods))
    return InvalidArgument("frame pacer: late_after_periods " + std::to_string(late_after_periods) +
                           " must be >= 0");
  return Status::Ok();
}

FramePacer::FramePacer(Options options, PacerClock* clock)
    : options_(options), clock_(clock), period_ns_(1e9 / (options.rate_hz * options.speed)) {}

void FramePacer::Start() {
  start_ns_ = clock_->NowNs();
  started_ = true;
  summary_ = {};
}

int64_t FramePacer::DueNs(int64_t frame) const {
  // From the frame index, not by adding a rounded period: no error accumulates over a long run.
  return start_ns_ + std::llround(static_cast<double>(frame) * period_ns_);
}

std::optional<int64_t> FramePacer::NextFrame() {
  if (!started_) Start();
  const int64_t frame = summary_.frames;
  const int64_t due = DueNs(frame);
  // The clock waits at least once per frame, so a service answers its control socket and sees
  // a stop even while a late producer never has to wait.
  for (;;) {
    const int64_t left = due - clock_->NowNs();
    if (!clock_->Wait(std::max<int64_t>(0, left))) return std::nullopt;
    if (left <= 0) break;
  }
  const int64_t now = clock_->NowNs();
  const int64_t lateness = now - due;
  if (static_cast<double>(lateness) > options_.late_after_periods * period_ns_) ++summary_.late;
  summary_.max_lateness_ns = std::max(summary_.max_lateness_ns, lateness);
  if (frame == 0) first_release_ns_ = now;
  ++summary_.frames;
  summary_.elapsed_s = static_cast<double>(now - start_ns_) * 1e-9;
  const double since_first_s = static_cast<double>(now - first_release_ns_) * 1e-9;
  summary_.rate_hz = since_first_s > 0 ? static_cast<double>(summary_.frames - 1) / since_first_s : 0.0;
  return frame;
}

}  // namespace mocap::runtime
