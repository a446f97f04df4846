#include "services/runtime/clock.h"

#include <time.h>

#include <algorithm>
#include <bit>

namespace mocap::runtime {

namespace {
int64_t Read(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}
}  // namespace

int64_t WallTimeNs() { return Read(CLOCK_REALTIME); }
int64_t MonotonicNs() { return Read(CLOCK_MONOTONIC); }

int LatencyHistogram::BucketOf(uint64_t v) {
  if (v < static_cast<uint64_t>(kSub)) return static_cast<int>(v);
  const int octave = 63 - std::countl_zero(v);  // >= kSubBits
  const int shift = octave - kSubBits;
  const int sub = static_cast<int>((v >> shift) & (kSub - 1));
  const int bucket = kSub + shift * kSub + sub;
  return std::min(bucket, kBuckets - 1);
}

int64_t LatencyHistogram::BucketMidpoint(int bucket) {
  if (bucket < kSub) return bucket;
  const int shift = (bucket - kSub) / kSub;
  const int sub = (bucket - kSub) % kSub;
  const int64_t low = static_cast<int64_t>(kSub + sub) << shift;
  const int64_t width = int64_t{1} << shift;
  return low + width / 2;
}

void LatencyHistogram::Add(int64_t latency_ns) {
  if (latency_ns < 0) {
    ++negative_;
    latency_ns = 0;
  }
  ++buckets_[BucketOf(static_cast<uint64_t>(latency_ns))];
  ++count_;
  max_ns_ = std::max(max_ns_, latency_ns);
  sum_ns_ += static_cast<double>(latency_ns);
}

int64_t LatencyHistogram::Percentile(double q) const {
  if (count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  // The smallest value with at least ceil(q * n) samples at or below it (nearest-rank).
  const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(q * static_cast<double>(count_) + 0.999999));
  uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += buckets_[b];
    if (seen >= rank) return std::min(BucketMidpoint(b), max_ns_);
  }
  return max_ns_;
}

void LatencyHistogram::Merge(const LatencyHistogram& other) {
  for (int b = 0; b < kBuckets; ++b) buckets_[b] += other.buckets_[b];
  count_ += other.count_;
  negative_ += other.negative_;
  max_ns_ = std::max(max_ns_, other.max_ns_);
  sum_ns_ += other.sum_ns_;
}

void LatencyHistogram::Reset() { *this = LatencyHistogram(); }

LatencyHistogram::Summary LatencyHistogram::Summarise() const {
  Summary s;
  s.samples = count_;
  s.negative = negative_;
  if (count_ == 0) return s;
  s.p50_ms = static_cast<double>(Percentile(0.50)) * 1e-6;
  s.p99_ms = static_cast<double>(Percentile(0.99)) * 1e-6;
  s.max_ms = static_cast<double>(max_ns_) * 1e-6;
  s.mean_ms = sum_ns_ / static_cast<double>(count_) * 1e-6;
  return s;
}

}  // namespace mocap::runtime
