// The frame pacer against a clock the test drives (exact due times, a slow producer, a stop)
// and against the real monotonic clock (the rate it keeps over a few hundred frames).
#include "services/runtime/frame_pacer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "services/runtime/clock.h"

namespace mocap::runtime {
namespace {

// Time moves only when the pacer waits (by what it asks plus an overshoot, as a real sleep
// wakes late) or when the test spends it as the producer's work.
class FakeClock : public PacerClock {
 public:
  int64_t NowNs() override { return now_ns; }
  bool Wait(int64_t ns) override {
    ++waits;
    if (stop_after_waits >= 0 && waits > stop_after_waits) return false;
    now_ns += ns;
    if (ns > 0 && max_overshoot_ns > 0)
      now_ns += std::uniform_int_distribution<int64_t>(0, max_overshoot_ns)(random);
    return true;
  }
  int64_t now_ns = 1'000'000'000;
  int64_t max_overshoot_ns = 0;
  int64_t waits = 0;
  int64_t stop_after_waits = -1;
  std::mt19937_64 random{3};
};

TEST(FramePacer, ReleasesEveryFrameAtItsDueTimeAndKeepsTheRate) {
  FakeClock clock;
  clock.max_overshoot_ns = 2'000'000;  // wakes up to 2 ms late, a quarter of a period
  FramePacer pacer({.rate_hz = 120, .speed = 1}, &clock);
  pacer.Start();
  const int64_t start = clock.now_ns;
  std::vector<int64_t> released;
  for (int k = 0; k < 300; ++k) {
    const std::optional<int64_t> frame = pacer.NextFrame();
    ASSERT_TRUE(frame.has_value());
    ASSERT_EQ(*frame, k);
    released.push_back(clock.now_ns);
    clock.now_ns += 1'000'000;  // the producer's work: 1 ms per frame
  }
  for (int k = 0; k < 300; ++k) {
    const int64_t due = start + std::llround(k * 1e9 / 120);
    ASSERT_EQ(pacer.DueNs(k), due);
    EXPECT_GE(released[k], due) << "frame " << k << " released early";
    EXPECT_LE(released[k], due + 2'000'000) << "frame " << k;
  }
  const FramePacer::Summary& s = pacer.summary();
  EXPECT_EQ(s.frames, 300);
  EXPECT_EQ(s.late, 0);
  EXPECT_LE(s.max_lateness_ns, 2'000'000);
  EXPECT_NEAR(s.rate_hz, 120, 0.01 * 120);
  EXPECT_NEAR(s.elapsed_s, 299 / 120.0, 0.003);
}

TEST(FramePacer, SpeedScalesTheRateWithoutDrift) {
  FakeClock clock;
  FramePacer pacer({.rate_hz = 100, .speed = 2.5}, &clock);
  EXPECT_DOUBLE_EQ(pacer.period_s(), 1 / 250.0);
  pacer.Start();
  const int64_t start = clock.now_ns;
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(pacer.NextFrame(), k);
  // 999 periods of exactly 4 ms: the schedule is computed from the index, not summed.
  EXPECT_EQ(clock.now_ns - start, int64_t{999} * 4'000'000);
  EXPECT_NEAR(pacer.summary().rate_hz, 250, 1e-9);
  // A rate whose period is not a whole number of nanoseconds does not drift either.
  FakeClock other;
  FramePacer odd({.rate_hz = 120, .speed = 1}, &other);
  odd.Start();
  for (int k = 0; k < 1201; ++k) ASSERT_TRUE(odd.NextFrame().has_value());
  EXPECT_EQ(odd.DueNs(1200) - odd.DueNs(0), 10'000'000'000);
}

TEST(FramePacer, CountsLateFramesOfASlowProducer) {
  // Each frame costs 1.5 periods: frame k goes out at 1.5 k periods, 0.5 k periods behind; it is
  // late once that exceeds one period, i.e. from frame 3 on.
  FakeClock clock;
  FramePacer pacer({.rate_hz = 200, .speed = 1}, &clock);
  pacer.Start();
  const int64_t period = 5'000'000;
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(pacer.NextFrame(), k);
    clock.now_ns += period * 3 / 2;
  }
  const FramePacer::Summary& s = pacer.summary();
  EXPECT_EQ(s.late, 297);
  EXPECT_EQ(s.max_lateness_ns, 299 * period / 2);
  EXPECT_NEAR(s.rate_hz, 200 / 1.5, 0.01 * 200 / 1.5);
}

TEST(FramePacer, CatchesUpAfterAStallAndKeepsTheAverageRate) {
  // Frame 10 costs 5 periods; frames 11.. go out at once until the schedule is met again.
  FakeClock clock;
  FramePacer pacer({.rate_hz = 100, .speed = 1, .late_after_periods = 1}, &clock);
  pacer.Start();
  const int64_t period = 10'000'000;
  std::vector<int64_t> released;
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(pacer.NextFrame(), k);
    released.push_back(clock.now_ns);
    if (k == 10) clock.now_ns += 5 * period;
  }
  // 4, 3 and 2 periods behind are late; 1 period behind is not (the threshold is exclusive).
  EXPECT_EQ(pacer.summary().late, 3);
  EXPECT_EQ(released[11], released[15]);
  EXPECT_EQ(released[16] - released[15], period);
  EXPECT_NEAR(pacer.summary().rate_hz, 100, 0.01 * 100);
}

TEST(FramePacer, WaitsOncePerFrameEvenWhenLateAndStopsWhenTheClockSaysSo) {
  FakeClock clock;
  FramePacer pacer({.rate_hz = 100, .speed = 1}, &clock);
  pacer.Start();
  clock.now_ns += 1'000'000'000;  // a second behind: 100 frames are due at once
  for (int k = 0; k < 50; ++k) ASSERT_EQ(pacer.NextFrame(), k);
  // A service is polled (control socket, signals) before every frame, due or not.
  EXPECT_EQ(clock.waits, 50);
  clock.stop_after_waits = clock.waits;
  EXPECT_EQ(pacer.NextFrame(), std::nullopt);
  EXPECT_EQ(pacer.frames(), 50) << "no frame is handed out once stopped";
}

TEST(FramePacer, StartOverBeginsAtFrameZero) {
  FakeClock clock;
  FramePacer pacer({.rate_hz = 50, .speed = 1}, &clock);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(pacer.NextFrame(), k);  // starts by itself
  clock.now_ns += 123'456;
  pacer.Start();
  EXPECT_EQ(pacer.DueNs(0), clock.now_ns);
  EXPECT_EQ(pacer.NextFrame(), 0);
  EXPECT_EQ(pacer.summary().frames, 1);
}

TEST(FramePacer, ValidateNamesTheBadField) {
  EXPECT_TRUE(FramePacer::Options{}.Validate().ok());
  const Status rate = FramePacer::Options{.rate_hz = 0}.Validate();
  EXPECT_FALSE(rate.ok());
  EXPECT_NE(rate.message().find("rate"), std::string::npos) << rate.message();
  const Status speed = FramePacer::Options{.rate_hz = 120, .speed = std::nan("")}.Validate();
  EXPECT_FALSE(speed.ok());
  EXPECT_NE(speed.message().find("speed"), std::string::npos) << speed.message();
  const Status late = FramePacer::Options{.late_after_periods = -1}.Validate();
  EXPECT_FALSE(late.ok());
  EXPECT_NE(late.message().find("late_after_periods"), std::string::npos) << late.message();
}

// The real clock: the slope of release time against frame index over 400 frames is the rate a
// consumer sees; a sleep that wakes late now and then moves it little, since each due time is
// absolute.
TEST(FramePacer, KeepsTheRateWithinOnePercentOnTheRealClock) {
  SleepingClock clock;
  FramePacer pacer({.rate_hz = 250, .speed = 2}, &clock);  // 500 Hz: 0.8 s
  const int n = 400;
  std::vector<double> t(n);
  pacer.Start();
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(pacer.NextFrame(), k);
    t[k] = static_cast<double>(MonotonicNs()) * 1e-9;
  }
  double mean_k = (n - 1) / 2.0, mean_t = 0;
  for (double x : t) mean_t += x / n;
  double sxy = 0, sxx = 0;
  for (int k = 0; k < n; ++k) {
    sxy += (k - mean_k) * (t[k] - mean_t);
    sxx += (k - mean_k) * (k - mean_k);
  }
  const double rate = sxx / sxy;
  std::cout << "real clock: " << rate << " Hz by regression, " << pacer.summary().rate_hz
            << " Hz first to last, " << pacer.summary().late << " late, max lateness "
            << pacer.summary().max_lateness_ns * 1e-6 << " ms\n";
  EXPECT_NEAR(rate, 500, 0.01 * 500);
  // Never early: each frame waits for its due time.
  EXPECT_GE(pacer.summary().max_lateness_ns, 0);
}

}  // namespace
}  // namespace mocap::runtime
