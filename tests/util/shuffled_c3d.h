// The valid points of every frame of a C3D file, in metres, in a new pseudo-random order per
// frame, with the file slot each came from. In a C3D file a point's slot is an identity; tests of
// the calibrator and the tracker feed points like this so that nothing can lean on it, and keep
// the slots on the side to score against the file's labels.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "services/formats/c3d.h"

namespace mocap::testing {

struct ShuffledFrames {
  std::vector<std::vector<Eigen::Vector3d>> points;
  std::vector<std::vector<int>> slot;  // slot[f][i]: the file slot of points[f][i]
};

inline ShuffledFrames ShuffleFrames(const formats::C3dFile& c3d, uint64_t seed) {
  std::mt19937_64 rng(seed);
  ShuffledFrames out;
  out.points.resize(c3d.frame_count);
  out.slot.resize(c3d.frame_count);
  std::vector<int> order;
  for (int f = 0; f < c3d.frame_count; ++f) {
    order.clear();
    for (int i = 0; i < c3d.point_count; ++i)
      if (c3d.IsValid(f, i)) order.push_back(i);
    std::shuffle(order.begin(), order.end(), rng);
    for (int i : order) {
      out.points[f].push_back(c3d.PositionMetres(f, i));
      out.slot[f].push_back(i);
    }
  }
  return out;
}

}  // namespace mocap::testing
