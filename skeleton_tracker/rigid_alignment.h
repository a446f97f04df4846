// Least-squares rigid alignment of a bone's model markers to observed points (Horn 1987,
// "Closed-form solution of absolute orientation using unit quaternions"): the model alignment
// error of the paper's section 5.3, and the bone pose a hypothesis implies.
//
//   RigidAlignment a = AlignRigid(model_points, observed_points, count);
//   if (a.full_pose) world_from_bone = a.transform;   // a.rms_m is the model alignment error
#pragma once

#include <Eigen/Geometry>

namespace mocap::tracker {

struct RigidAlignment {
  // observed ~= transform * model.
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  // RMS distance between transformed model points and observed points, metres.
  double rms_m = 0;
  // False with fewer than three points or collinear ones: the rotation about their line is then
  // arbitrary.
  bool full_pose = false;
};

// Aligns `count` model points (a bone frame) to `count` observed points (the world). No
// allocation; count >= 1.
RigidAlignment AlignRigid(const Eigen::Vector3d* model, const Eigen::Vector3d* observed, int count);

}  // namespace mocap::tracker
