// A joint centre carried by a rigid bone whose frame the soft tissue turns, against the distances
// to the markers of a bone too sparse for a frame of its own (a foot's three markers and a shin's
// two).
//
// Solved with the rigid bone's fitted frame taken as exact (joint_estimation.h), the frame's own
// noise, a turn about its markers' centroid (three markers a hand's breadth apart, 2 mm of
// wobble each: some 0.02-0.04 rad), reads as motion of the joint, and the centre is pulled towards
// that centroid: errors in the variables. On the studio's 90 s gym motion that left the ankles
// 3-6 mm off, distal and lateral, towards the foot's markers, whatever the motion's length. Here
// each frame's pose of the rigid bone is free about its fit, held there by the bone's own
// markers with the same weight as the distances: the centre and distances that best explain every
// marker under equal noise on each. The correction is kept only along the directions where it
// is known better than one frame's fit knows the bone's origin (SolveJointWithFrameNoise). A joint
// that barely turns is beyond it: on a foot turning 0.01 rad the solve stays 45 mm off, towards
// the foot's markers, as sure of itself as on a turning one (BENCHMARKS.md).
#pragma once

#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/joint_estimation.h"
#include "calibrator/marker_sequence.h"

namespace mocap::calibrator {

struct FrameNoiseJoint {
  // The centre in the rigid bone's local frame, and its distance to each marker of the sparse one.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<double> radius;
  // The centre's covariance (local frame, m^2), every frame's pose eliminated.
  Eigen::Matrix3d centre_covariance = Eigen::Matrix3d::Zero();
  // Frames that entered the solve.
  int frames_used = 0;
  bool converged = false;
};

// Starts from `centre` and `radius` (a solution with the frames taken as exact) and solves on
// `frames` where the rigid bone's frame is valid and a sparse marker is seen.
FrameNoiseJoint SolveJointWithFrameNoise(const LabelledSequence& sequence,
                                         const BoneMotion& rigid, const BoneMotion& sparse,
                                         const std::vector<int>& frames,
                                         const Eigen::Vector3d& centre,
                                         const std::vector<double>& radius,
                                         const JointEstimationOptions& options);

}  // namespace mocap::calibrator
