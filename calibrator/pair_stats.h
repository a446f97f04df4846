// Running statistics of the distance between two marker tracks over the frames both are seen in,
// for marker labelling (fragment_joining.h, swap_cutting.h): the mean and spread say whether two
// tracks are rigid partners (on one bone), the extremes the range one keeps from the other.
// Tracks that are joined never share a frame, so the statistics of a joined track are the sums of
// its parts (Add); a sample dropped from a track is taken back (Remove).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace mocap::calibrator {

struct PairStats {
  double n = 0, sum = 0, sum2 = 0;
  float min = std::numeric_limits<float>::infinity(), max = -std::numeric_limits<float>::infinity();
  double mean() const { return sum / n; }
  double stddev() const { return std::sqrt(std::max(0.0, sum2 / n - mean() * mean())); }
  void Add(double d) {
    n += 1;
    sum += d;
    sum2 += d * d;
    min = std::min(min, static_cast<float>(d));
    max = std::max(max, static_cast<float>(d));
  }
  // Takes back one distance Add()ed before; the extremes stay (they only widen ranges).
  void Remove(double d) {
    n -= 1;
    sum -= d;
    sum2 -= d * d;
  }
  void Add(const PairStats& o) {
    n += o.n;
    sum += o.sum;
    sum2 += o.sum2;
    min = std::min(min, o.min);
    max = std::max(max, o.max);
  }
};

}  // namespace mocap::calibrator
