// The state of the skeleton tracker inside one process: per actor (its model, prediction, pose,
// labels) and the scratch every stage reuses from frame to frame so that tracking allocates
// nothing per frame. Private to skeleton_tracker/: the stages of SkeletonTracker::Impl are
// spread over skeleton_tracker.cc (prediction, clique search, conflicts, filling in, posture,
// output) and reacquisition.cc (per-bone re-acquisition).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "services/model/double_exponential_smoothing.h"
#include "skeleton_tracker/actor_model.h"
#include "skeleton_tracker/classification_graph.h"
#include "skeleton_tracker/frame_cloud.h"
#include "skeleton_tracker/posture_fit.h"
#include "skeleton_tracker/rigid_clique_search.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {

// A label candidate of the global assignment after the fit.
struct LabelCandidate {
  float distance;
  int actor;
  int marker;
  int point;
};

// The pairs an effector below a long hidden chain was found as in one frame, and for how many
// consecutive frames each has been found (TrackerOptions::hidden_chain_confirm_frames).
inline constexpr int kMaxEffectorCandidates = 6;
struct EffectorCandidates {
  int64_t frame = -2;  // the frame they were found in
  int count = 0;
  // Per candidate: the reach hypothesis it came from, its frames so far, and per marker slot of
  // the bone whether it was matched and where.
  std::array<int, kMaxEffectorCandidates> hypothesis{}, frames{};
  std::array<std::array<uint8_t, kMaxBoneMarkers>, kMaxEffectorCandidates> seen{};
  std::array<std::array<Eigen::Vector3d, kMaxBoneMarkers>, kMaxEffectorCandidates> where{};
};

struct ActorState {
  ActorModel model;
  std::vector<model::DoubleExponentialSmoother<double>> smoothers;
  // Tracked in the previous frame: this frame predicts; otherwise it searches the volume.
  bool has_track = false;
  bool initialising = false;
  bool found = false;
  int lost_frames = 0;
  std::vector<double> params, predicted, prior, prior_weight, last_good, trial;
  std::vector<Eigen::Isometry3d> predicted_bones, bones, trial_bones;
  std::vector<Eigen::Vector3d> predicted_markers, fitted_markers;
  std::vector<int> unseen_frames;    // per bone
  std::vector<int> chain_unseen_frames;  // per bone: frames since it or a descendant was seen
  std::vector<uint8_t> bone_seen;    // per bone, this frame: own markers labelled
  std::vector<uint8_t> chain_seen;   // per bone: it or a descendant labelled
  std::vector<int> pool;             // frame points this actor considers
  Eigen::Vector3d pool_lo = Eigen::Vector3d::Zero(), pool_hi = Eigen::Vector3d::Zero();  // its box
  ClassificationGraph graph;
  PostureFitter fitter;
  PostureFitter::Summary fit;
  std::vector<Eigen::Vector3d> targets;
  std::vector<uint8_t> has_target;
  std::vector<int> marker_point;  // valid point index per model marker, -1
  std::vector<float> confidence;
  std::vector<int> ik_chain, ik_markers;
  std::vector<Eigen::Vector3d> ik_targets;
  std::vector<uint8_t> posed;        // per bone, re-acquisition: its pose is known this frame
  std::vector<EffectorCandidates> effector_candidates;  // per bone
  // Offset adaptation (TrackerOptions::offset_adaptation_rate): per model marker the calibrated
  // offset and the one the bone's distance table was last built with; per bone the range
  // tolerance across its joint before any drift.
  std::vector<Eigen::Vector3d> calibrated_offsets, table_offsets;
  std::vector<double> base_range_tolerance;
  bool dirty = false;
};

// Scratch of the per-bone re-acquisition (one bone at a time).
inline constexpr int kMaxReachCandidates = 8;
struct ReachScratch {
  // Per unlabelled marker slot: its local marker index and candidate points.
  std::array<int, kMaxBoneMarkers> slot_marker{};
  std::array<std::array<int, kMaxReachCandidates>, kMaxBoneMarkers> candidates{};
  std::array<std::array<float, kMaxReachCandidates>, kMaxBoneMarkers> candidate_cost{};
  std::array<int, kMaxBoneMarkers> candidate_count{};
  int slots = 0;
  // The point of the bone frame whose world position is known (the joint centre, or for the
  // root the joint centre of a posed child).
  Eigen::Vector3d anchor_local = Eigen::Vector3d::Zero();
  // Labelled markers of the bone (local index, point).
  std::array<int, kMaxBoneMarkers> fixed_marker{}, fixed_point{};
  int fixed = 0;
  // Depth-first search state: the chosen point per slot (-1 none) and the best so far.
  std::array<int, kMaxBoneMarkers> choice{}, best{};
  double best_score = 0;
  int nodes = 0;
};

struct SkeletonTracker::Impl {
  TrackerOptions options;
  std::vector<ActorState> actors;
  FrameCloud cloud;
  RigidCliqueSearch search;
  std::vector<LabelCandidate> label_candidates;
  std::vector<int> claim_actor, claim_bone;
  ReachScratch reach;
  std::vector<int> reach_pool;
  std::vector<Hypothesis> reach_hypotheses;
  EffectorCandidates effector_scratch;
  TrackerSummary summary;
  int64_t frame_index = 0;  // frames tracked so far

  void Predict(ActorState& a);
  double Gate(const ActorState& a, int bone) const;
  void BuildPool(ActorState& a, int actor_index);
  void Hypotheses(ActorState& a, int actor_index);
  void ResolveConflicts(bool tracked);
  bool ExcludeOutOfReach(ActorState& a);
  void ClaimSelections(int actor_index);
  void ReleaseClaims(int actor_index);
  bool PoseFromHypotheses(ActorState& a);
  void FillIn(ActorState& a, int actor_index);
  void FitSelected(ActorState& a);
  void LabelPass();
  void LabelUnambiguous(ActorState& a, int actor_index);
  // False when `point` cannot be `marker`, the only marker of its bone: off the sphere about
  // the bone's joint centre (a.bones as posed) by more than epsilon.
  bool OnLoneMarkerSphere(const ActorState& a, int marker, int point) const;
  // Refits and drops labels far from the fit; true when it dropped any.
  bool VerifyLabels(ActorState& a, int actor_index);
  bool Reacquire(ActorState& a, int actor_index);
  bool ReachBone(ActorState& a, int actor_index, int bone, double shell_m,
                 const Eigen::Vector3d& anchor_local, const Eigen::Vector3d& joint);
  bool ReachBoneWithoutLoneLabel(ActorState& a, int actor_index, int bone, double shell_m);
  bool ReachRoot(ActorState& a, int actor_index);
  bool ReachChain(ActorState& a, int actor_index, int bone);
  // hidden_chain.cc: an effector's pair below a long hidden chain, taken once it stays.
  bool WithinChainReach(const ActorState& a, int bone, const Hypothesis& h,
                        const Eigen::Vector3d& origin, double reach_m) const;
  // Inverse kinematics of a.ik_chain from a.params into a.trial towards h's points; true when
  // the effector's markers end within max_rms_m of them.
  bool ReachChainIk(ActorState& a, int bone, const Hypothesis& h, double max_rms_m);
  // Takes a.trial as the pose and labels h's points.
  void TakeReachHypothesis(ActorState& a, int actor_index, int bone, const Hypothesis& h);
  bool ConfirmHiddenChainPairs(ActorState& a, int actor_index, int bone,
                               const Eigen::Vector3d& origin, double reach_m);
  void ReachSearchSlots(ActorState& a, int bone, const Eigen::Vector3d& joint, int depth,
                        int chosen);
  double ReachScore(ActorState& a, int bone, const Eigen::Vector3d& joint, int chosen);
  bool WithinLimits(ActorState& a, int bone, int marker, int point);
  void TurnTowards(ActorState& a, int bone, int marker, int point);
  void Finalize(ActorState& a, int actor_index);
  // Moves the offsets of confidently labelled markers a step towards where they were seen.
  void AdaptOffsets(ActorState& a);
  void Output(const ActorState& a, ActorFrame* out) const;
};

// Sets the joint of `bone` so that its world rotation becomes `world_rotation`, given its
// parent's world pose; rotation vectors stay continuous with `reference`.
void SetWorldRotation(const model::BoneDef& bone, const Eigen::Isometry3d& world_parent,
                      const Eigen::Matrix3d& world_rotation, const double* reference,
                      double* params);

}  // namespace mocap::tracker
