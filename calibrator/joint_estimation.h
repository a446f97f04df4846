// Step 3 of skeleton calibration (paper section 4): the joints between bones, and from them the
// skeleton's structure.
//
// A joint between bones a and b is a point that stays put relative to both. Two formulations,
// combined per side of the joint:
//  - a side with an orientation (>= 3 non-collinear markers, bone_motion.h): the joint is a
//    constant point c in that bone's local frame, seen in the world at T(t) c (the "constant in
//    both frames" formulation of O'Brien et al. 2000 and Silaghi et al. 1998);
//  - a side with one or two markers: Kirk et al. 2005: the joint stays at a constant distance r_i
//    from each marker i, residual |p(t) - x_i(t)| - r_i with a free joint position p(t) per frame.
// Residuals: rigid/rigid T_a c_a - T_b c_b; rigid/Kirk |T_a c_a - x_i| - r_i; Kirk/Kirk
// |p(t) - x_i(t)| - r_i over the markers of both bones (needs >= 3 markers in all). A weak prior
// towards the point between the two bones fixes the free direction of a hinge (any point on its
// axis fits) and keeps Kirk's cost from escaping to infinity.
//
// The structure (GrowStructure, used by the calibrator): grown Prim-style from the best-determined
// bone, each step the cheapest joint on ~20 frames chosen to span the pair's relative motion, a
// bone of one or two markers given a frame by its joint centre (a virtual marker) so that it can
// be a parent; each joint then solved over all frames with Ceres (Huber loss), initialised from
// the samples. A leaf joint between a rigid bone and a sparse one (an ankle, a wrist) is then
// solved again with the rigid bone's frame noise (frame_noise_joint.h). FindStructure is the plain
// minimum spanning tree over all pairs' costs.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/marker_sequence.h"

namespace mocap::calibrator {

struct JointEstimationOptions {
  // Frames sampled for the structure search (stratified pseudo-random).
  int sample_frames = 20;
  uint64_t seed = 20050620;
  // Scale of the Huber loss of the all-frame solve, metres.
  double huber_m = 0.01;
  // Weight of the prior towards the point between the bones, relative to the data.
  double prior_weight = 0.003;
  int max_iterations = 60;
  // Use every `frame_stride`-th frame to estimate the joint's constants in the all-frame solve;
  // the per-frame joint positions are still produced for every frame.
  int frame_stride = 1;
  // The all-frame solve of a joint with a rigid side leaves out the frames where the joint rests
  // (soft tissue turning a resting bone's frame pulls the centre towards that frame's origin):
  // those whose relative pose is nearer to the median one than this fraction of the joint's
  // range (95th percentile); 0 keeps every frame. Measured on the studio's gym (2 mm wobble):
  // joint RMS 5.8-8.2 mm with every frame, see calibrator_test.cc for today's figures.
  double rest_range_fraction = 0.2;
  // ... but never fewer frames than this.
  int min_moving_frames = 120;
  // Relative motion (RMS, metres) a one- or two-marker bone's markers must show in the parent's
  // frame for their sphere fit to count at full weight; below it the cost grows quadratically.
  double min_relative_motion_m = 0.015;
  // A joint is a hinge, and its centre is placed on the limb line (GrowStructure), when the
  // data leave the centre free along one direction: the child's markers, seen from the parent,
  // keep their distances to every point of that line. `hinge_ratio` bounds how much less that
  // direction is determined than the next (the square root of their Gauss-Newton eigenvalues;
  // soft tissue keeps it above zero: 0.15-0.43 for the studio's knees and elbows with 2 mm
  // wobble, 0.36-0.73 for its hips).
  double hinge_ratio = 0.5;
  // ... and the free direction must be the joint's main rotation axis within this angle
  // (radians): a ball joint that mostly swung about one axis may be weak along another (the
  // studio's knees and elbows: within 0.22; its hips: 0.7 or more).
  double hinge_axis_tolerance_rad = 0.3;
  // A frame places a hinge centre on its axis by the limb line P-D (the neighbouring joints)
  // only when the line is this far from parallel to the axis (sin^2 of their angle).
  double min_hinge_line_angle_sin2 = 0.25;
  // Whether a hinge whose child has no joint of its own (a forearm without a hand) is placed on
  // its axis too, by the line from its parent joint to the child's markers' centroid, where that
  // centroid is on the limb's long axis: seen along the hinge axis, every child marker within
  // `max_leaf_marker_angle_rad` of the centroid's direction, and the centroid farther from the
  // axis than the markers spread about it (a forearm's, not a foot's: its heel lies behind the
  // ankle's axis). Without it the fit's prior leaves such an elbow at its lateral epicondyle
  // marker when every upper-arm marker is lateral (CMU 01_01).
  bool place_leaf_hinges = true;
  double max_leaf_marker_angle_rad = 0.785;
  // Largest move of a hinge centre along its axis, metres.
  double max_hinge_shift_m = 0.12;
  // Whether a rigid leaf bone attached to a bone of one or two markers (a foot to a shin)
  // carries the joint centre in its own frame, solved against the parent's own markers, rather
  // than in the parent's frame built from earlier joint centres (GrowStructure).
  bool child_carries_joint = true;
};

// The joint between bones a and b.
struct JointEstimate {
  int bone_a = -1, bone_b = -1;
  // The joint centre in the local frame of a side that is rigid (bone_motion.h).
  Eigen::Vector3d centre_in_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre_in_b = Eigen::Vector3d::Zero();
  // Distance from the joint to each marker of a side that is not rigid (Kirk), metres.
  std::vector<double> radius_a, radius_b;
  // RMS of the residuals, metres: the joint cost.
  double cost_m = 0;
  // Frames that constrained the solve.
  int frames_used = 0;
  // Whether the pair can have a joint at all (enough markers, frames seen together).
  bool feasible = false;
  // RMS rotation of the joint (radians) when both sides have a frame, else -1.
  double rotation_rad = -1;
  // Whether the joint is a hinge whose centre was placed on its axis by the limb's line.
  bool hinge = false;
  // Per frame: the joint centre in the world, MissingPoint() where it is undetermined.
  std::vector<Eigen::Vector3d> world;
};

// Solves the joint between `a` and `b` on `frames` (constants only, no per-frame output). When
// `initial` is given it starts from there.
JointEstimate SolveJoint(const LabelledSequence& sequence, const BoneMotion& a, const BoneMotion& b,
                         const std::vector<int>& frames, const JointEstimationOptions& options,
                         const JointEstimate* initial = nullptr);

// Solves over every frame (initialised from `initial`, the sample solution), and fills `world`.
JointEstimate SolveJointAllFrames(const LabelledSequence& sequence, const BoneMotion& a,
                                  const BoneMotion& b, const JointEstimationOptions& options,
                                  const JointEstimate& initial);

// The direction in which the data leave a joint centre free, seen from the parent's frame: the
// child's markers keep their distances to every point of a hinge's axis. Returns sqrt(smallest /
// middle eigenvalue) of the Gauss-Newton matrix of those distances' variances about `centre` (the
// parent's frame), `axis` that direction; -1 with too few frames.
double FreeDirection(const LabelledSequence& sequence, const BoneMotion& parent,
                     const std::vector<int>& child_markers, const Eigen::Vector3d& centre,
                     Eigen::Vector3d* axis);

// Stratified pseudo-random frames where many markers are seen: one per equal slice of the
// sequence.
std::vector<int> SampleFrames(const LabelledSequence& sequence, int count, uint64_t seed);

struct SkeletonStructure {
  // Edges (bone a, bone b) of the minimum spanning tree, with their sample solutions.
  std::vector<JointEstimate> joints;
  // cost[a][b]: the joint cost of every pair on the samples (metres; +inf when infeasible).
  std::vector<std::vector<double>> cost;
};

// The structure grown Prim-style from the best-determined bone (rigid, most markers): at each
// step the lowest-cost joint between a bone in the tree (which has a frame) and one outside,
// where the outside bone is rigid too or has its markers at constant distances from a point
// fixed in the inside bone (a sphere fit, weighted by how far the markers sweep). The joint is
// then solved over all frames, and a bone with one or two markers gets a frame from them plus
// the joint centre, so that it can be a parent in turn. Bones whose best joint costs more than
// `max_cost_m` stay out. A hinge (the child's markers leave the centre free along the main
// rotation axis) has its centre put where its axis passes the line between its neighbouring
// joints (the plane the limb bends in; for a child without a joint of its own whose markers'
// centroid is on the limb's long axis, its parent joint and that centroid), averaged over every
// frame. A rigid leaf on a bone of one or two markers (a foot on a
// shin) carries its joint in its own frame, fitted to the parent's own markers.
struct GrownStructure {
  int root = -1;
  // In the order attached: bone_a is in the tree (the parent), bone_b the bone attached; every
  // one solved over all frames (`world` filled).
  std::vector<JointEstimate> joints;
  // The sample cost (weighted) that chose each joint, metres.
  std::vector<double> sample_costs;
  // Bones no acceptable joint attached.
  std::vector<int> unattached;
  // cost[a][b] of every pair evaluated (+inf otherwise), metres.
  std::vector<std::vector<double>> cost;
};
GrownStructure GrowStructure(const LabelledSequence& sequence,
                             const std::vector<BoneMotion>& bones,
                             const JointEstimationOptions& options, double max_cost_m);

// Pairwise costs on the sampled frames and their minimum spanning tree (Prim). Bones that
// cannot be joined to any other stay out of the tree (`joints` then has fewer than n-1 edges).
SkeletonStructure FindStructure(const LabelledSequence& sequence,
                                const std::vector<BoneMotion>& bones,
                                const JointEstimationOptions& options);

}  // namespace mocap::calibrator
