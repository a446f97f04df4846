// One frame's point cloud as every actor's tracking sees it: the valid points (finite, in range),
// their Euclidean distance matrix, computed once per frame and shared by all actors (paper 5.3),
// and which actor has claimed which point so far.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "services/base/status.h"

namespace mocap::tracker {

class FrameCloud {
 public:
  // Takes the frame: keeps finite points with every coordinate below max_coordinate_m, computes
  // the distance matrix and clears the claims. Allocates only when the frame is larger than any
  // before it. Error when more than max_points points are given.
  Status Set(std::span<const Eigen::Vector3d> input, int max_points, double max_coordinate_m);

  int size() const { return n_; }
  const Eigen::Vector3d& point(int p) const { return points_[p]; }
  // Index of valid point p in the input frame.
  int input_index(int p) const { return input_index_[p]; }
  float Distance(int a, int b) const { return distance_[static_cast<size_t>(a) * n_ + b]; }
  // Points given that were not finite or out of range.
  int rejected() const { return rejected_; }

  // The actor (and its model marker, -1 while only a hypothesis holds it) that owns point p, -1
  // when free.
  int owner(int p) const { return owner_[p]; }
  int owner_marker(int p) const { return owner_marker_[p]; }
  void Claim(int p, int actor, int marker) {
    owner_[p] = actor;
    owner_marker_[p] = marker;
  }
  void Release(int p) {
    owner_[p] = -1;
    owner_marker_[p] = -1;
  }

 private:
  int n_ = 0;
  int rejected_ = 0;
  std::vector<Eigen::Vector3d> points_;
  std::vector<int> input_index_;
  std::vector<float> distance_;
  std::vector<int> owner_, owner_marker_;
};

}  // namespace mocap::tracker
