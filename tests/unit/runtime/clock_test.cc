// LatencyHistogram against exact order statistics of the same samples.
#include "services/runtime/clock.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace mocap::runtime {
namespace {

int64_t ExactPercentile(std::vector<int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  const size_t rank = std::max<size_t>(1, static_cast<size_t>(std::ceil(q * v.size())));
  return v[rank - 1];
}

TEST(RuntimeClock, PercentilesWithinOnePercentOfExact) {
  std::mt19937_64 rng(7);
  // Log-normal around 200 us, with a tail: the shape of real bus latencies.
  std::lognormal_distribution<double> dist(std::log(200'000.0), 0.8);
  std::vector<int64_t> samples;
  LatencyHistogram h;
  for (int i = 0; i < 100'000; ++i) {
    const int64_t v = static_cast<int64_t>(dist(rng));
    samples.push_back(v);
    h.Add(v);
  }
  for (double q : {0.01, 0.5, 0.9, 0.99, 0.999}) {
    const double exact = static_cast<double>(ExactPercentile(samples, q));
    EXPECT_NEAR(static_cast<double>(h.Percentile(q)), exact, 0.01 * exact) << "q=" << q;
  }
  EXPECT_EQ(h.max_ns(), *std::max_element(samples.begin(), samples.end()));
  EXPECT_EQ(h.count(), samples.size());
  const auto s = h.Summarise();
  EXPECT_NEAR(s.p50_ms, ExactPercentile(samples, 0.5) * 1e-6, 0.01 * s.p50_ms);
  EXPECT_DOUBLE_EQ(s.max_ms, static_cast<double>(h.max_ns()) * 1e-6);
}

TEST(RuntimeClock, SmallValuesAreExact) {
  LatencyHistogram h;
  for (int v = 1; v <= 10; ++v) h.Add(v);
  EXPECT_EQ(h.Percentile(0.5), 5);
  EXPECT_EQ(h.Percentile(1.0), 10);
  EXPECT_EQ(h.Percentile(0.0), 1);
}

TEST(RuntimeClock, EmptyNegativeMergeReset) {
  LatencyHistogram h;
  EXPECT_EQ(h.Percentile(0.5), 0);
  EXPECT_EQ(h.Summarise().samples, 0u);
  h.Add(-5);  // a remote clock ahead of ours
  EXPECT_EQ(h.Summarise().negative, 1u);
  EXPECT_EQ(h.Percentile(0.5), 0);
  LatencyHistogram other;
  other.Add(1'000'000);
  h.Merge(other);
  EXPECT_EQ(h.count(), 2u);
  EXPECT_EQ(h.max_ns(), 1'000'000);
  h.Reset();
  EXPECT_EQ(h.count(), 0u);
  h.Add(int64_t{1} << 50);  // beyond the last octave: clamped, max still exact
  EXPECT_EQ(h.max_ns(), int64_t{1} << 50);
  EXPECT_LE(h.Percentile(1.0), int64_t{1} << 50);
}

TEST(RuntimeClock, ClocksAdvance) {
  const int64_t w0 = WallTimeNs(), m0 = MonotonicNs();
  EXPECT_GT(w0, 1'600'000'000'000'000'000);  // after 2020
  int64_t m1 = m0;
  while (m1 == m0) m1 = MonotonicNs();
  EXPECT_GT(m1, m0);
}

}  // namespace
}  // namespace mocap::runtime
