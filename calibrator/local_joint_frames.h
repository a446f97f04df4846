// A bone the calibration made of a body part that is not quite rigid (a trunk whose spine the
// motion barely bent: the pelvis and the chest one bone) moves its far markers with the spine,
// and a joint solved in the frame of all its markers is pulled by them. A joint belongs to the
// part of the bone next to it. This re-solves each joint of such a bone in the frame of each of
// its two most rigid pieces (complete-linkage halves of its markers by distance std) and keeps
// the fit whose cost is lower. On CMU 01_01 (one trunk bone) the pelvis's piece takes the hips
// and the chest's the right shoulder: thighs 454 and 452 mm instead of 472 and 473 (01.asf: 404
// and 420), a part of the error only (the rest is in the joint fits themselves, see the
// real-data test). The joints that turned about one axis only are then put on that axis
// (one_axis_joints.h), after the last solve that could move them along it.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calibrator/joint_estimation.h"
#include "calibrator/marker_sequence.h"
#include "calibrator/one_axis_joints.h"

namespace mocap::calibrator {

struct LocalJointFramesOptions {
  // Bones with fewer markers are left whole: each piece needs a frame of three.
  int min_markers = 6;
  // A piece's joint replaces the whole bone's when its cost is below this fraction of the
  // whole's. The costs are comparable (the same residuals of the other bone's markers, only the
  // frame differs) and a piece's frame of fewer markers is noisier, so a rigid bone keeps its
  // joints: 1 takes any better fit.
  double min_cost_ratio = 1.0;
  // The joints that turned about one axis only are then placed on it (one_axis_joints.h).
  bool place_one_axis_joints = true;
  OneAxisJointOptions one_axis;
};

struct LocalJointFramesSummary {
  // Joints re-solved in a piece's frame, and their costs before and after (metres).
  int joints_moved = 0;
  std::vector<double> cost_before_m, cost_after_m;
  // Every joint's rotation spreads, those placed on their one axis and their warnings.
  OneAxisJointsSummary one_axis;
};

// `markers_of_bone` indexes the bones of `joints` (bone_a the parent, bone_b the child). Joints
// are replaced in place.
void SolveJointsInLocalFrames(const LabelledSequence& sequence, const Eigen::MatrixXd& stddev,
                              const std::vector<std::vector<int>>& markers_of_bone,
                              const JointEstimationOptions& joint_options,
                              const LocalJointFramesOptions& options,
                              std::vector<JointEstimate>* joints,
                              LocalJointFramesSummary* summary);

}  // namespace mocap::calibrator
