// A small hand-built skeleton for the tracker's unit tests: a pelvis, a chest, a head, two
// three-bone arms and two three-bone legs, every bone with 2-4 markers at irregular places, and
// poses along a smooth motion. Made from model::Skeleton alone, independent of the simulator.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "services/model/skeleton.h"

namespace mocap::tracker::testing {

// The skeleton, named `name`, scaled by `scale` (1 = about 1.75 m tall).
model::Skeleton MakeTestSkeleton(const std::string& name = "actor", double scale = 1.0,
                                 uint64_t seed = 3);

// Smooth joint parameters at time t (seconds): the root walking along X from `start`, arms and
// legs swinging within their limits.
std::vector<double> TestPose(const model::Skeleton& skeleton, double t,
                             const Eigen::Vector3d& start = Eigen::Vector3d(0, 0, 1.0));

// World marker positions of a pose.
std::vector<Eigen::Vector3d> TestMarkers(const model::Skeleton& skeleton,
                                         const std::vector<double>& params);

}  // namespace mocap::tracker::testing
