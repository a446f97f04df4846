#include "skeleton_tracker/frame_cloud.h"

#include <cmath>
#include <string>

namespace mocap::tracker {

Status FrameCloud::Set(std::span<const Eigen::Vector3d> input, int max_points,
                       double max_coordinate_m) {
  n_ = 0;
  rejected_ = 0;
  if (static_cast<int>(input.size()) > max_points)
    return InvalidArgument("frame has " + std::to_string(input.size()) +
                           " points, more than the tracker's max_points " +
                           std::to_string(max_points));
  if (points_.size() < input.size()) {
    points_.resize(input.size());
    input_index_.resize(input.size());
    owner_.resize(input.size());
    owner_marker_.resize(input.size());
  }
  for (size_t i = 0; i < input.size(); ++i) {
    const Eigen::Vector3d& p = input[i];
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > max_coordinate_m) {
      ++rejected_;
      continue;
    }
    points_[n_] = p;
    input_index_[n_] = static_cast<int>(i);
    owner_[n_] = -1;
    owner_marker_[n_] = -1;
    ++n_;
  }
  const size_t cells = static_cast<size_t>(n_) * n_;
  if (distance_.size() < cells) distance_.resize(cells);
  for (int a = 0; a < n_; ++a) {
    distance_[static_cast<size_t>(a) * n_ + a] = 0;
    for (int b = a + 1; b < n_; ++b) {
      const float d = static_cast<float>((points_[a] - points_[b]).norm());
      distance_[static_cast<size_t>(a) * n_ + b] = d;
      distance_[static_cast<size_t>(b) * n_ + a] = d;
    }
  }
  return Status::Ok();
}

}  // namespace mocap::tracker
