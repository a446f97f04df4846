// Step 4 of the tracker for an effector seen alone below a long hidden chain (see
// tracker_state.h, TrackerOptions::hidden_chain_confirm_frames): a hand of two markers whose
// upper and lower arm have been hidden since the first frame has no pose to come from. Its pair
// is found by the hand's own distance table among the free points the chain can reach from the
// shoulder's joint centre, and placed by inverse kinematics of the hidden chain; but a chain of
// two bones or more reaches almost any pair, so one frame says as little of a pair as of two
// ghosts that happen to lie a hand's marker distance apart. What the hand has that ghosts do not
// is that it stays: a pair is taken once it has been found again, each point within gate_m of
// where it was, in hidden_chain_confirm_frames consecutive frames.
#include <algorithm>
#include <cmath>

#include "services/model/kinematics.h"
#include "skeleton_tracker/sdls_ik.h"
#include "skeleton_tracker/tracker_state.h"

namespace mocap::tracker {

namespace {

// True when candidate `k` of `previous` holds the same markers as `h`, each within `gate_m`.
bool SameCandidate(const EffectorCandidates& previous, int k, const Hypothesis& h,
                   const FrameCloud& cloud, int markers, double gate_m) {
  for (int i = 0; i < markers; ++i) {
    const bool had = previous.seen[k][i] != 0;
    if (had != (h.point[i] >= 0)) return false;
    if (had && (previous.where[k][i] - cloud.point(h.point[i])).squaredNorm() > gate_m * gate_m)
      return false;
  }
  return true;
}

}  // namespace

bool SkeletonTracker::Impl::WithinChainReach(const ActorState& a, int bone, const Hypothesis& h,
                                             const Eigen::Vector3d& origin, double reach_m) const {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  for (int i = 0; i < std::min<int>(kMaxBoneMarkers, def.markers.size()); ++i) {
    if (h.point[i] < 0) continue;
    const double limit = reach_m + s.marker(def.markers[i]).offset.norm() + options.joint_tolerance_m;
    if ((cloud.point(h.point[i]) - origin).squaredNorm() > limit * limit) return false;
  }
  return true;
}

bool SkeletonTracker::Impl::ReachChainIk(ActorState& a, int bone, const Hypothesis& h,
                                         double max_rms_m) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  a.ik_markers.clear();
  a.ik_targets.clear();
  for (int i = 0; i < std::min<int>(kMaxBoneMarkers, def.markers.size()); ++i)
    if (h.point[i] >= 0) {
      a.ik_markers.push_back(def.markers[i]);
      a.ik_targets.push_back(cloud.point(h.point[i]));
    }
  std::copy(a.params.begin(), a.params.end(), a.trial.begin());
  const IkSummary ik = SolveChainSdls(a.model, a.ik_chain, bone, a.ik_markers, a.ik_targets,
                                      options.ik_iterations, a.trial);
  return ik.final_rms_m <= max_rms_m;
}

void SkeletonTracker::Impl::TakeReachHypothesis(ActorState& a, int actor_index, int bone,
                                                const Hypothesis& h) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  std::copy(a.trial.begin(), a.trial.end(), a.params.begin());
  model::ForwardKinematics(s, a.params.data(), a.bones.data());
  for (int i = 0; i < std::min<int>(kMaxBoneMarkers, def.markers.size()); ++i)
    if (h.point[i] >= 0) {
      a.marker_point[def.markers[i]] = h.point[i];
      cloud.Claim(h.point[i], actor_index, def.markers[i]);
    }
}

bool SkeletonTracker::Impl::ConfirmHiddenChainPairs(ActorState& a, int actor_index, int bone,
                                                    const Eigen::Vector3d& origin,
                                                    double reach_m) {
  const model::Skeleton& s = a.model.skeleton;
  const int n = std::min<int>(kMaxBoneMarkers, s.bone(bone).markers.size());
  const EffectorCandidates& previous = a.effector_candidates[bone];
  const bool continues = previous.frame == frame_index - 1;
  EffectorCandidates& next = effector_scratch;
  next.frame = frame_index;
  next.count = 0;
  const double max_rms = options.epsilon_sigmas * a.model.bone_sigma[bone];
  for (int k = 0; k < static_cast<int>(reach_hypotheses.size()) && next.count < kMaxEffectorCandidates;
       ++k) {
    const Hypothesis& h = reach_hypotheses[k];
    if (h.count < 2 || h.count >= 3 || !WithinChainReach(a, bone, h, origin, reach_m) ||
        !ReachChainIk(a, bone, h, max_rms))
      continue;
    const int c = next.count++;
    next.hypothesis[c] = k;
    next.frames[c] = 1;
    for (int i = 0; i < n; ++i) {
      next.seen[c][i] = h.point[i] >= 0;
      if (h.point[i] >= 0) next.where[c][i] = cloud.point(h.point[i]);
    }
    for (int j = 0; continues && j < previous.count; ++j)
      if (SameCandidate(previous, j, h, cloud, n, options.gate_m))
        next.frames[c] = std::max(next.frames[c], previous.frames[j] + 1);
  }
  int best = -1;
  for (int c = 0; c < next.count; ++c)
    if (next.frames[c] >= options.hidden_chain_confirm_frames &&
        (best < 0 || next.frames[c] > next.frames[best]))
      best = c;
  a.effector_candidates[bone] = next;
  if (best < 0) return false;
  const Hypothesis& h = reach_hypotheses[next.hypothesis[best]];
  if (!ReachChainIk(a, bone, h, max_rms)) return false;
  TakeReachHypothesis(a, actor_index, bone, h);
  return true;
}

}  // namespace mocap::tracker
