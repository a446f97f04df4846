// Clocks and latency distributions.
//
// Every time on the bus is int64 nanoseconds. Wall time (since the Unix epoch) is what crosses
// process and host boundaries: capture and publish times in a Header. Monotonic time never jumps
// and is what deadlines, rates and intervals inside one process are measured with.
//
// LatencyHistogram collects latencies without allocating (a fixed log-linear bucket array, about
// 0.8% relative error) and answers p50/p99/max; the subscriber statistics, the service heartbeat
// and `mocap-bus latency` all use it, so every tool reports latency the same way.
//
//   LatencyHistogram latency;
//   latency.Add(WallTimeNs() - frame.header().capture_time_ns());
//   LatencyHistogram::Summary s = latency.Summarise();   // s.p50_ms, s.p99_ms, s.max_ms
#pragma once

#include <array>
#include <cstdint>

namespace mocap::runtime {

// Nanoseconds since the Unix epoch (CLOCK_REALTIME); comparable across hosts as far as their
// clocks are synchronised (NTP/PTP).
int64_t WallTimeNs();

// Nanoseconds since an arbitrary start (CLOCK_MONOTONIC); for durations inside one process.
int64_t MonotonicNs();

class LatencyHistogram {
 public:
  struct Summary {
    uint64_t samples = 0;
    // Samples below zero (clock skew between hosts); they are counted as 0 in the percentiles.
    uint64_t negative = 0;
    double p50_ms = 0;
    double p99_ms = 0;
    double max_ms = 0;
    double mean_ms = 0;
  };

  // Records one latency in nanoseconds. Allocation-free.
  void Add(int64_t latency_ns);
  // The value below which a fraction `q` (0..1) of the samples lie, in nanoseconds; 0 when empty.
  int64_t Percentile(double q) const;
  void Merge(const LatencyHistogram& other);
  void Reset();

  uint64_t count() const { return count_; }
  int64_t max_ns() const { return max_ns_; }
  Summary Summarise() const;

 private:
  // 64 sub-buckets per power of two: values below 64 ns are exact, above that a bucket spans
  // 1/64 of its octave. 42 octaves reach 73 minutes; anything larger lands in the last bucket.
  static constexpr int kSubBits = 6;
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kOctaves = 42;
  static constexpr int kBuckets = kSub + (kOctaves - kSubBits) * kSub;
  static int BucketOf(uint64_t v);
  static int64_t BucketMidpoint(int bucket);

  std::array<uint64_t, kBuckets> buckets_{};
  uint64_t count_ = 0;
  uint64_t negative_ = 0;
  int64_t max_ns_ = 0;
  double sum_ns_ = 0;
};

}  // namespace mocap::runtime
