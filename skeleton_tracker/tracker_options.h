// Options of the skeleton tracker, with the defaults it is tested with, and the hypothesis type
// that the stages pass along (a rigid clique of one bone matched to observed points).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>

#include "services/base/status.h"
#include "services/model/marker_distance_tables.h"

namespace mocap::tracker {

// Markers per bone the clique search handles; extra markers on a bone still get labelled by the
// posture fit, they just take no part in the bone's clique.
inline constexpr int kMaxBoneMarkers = 16;

struct TrackerOptions {
  // Standard deviation of an observed distance between two markers of one bone, metres: marker
  // noise plus soft-tissue motion. Sets the correlation scores (paper 5.3) and the clique edges.
  double sigma_m = 0.004;
  // Two distances are equal when they differ by less than epsilon_sigmas * sigma_m (the paper's
  // epsilon in |d_i - d_j| < epsilon).
  double epsilon_sigmas = 3.0;
  // t of the accumulated-score threshold T_n = t (n - 1), in [0.5, 1].
  double accumulated_score_t = 0.5;
  // n of T_n is the bone's marker count capped at this, so that a bone with some markers
  // occluded still passes the elimination.
  int threshold_markers = 3;
  // Largest model alignment error (RMS after rigid alignment) of a hypothesis, metres.
  double max_alignment_rms_m = 0.012;
  // Radius around a predicted marker searched for it, metres; grows by gate_growth_m for every
  // frame the bone went unseen, up to max_gate_m.
  double gate_m = 0.05;
  double gate_growth_m = 0.01;
  double max_gate_m = 0.5;
  // Hypotheses kept per bone while tracking, and while searching the whole volume.
  int max_hypotheses = 6;
  int max_hypotheses_initialising = 12;
  // A full-pose hypothesis turned further than this from the predicted bone is pruned, radians.
  double prune_rotation_rad = 0.9;
  // Tolerance added to the distance-range tables (calibration error, skin motion), metres.
  double range_tolerance_m = 0.015;
  // Largest gap between the joint centre as a parent hypothesis and as a child hypothesis place
  // it, metres.
  double joint_tolerance_m = 0.04;
  // A hypothesis this far (RMS, metres) from the prediction re-poses its bone before the fit, and
  // an occluded chain above it is filled in by inverse kinematics.
  double stale_prediction_m = 0.012;
  // After the fit, a model marker takes the nearest free point within this distance, metres.
  double label_radius_m = 0.02;
  // A label whose residual after the fit exceeds this is dropped, metres.
  double reject_radius_m = 0.025;
  // Per-bone re-acquisition: a bone with unlabelled markers whose joint centre is known (its
  // parent is posed by labelled markers) takes free points whose distance to that joint centre
  // matches the model within reach_shell_m, metres, whatever the prediction says; a bone with a
  // single marker takes one only within reach_single_marker_m of where the fit puts it.
  double reach_shell_m = 0.03;
  double reach_single_marker_m = 0.08;
  // Double exponential smoothing weight of a new measurement (LaViola 2003), in (0, 1).
  double smoothing_alpha = 0.7;
  // Gauss-Newton / Levenberg-Marquardt iterations of the posture fit.
  int fit_iterations = 4;
  // Weight of the prior towards the predicted pose: a joint rotated one radian off its prediction
  // costs as much as a marker this far off (metres per radian); the root translation likewise
  // (metres per metre).
  double prior_m_per_rad = 0.002;
  double prior_translation = 0.01;
  // Iterations of the selectively damped least squares inverse kinematics (Buss and Kim 2005).
  int ik_iterations = 30;
  // An actor is tracked in a frame with at least this many labelled markers and an alignment
  // RMS no larger than max_tracking_rms_m.
  int min_labelled_markers = 4;
  double max_tracking_rms_m = 0.02;
  // Frames with more points are refused with an error (bounds the work per frame).
  int max_points = 4096;
  // Coordinates beyond this magnitude (metres) are treated like NaN: not a marker.
  double max_coordinate_m = 1000;
  // Tolerances per bone and per marker from how far from rigid the calibrator measured them
  // (BoneDef::fit_rms_m, MarkerDef::spread_m; 0 = unknown and the fixed tolerances above hold).
  // Each is the larger of the fixed tolerance and this many times the measure, so a rigid bone
  // keeps the tight tolerances that keep ghosts out and a fleshy one gets what it needs:
  // the bone's sigma (clique scores and edges), its largest alignment RMS, the range tolerance
  // across a joint (times the sum of both bones' RMS), a marker's label and reject radius, and
  // the actor's largest tracking RMS (times the RMS over all its markers).
  double spread_sigma = 0.6;
  double spread_alignment = 1.8;
  double spread_range = 1.5;
  double spread_label = 4.0;
  double spread_reject = 4.5;
  double spread_tracking = 2.5;
  // A marker with a measured spread also takes the nearest free point within this many times its
  // spread when that point is unambiguous (the next free point at least twice as far, no other
  // unlabelled marker of the actor nearer): a shoulder marker sits on the shoulder blade, not on
  // the upper arm it is modelled on, and moves 5-7 cm from its offset as the arm rises. Its
  // reject radius is not widened with it: a label that the refit leaves beyond the marker's
  // reject radius goes (a wide reject radius kept a shoulder marker that held its whole arm
  // off its markers for the rest of a take).
  double spread_unambiguous = 8.0;
  // Markers re-placed between trials: each confidently labelled marker's offset follows a running
  // mean of where it is seen in its bone's frame, with this weight per frame (0: off). A label
  // feeds it only when its residual is within the marker's label radius, the next nearest point
  // is at least twice as far, and its bone has at least two other labelled markers; the offset
  // never moves further than max_offset_drift_m from the calibrated one, metres. Markers without
  // a measured spread (MarkerDef::spread_m = 0) keep their offsets.
  double offset_adaptation_rate = 0.01;
  double max_offset_drift_m = 0.03;
  // An effector with too few markers to pose itself (a hand's pair) seen below two hidden bones
  // or more (the arm hidden since the first frame) is placed by inverse kinematics of the hidden
  // chain, which reaches almost any pair within the chain's reach; so its pair is taken only
  // once it was found, each point within gate_m of where it was, in this many consecutive frames
  // (ghosts do not stay; the hand does).
  int hidden_chain_confirm_frames = 3;
  // Distance tables; their sigma_m is set from sigma_m above, fit_rms_sigmas from spread_sigma.
  model::MarkerDistanceTableOptions tables;

  // The first bad field, named, with its valid range.
  Status Validate() const;
};

// A rigid clique of one bone matched to observed points: a vertex of the classification graph.
struct Hypothesis {
  int bone = -1;
  // Markers matched.
  int count = 0;
  // Per marker of the bone (BoneDef::markers order): the index of the frame point, -1 if none.
  std::array<int, kMaxBoneMarkers> point;
  // world_from_bone from the rigid alignment; meaningful when full_pose.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  bool full_pose = false;
  // Model alignment error and RMS distance to the predicted markers (0 without a prediction).
  double alignment_rms_m = 0;
  double prediction_rms_m = 0;
  double score = 0;
  // Removed by pruning or by a conflict with another actor.
  bool excluded = false;
};

}  // namespace mocap::tracker
