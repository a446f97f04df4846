// A weak pull of a point parameter towards a target: w (p - target), for Ceres. It fixes what the
// data leave free (a hinge's centre along its axis) without moving what they determine.
#pragma once

#include <Eigen/Core>

namespace mocap::calibrator {

struct PriorResidual {
  PriorResidual(const Eigen::Vector3d& target, double weight) : target_(target), w_(weight) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(w_) * (p[k] - T(target_[k]));
    return true;
  }
  Eigen::Vector3d target_;
  double w_;
};

}  // namespace mocap::calibrator
