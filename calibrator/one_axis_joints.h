// A ball joint that the motion turned about one axis only (a shoulder swinging the arm forward and
// back in a jump, a hip that only flexed) keeps its child's markers at constant distances from
// every point of that axis: the joint fit (joint_estimation.h) fixes the axis, and where on it the
// centre lands is noise and the weak prior. On CMU 01_01 that put the shoulders about 125 mm
// medial. This finds such joints from the spread of their relative rotations per axis (the square
// roots of the eigenvalues of the rotation vectors' covariance about their mean), keeps those whose
// centre the data leave free along a direction (FreeDirection, the hinge test's measure: a knee
// that also turned a little about its other axes is fixed by them; so is a centre whose move would
// raise the joint's cost more than OneAxisJointOptions::max_cost_ratio) and puts each one
// on its axis the way a limb swings: in the plane, perpendicular to the axis, that holds the
// child's far end (its one child joint, else the centroid of its markers), averaged over every
// frame. The limb then swings in a plane through its own joints, and its length is the distance
// of its far end from the axis. Each joint placed so is warned: "moved about one axis only".
// On 01_01 the shoulders (spreads 19.8 / 4.9 / 3.4 and 16.8 / 2.8 / 2.4 degrees) moved 178 and
// 140 mm laterally into the planes of their elbows: humeri 357 and 368 mm -> 306 and 337 (01.asf
// 281 and 296); since the right elbow is placed on its hinge axis (joint_estimation.h,
// place_leaf_hinges) the right shoulder moves 104 mm, to 20 mm lateral of 01.asf's, humeri 306
// and 337. The studio's gym bodies keep their model joint RMS (5.8, 7.0, 5.0, 5.7, 5.4 mm).
//
// Joints already placed on their axis as hinges (JointEstimate::hinge) are left alone.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibrator/joint_estimation.h"
#include "calibrator/marker_sequence.h"

namespace mocap::calibrator {

struct OneAxisJointOptions {
  // A joint moved about one axis only when its rotation spread about the second axis is below
  // this fraction of the spread about the main axis.
  double max_second_axis_ratio = 0.3;
  // ... and it turned at least this much about its main axis (RMS about the mean, radians): a
  // joint that barely moved is undetermined in every direction, not along one axis.
  double min_main_rotation_rad = 0.15;
  // ... and the data leave its centre free along a direction (FreeDirection in
  // joint_estimation.h: the same bound as JointEstimationOptions::hinge_ratio).
  double max_freedom = 0.5;
  // ... and the move does not raise the spread of the child's markers' distances from the
  // centre (in the parent's frame, the joint's cost) beyond this factor: where the data leave
  // the centre free the spread barely changes along the axis (CMU 01_01's shoulders, moved 104 and
  // 185 mm: 1.5 and 2.15 times), where the turning about the other axes fixes it, it grows (the
  // studio's 40 s right hip: 3.3 times for 96 mm).
  double max_cost_ratio = 2.5;
  // Frames both bones need to have a frame in, for the spreads to be measured.
  int min_frames = 60;
  // Largest move of a centre along its axis, metres (a far end that is itself wrong must not
  // throw the joint out of the body).
  double max_shift_m = 0.2;
};

// One joint measured.
struct OneAxisJoint {
  int bone_a = -1, bone_b = -1;
  // RMS rotation about the mean relative pose along the main, second and third axis, radians.
  Eigen::Vector3d spread_rad = Eigen::Vector3d::Zero();
  // Whether it moved about one axis only, and how far its centre was moved along that axis.
  bool one_axis = false;
  double shift_m = 0;
  // How free the data leave its centre (FreeDirection; -1 when not measured).
  double freedom = -1;
  // The skeleton's names of the child and parent bone, once the calibration has named them
  // (empty for a joint that is not in the skeleton).
  std::string bone, parent;
};

// The warning for a joint placed on its axis; `name` says which joint ("LeftUpperArm to Hips").
std::string OneAxisWarning(const OneAxisJoint& joint, const std::string& name);

struct OneAxisJointsSummary {
  // Every joint with a frame on both sides, in the order of the joints given.
  std::vector<OneAxisJoint> joints;
  int placed = 0;
  std::vector<std::string> warnings;
};

// Measures every joint of `joints` (bone_a the parent, bone_b the child, indices into
// `markers_of_bone`) and moves the centres of those that turned about one axis only, in place
// (world trajectory and centre_in_a / centre_in_b). A bone of fewer than three markers gets its
// frame from its markers and its joint centres.
void PlaceOneAxisJoints(const LabelledSequence& sequence,
                        const std::vector<std::vector<int>>& markers_of_bone,
                        const OneAxisJointOptions& options, std::vector<JointEstimate>* joints,
                        OneAxisJointsSummary* summary);

}  // namespace mocap::calibrator
