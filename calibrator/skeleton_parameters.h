// Step 4 of skeleton calibration (paper section 4): from marker trajectories, their bones, the
// tree of joints and the per-frame joint centres, the parameters of a model::Skeleton the tracker
// can load.
//
// Bone frames. Every bone's frame has its origin at its joint centre with the parent (the root's
// at the centroid of its child joints) and is aligned with the world axes in the rest frame: the
// first frame of the sequence that shows (nearly) everything, normally the T-pose the gym motion
// starts in. The rest pose of the skeleton is therefore the actor's pose in that frame, every
// rest_rotation is the identity, and rest_offset is where the child's joint sits in the parent's
// frame. Per frame, a bone's pose comes from a rigid fit of all points fixed to it: its markers
// and its joint centres (so a bone with two markers and two joints still has an orientation).
//
// Marker offsets and joint offsets are averaged over all frames after RANSAC-style outlier
// removal (the largest consensus set within a tolerance of one sample decides the inliers). Joint
// types come from the observed relative rotations: rotation vectors that stay on a line make a
// hinge, on a plane a universal joint, otherwise a ball joint; the observed range (plus a margin)
// becomes the limits.
#pragma once

#include <string>
#include <vector>

#include "calibrator/marker_sequence.h"
#include "services/base/status.h"
#include "services/model/skeleton.h"

namespace mocap::calibrator {

// A rooted tree over the calibrated bones, with names.
struct BoneTree {
  // Bone order of the output: root first, parents before children.
  std::vector<int> order;
  // parent[b]: parent bone of b, -1 for the root (indices are calibration bone indices).
  std::vector<int> parent;
  // joint_of[b]: index into the joint trajectories of the joint between b and its parent.
  std::vector<int> joint_of;
  std::vector<std::string> names;
};

struct SkeletonParametersOptions {
  // Consensus tolerance of the RANSAC averaging, metres.
  double ransac_tolerance_m = 0.008;
  // Hypotheses tried by the RANSAC averaging.
  int ransac_iterations = 40;
  // Spread of the rotation vectors off the main axis below which a joint is a hinge (relative
  // to the spread along it); off the main plane for a universal joint.
  double hinge_ratio = 0.12;
  // Margin added to both ends of an observed range of motion, radians.
  double limit_margin_rad = 0.35;
  // A joint that rotated less than this is reported as barely moved, radians.
  double min_motion_rad = 0.25;
  // Whether to set joint limits at all (false: every joint unlimited).
  bool set_limits = true;
  // Name of the skeleton and the marker name prefix.
  std::string name = "actor";
  std::string marker_prefix = "m";
};

struct BoneParameters {
  std::string name;
  int markers = 0;
  double length_m = 0;
  v1::JointType joint = v1::JOINT_TYPE_BALL;
  // Largest rotation of the joint away from the rest pose seen in the sequence, radians.
  double motion_rad = 0;
  // RMS residual of the marker offsets (inliers), metres.
  double marker_rms_m = 0;
  // Fraction of marker samples that the RANSAC averaging rejected.
  double outlier_fraction = 0;
};

struct SkeletonParametersSummary {
  int rest_frame = 0;
  std::vector<BoneParameters> bones;  // in output order
  std::vector<std::string> warnings;
};

// `joints[j]` are the world trajectories of joint j (MissingPoint() where unknown);
// `markers_of_bone[b]` the labelled markers of bone b. Model marker k of the output is named
// `<prefix><k>`; `marker_names[m]` receives the model name of labelled marker m (empty: unused).
Result<model::Skeleton> BuildSkeleton(const LabelledSequence& sequence,
                                      const std::vector<std::vector<int>>& markers_of_bone,
                                      const BoneTree& tree,
                                      const std::vector<std::vector<Eigen::Vector3d>>& joints,
                                      const SkeletonParametersOptions& options,
                                      SkeletonParametersSummary* summary,
                                      std::vector<std::string>* marker_names);

// The rest frame: among the first second of the sequence, the earliest frame showing the most
// markers.
int ChooseRestFrame(const LabelledSequence& sequence);

}  // namespace mocap::calibrator
