// The motion of one cluster of markers as a rigid body: a marker shape in a local frame and, per
// frame, the transform that carries it onto the markers seen (least-squares Kabsch/Horn fit on the
// visible subset). Bones with fewer than three markers, or with collinear markers, have no
// orientation of their own: their joints are found with Kirk's distance formulation instead.
#pragma once

#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "calibrator/marker_sequence.h"

namespace mocap::calibrator {

// The rigid transform T minimising sum w_i |T a_i - b_i|^2 (Kabsch, with the reflection fix).
Eigen::Isometry3d FitRigidTransform(std::span<const Eigen::Vector3d> from,
                                    std::span<const Eigen::Vector3d> to);

struct BoneMotion {
  std::vector<int> markers;
  // Marker positions in the local frame (origin at their centroid), one per entry of `markers`.
  std::vector<Eigen::Vector3d> shape;
  // Per frame: world_from_local, valid when at least three non-collinear markers were seen.
  std::vector<Eigen::Isometry3d> world_from_local;
  std::vector<char> valid;
  // RMS distance between the fitted shape and the markers over all valid frames, metres.
  double fit_rms_m = 0;
  // Whether the markers define an orientation (three or more, not on one line).
  bool rigid = false;
};

// Estimates the shape (averaged over the sequence, so missing markers in any one frame do not
// matter) and the per-frame transforms of `markers`.
BoneMotion EstimateBoneMotion(const LabelledSequence& sequence, const std::vector<int>& markers);

}  // namespace mocap::calibrator
