// Step 5b of the tracker: per-bone re-acquisition (see tracker_state.h, skeleton_tracker.h).
#include <algorithm>
#include <cmath>

#include "services/model/kinematics.h"
#include "skeleton_tracker/rigid_alignment.h"
#include "skeleton_tracker/sdls_ik.h"
#include "skeleton_tracker/tracker_state.h"

namespace mocap::tracker {

// --- 5b. per-bone re-acquisition ------------------------------------------------------------
//
// The clique search looks for a bone near its prediction; a limb that moved while it was
// unseen (a whole-limb dropout, or the first frame with the arms down rather than in T-pose)
// is not there. Top-down, a bone whose parent is posed by labelled markers has its joint
// centre known, and each of its markers lies on a sphere about it (radius: the marker's
// distance to the joint). Free points on those spheres whose mutual distances match the model
// are the bone's markers, wherever the prediction puts them.

// Turns `bone` the least that points its `marker` at `point` (a joint centre and one marker fix
// no more than a direction), within the joint's limits: a.params into a.trial, posed in
// a.trial_bones.
void SkeletonTracker::Impl::TurnTowards(ActorState& a, int bone, int marker, int point) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  const Eigen::Isometry3d& world = a.bones[bone];
  const Eigen::Vector3d to = (cloud.point(point) - world.translation()).normalized();
  const Eigen::Vector3d from = (world.linear() * s.marker(marker).offset).normalized();
  const Eigen::Matrix3d turned =
      Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix() * world.linear();
  std::copy(a.params.begin(), a.params.end(), a.trial.begin());
  SetWorldRotation(def, a.bones[def.parent], turned, a.predicted.data(), a.trial.data());
  model::ClampToLimits(s, a.trial);
  model::ForwardKinematics(s, a.trial.data(), a.trial_bones.data());
}

bool SkeletonTracker::Impl::WithinLimits(ActorState& a, int bone, int marker, int point) {
  const model::Skeleton& s = a.model.skeleton;
  TurnTowards(a, bone, marker, point);
  return (a.trial_bones[bone] * s.marker(marker).offset - cloud.point(point)).norm() <=
         a.model.reject_radius[marker];
}

double SkeletonTracker::Impl::ReachScore(ActorState& a, int bone, const Eigen::Vector3d& joint,
                                         int chosen) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  std::array<Eigen::Vector3d, kMaxBoneMarkers + 1> model_points, observed;
  int n = 0;
  double prediction = 0;
  for (int k = 0; k < reach.fixed; ++k) {
    model_points[n] = s.marker(def.markers[reach.fixed_marker[k]]).offset;
    observed[n++] = cloud.point(reach.fixed_point[k]);
  }
  for (int k = 0; k < reach.slots; ++k) {
    if (reach.choice[k] < 0) continue;
    const int m = def.markers[reach.slot_marker[k]];
    model_points[n] = s.marker(m).offset;
    observed[n++] = cloud.point(reach.choice[k]);
    prediction += (cloud.point(reach.choice[k]) - a.fitted_markers[m]).squaredNorm();
  }
  const int count = n;
  // The joint centre takes part when the markers alone do not pose the bone.
  double limit = a.model.bone_alignment_rms[bone];
  if (count < 3) {
    model_points[n] = reach.anchor_local;
    observed[n++] = joint;
    limit = std::max(limit, 0.5 * options.reach_shell_m);
  }
  double rms = 0;
  if (n >= 2) {
    const RigidAlignment alignment = AlignRigid(model_points.data(), observed.data(), n);
    rms = alignment.rms_m;
    if (rms > limit) return -std::numeric_limits<double>::infinity();
    if (count >= 3 &&
        (alignment.transform * reach.anchor_local - joint).norm() > options.joint_tolerance_m)
      return -std::numeric_limits<double>::infinity();
  }
  if (count == 1 && bone == 0) return -std::numeric_limits<double>::infinity();
  if (count == 1) {
    // One point pins nothing but a direction: it has to be near where the fit expects it (the
    // longer the bone went unseen, the less that says) and within the joint's limits.
    // A hinge or universal joint constrains the point to a curve the limits bound, which says
    // more than any prediction. A ball-jointed bone with a single model marker is never checked
    // by a second one, now or later: a ghost it took would turn it for good, so its gate does
    // not grow.
    const bool few_dof = def.joint == v1::JOINT_TYPE_HINGE || def.joint == v1::JOINT_TYPE_UNIVERSAL;
    const bool unverifiable = !few_dof && def.markers.size() == 1;
    // A ball-jointed bone turned by one point of several markers turns every hidden bone below
    // it with it: a ghost near a hidden chest swings both arms and the head by decimetres. One
    // point says that much only on the sphere about a joint centre known from labelled markers
    // (to the accuracy of a distance).
    if (!few_dof && !unverifiable) {
      for (int k = 0; k < reach.slots; ++k)
        if (reach.choice[k] >= 0 &&
            std::abs((cloud.point(reach.choice[k]) - joint).norm() -
                     (s.marker(def.markers[reach.slot_marker[k]]).offset - reach.anchor_local).norm()) >
                options.epsilon_sigmas * a.model.bone_sigma[bone])
          return -std::numeric_limits<double>::infinity();
      if (a.posed[def.parent] < 2) return -std::numeric_limits<double>::infinity();
    }
    const double near =
        few_dof ? options.max_gate_m
                : std::min(options.max_gate_m,
                           options.reach_single_marker_m +
                               (unverifiable ? 0.0 : options.gate_growth_m * a.unseen_frames[bone]));
    if (prediction > near * near) return -std::numeric_limits<double>::infinity();
    for (int k = 0; k < reach.slots; ++k)
      if (reach.choice[k] >= 0 && !WithinLimits(a, bone, def.markers[reach.slot_marker[k]], reach.choice[k]))
        return -std::numeric_limits<double>::infinity();
  } else if (chosen == 1 &&
             prediction > options.reach_single_marker_m * options.reach_single_marker_m) {
    return -std::numeric_limits<double>::infinity();
  }
  const double e = rms / a.model.bone_sigma[bone];
  return 3.0 * count - 0.5 * e * e - prediction / (0.1 * 0.1 * chosen);
}

void SkeletonTracker::Impl::ReachSearchSlots(ActorState& a, int bone,
                                             const Eigen::Vector3d& joint, int depth, int chosen) {
  if (++reach.nodes > 4000) return;
  if (depth == reach.slots) {
    if (chosen == 0) return;
    const double score = ReachScore(a, bone, joint, chosen);
    if (score > reach.best_score) {
      reach.best_score = score;
      reach.best = reach.choice;
    }
    return;
  }
  const model::BoneDistanceTable& table = a.model.tables.bone(bone);
  const double epsilon = options.epsilon_sigmas * a.model.bone_sigma[bone];
  const int i = reach.slot_marker[depth];
  for (int c = 0; c < reach.candidate_count[depth]; ++c) {
    const int p = reach.candidates[depth][c];
    bool fits = true;
    for (int k = 0; k < depth && fits; ++k) {
      const int q = reach.choice[k];
      if (q < 0) continue;
      fits = q != p && std::abs(cloud.Distance(p, q) - table.Distance(i, reach.slot_marker[k])) < epsilon;
    }
    if (!fits) continue;
    reach.choice[depth] = p;
    ReachSearchSlots(a, bone, joint, depth + 1, chosen + 1);
  }
  reach.choice[depth] = -1;
  ReachSearchSlots(a, bone, joint, depth + 1, chosen);
}

bool SkeletonTracker::Impl::ReachBone(ActorState& a, int actor_index, int bone, double shell_m,
                                      const Eigen::Vector3d& anchor_local,
                                      const Eigen::Vector3d& joint) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  const int n = std::min<int>(kMaxBoneMarkers, def.markers.size());
  reach.anchor_local = anchor_local;
  const model::BoneDistanceTable& table = a.model.tables.bone(bone);
  const model::JointDistanceTable& across = a.model.tables.joint(bone);
  const int parent_markers =
      def.parent < 0 ? 0 : std::min<int>(kMaxBoneMarkers, s.bone(def.parent).markers.size());
  const double epsilon = options.epsilon_sigmas * a.model.bone_sigma[bone];
  const float tolerance = static_cast<float>(a.model.joint_range_tolerance[bone]);
  // A lone marker is checked by no other: the sphere holds it to epsilon, as in the label pass
  // (OnLoneMarkerSphere), not to the shell that leaves room for the bone's other markers.
  if (n == 1) shell_m = std::min(shell_m, epsilon);
  reach.slots = reach.fixed = 0;
  for (int i = 0; i < n; ++i) {
    const int m = def.markers[i];
    a.fitted_markers[m] = a.bones[bone] * s.marker(m).offset;
    if (a.marker_point[m] >= 0) {
      reach.fixed_marker[reach.fixed] = i;
      reach.fixed_point[reach.fixed++] = a.marker_point[m];
    }
  }
  for (int i = 0; i < n; ++i) {
    const int m = def.markers[i];
    if (a.marker_point[m] >= 0) continue;
    const double radius = (s.marker(m).offset - anchor_local).norm();
    int& count = reach.candidate_count[reach.slots];
    count = 0;
    for (int p = 0; p < cloud.size(); ++p) {
      if (cloud.owner(p) >= 0) continue;
      const Eigen::Vector3d& x = cloud.point(p);
      if (std::abs((x - joint).norm() - radius) > shell_m) continue;
      bool fits = true;
      for (int k = 0; k < reach.fixed && fits; ++k)
        fits = std::abs(cloud.Distance(p, reach.fixed_point[k]) -
                        table.Distance(i, reach.fixed_marker[k])) < epsilon;
      // Across the joint: against the parent's labelled markers (the d_min, d_max tables).
      for (int j = 0; j < parent_markers && fits; ++j) {
        const int q = a.marker_point[s.bone(def.parent).markers[j]];
        if (q >= 0) fits = across.PairInRange(j, i, cloud.Distance(q, p), tolerance);
      }
      if (!fits) continue;
      // Keep the kMaxReachCandidates nearest to where the fit puts the marker.
      const float cost = static_cast<float>((x - a.fitted_markers[m]).squaredNorm());
      int at = count < kMaxReachCandidates ? count++ : kMaxReachCandidates;
      if (at == kMaxReachCandidates && cost >= reach.candidate_cost[reach.slots][at - 1]) continue;
      if (at == kMaxReachCandidates) --at;
      for (; at > 0 && reach.candidate_cost[reach.slots][at - 1] > cost; --at) {
        reach.candidates[reach.slots][at] = reach.candidates[reach.slots][at - 1];
        reach.candidate_cost[reach.slots][at] = reach.candidate_cost[reach.slots][at - 1];
      }
      reach.candidates[reach.slots][at] = p;
      reach.candidate_cost[reach.slots][at] = cost;
    }
    if (count > 0) reach.slot_marker[reach.slots++] = i;
  }
  if (reach.slots == 0) return false;
  reach.best_score = -std::numeric_limits<double>::infinity();
  reach.nodes = 0;
  reach.choice.fill(-1);
  ReachSearchSlots(a, bone, joint, 0, 0);
  if (!std::isfinite(reach.best_score)) return false;
  // Label, then pose the bone from its markers (and the joint centre) so that its children's
  // joint centres follow.
  std::array<Eigen::Vector3d, kMaxBoneMarkers + 1> model_points, observed;
  int count = 0;
  for (int k = 0; k < reach.slots; ++k) {
    const int p = reach.best[k];
    if (p < 0) continue;
    const int m = def.markers[reach.slot_marker[k]];
    a.marker_point[m] = p;
    cloud.Claim(p, actor_index, m);
  }
  model_points[count] = anchor_local;
  observed[count++] = joint;
  for (int i = 0; i < n; ++i) {
    const int p = a.marker_point[def.markers[i]];
    if (p < 0) continue;
    model_points[count] = s.marker(def.markers[i]).offset;
    observed[count++] = cloud.point(p);
  }
  const RigidAlignment alignment = AlignRigid(model_points.data(), observed.data(), count);
  if (alignment.full_pose && bone == 0) {
    for (int k = 0; k < 3; ++k)
      a.params[def.first_parameter + k] = alignment.transform.translation()[k] - def.rest_offset[k];
    SetWorldRotation(def, Eigen::Isometry3d::Identity(), alignment.transform.linear(),
                     a.predicted.data(), a.params.data());
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
  } else if (alignment.full_pose) {
    SetWorldRotation(def, a.bones[def.parent], alignment.transform.linear(), a.predicted.data(),
                     a.params.data());
    model::ClampToLimits(s, a.params);
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
  } else if (count == 2 && (def.joint == v1::JOINT_TYPE_HINGE || def.joint == v1::JOINT_TYPE_UNIVERSAL)) {
    // A hinge or a universal joint is posed by the direction alone.
    for (int i = 0; i < n; ++i)
      if (a.marker_point[def.markers[i]] >= 0) {
        TurnTowards(a, bone, def.markers[i], a.marker_point[def.markers[i]]);
        std::copy(a.trial.begin(), a.trial.end(), a.params.begin());
        std::copy(a.trial_bones.begin(), a.trial_bones.end(), a.bones.begin());
        break;
      }
  }
  return true;
}

// A bone with a rigid clique whose parent is not posed (the upper arm unseen, the forearm seen)
// is searched for without a prior among the free points the chain can reach from the nearest
// posed ancestor; a clique found is taken when inverse kinematics of the chain reaches it.
bool SkeletonTracker::Impl::ReachChain(ActorState& a, int actor_index, int bone) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& def = s.bone(bone);
  const int n = std::min<int>(kMaxBoneMarkers, def.markers.size());
  if (n < 2) return false;
  for (int m : def.markers)
    if (a.marker_point[m] >= 0) return false;
  // The chain: from the first bone below the posed ancestor down to `bone`.
  a.ik_chain.clear();
  int first = bone;
  double reach_m = 0;
  for (int c = bone; c > 0 && !a.posed[s.bone(c).parent]; c = s.bone(c).parent) {
    first = s.bone(c).parent;
    reach_m += s.bone(c).rest_offset.norm();
    a.ik_chain.push_back(first);
  }
  if (first <= 0 || !a.posed[s.bone(first).parent]) return false;
  std::reverse(a.ik_chain.begin(), a.ik_chain.end());
  a.ik_chain.push_back(bone);
  double marker_radius = 0;
  for (int i = 0; i < n; ++i)
    marker_radius = std::max(marker_radius, s.marker(def.markers[i]).offset.norm());
  const Eigen::Vector3d origin = a.bones[first].translation();
  const double radius = reach_m + marker_radius + options.reach_shell_m;
  reach_pool.clear();
  for (int p = 0; p < cloud.size(); ++p)
    if (cloud.owner(p) < 0 && (cloud.point(p) - origin).squaredNorm() <= radius * radius)
      reach_pool.push_back(p);
  reach_hypotheses.clear();
  // Two points of a bone (a shank, or a forearm with one marker hidden) pose it but for a turn
  // about their line; the inverse kinematics of a one-bone gap (the thigh, the upper arm) pins
  // that down and says whether the pair can be there at all, so a pair is taken when the chain
  // reaches it to within a distance's accuracy. A longer gap (a hidden trunk, a whole arm) has
  // the freedom to reach any ghost pair: there it takes three markers, or a pair that stays
  // (hidden_chain.cc).
  const bool long_gap = a.ik_chain.size() > 2;
  search.Search(a.model, bone, cloud, reach_pool, nullptr, options, options.max_hypotheses, 2,
                &reach_hypotheses);
  std::sort(reach_hypotheses.begin(), reach_hypotheses.end(), [](const Hypothesis& x, const Hypothesis& y) {
    return x.count != y.count ? x.count > y.count : x.score > y.score;
  });
  for (const Hypothesis& h : reach_hypotheses) {
    if (h.count < 2 || (h.full_pose && (h.pose.translation() - origin).norm() >
                                           reach_m + options.joint_tolerance_m))
      continue;
    if (long_gap && h.count < 3) continue;
    if (!ReachChainIk(a, bone, h, h.count >= 3 ? options.reject_radius_m
                                               : options.epsilon_sigmas * a.model.bone_sigma[bone]))
      continue;
    TakeReachHypothesis(a, actor_index, bone, h);
    return true;
  }
  return long_gap && ConfirmHiddenChainPairs(a, actor_index, bone, origin, reach_m);
}

// The root has no parent to hang from; its markers are sought about the joint centre of a child
// that its own labelled markers pose (the pelvis about the chest's joint).
bool SkeletonTracker::Impl::ReachRoot(ActorState& a, int actor_index) {
  const model::Skeleton& s = a.model.skeleton;
  const model::BoneDef& root = s.bone(0);
  int have = 0;
  for (int m : root.markers) have += a.marker_point[m] >= 0;
  if (have >= std::min<int>(kMaxBoneMarkers, root.markers.size())) return false;
  for (int c : root.children) {
    const model::BoneDef& child = s.bone(c);
    std::array<Eigen::Vector3d, kMaxBoneMarkers> model_points, observed;
    int n = 0;
    for (int i = 0; i < std::min<int>(kMaxBoneMarkers, child.markers.size()); ++i) {
      const int p = a.marker_point[child.markers[i]];
      if (p < 0) continue;
      model_points[n] = s.marker(child.markers[i]).offset;
      observed[n++] = cloud.point(p);
    }
    if (n < 3) continue;
    const RigidAlignment alignment = AlignRigid(model_points.data(), observed.data(), n);
    if (!alignment.full_pose || alignment.rms_m > a.model.bone_alignment_rms[c]) continue;
    return ReachBone(a, actor_index, 0, options.reach_shell_m, child.rest_offset,
                     alignment.transform.translation());
  }
  return false;
}

// A bone of three markers or more with one labelled (a shoulder marker that slides on the
// shoulder blade) whose others fit no point beside it: that one label may be what is off, and it
// holds the whole limb below (posed by one point, the bone's children are searched about a
// misplaced joint). The bone is searched again without it and taken when that labels two of its
// markers or more; otherwise the label stays.
bool SkeletonTracker::Impl::ReachBoneWithoutLoneLabel(ActorState& a, int actor_index, int bone,
                                                      double shell_m) {
  const model::BoneDef& def = a.model.skeleton.bone(bone);
  const int n = std::min<int>(kMaxBoneMarkers, def.markers.size());
  if (n < 3) return false;
  int lone = -1;
  for (int i = 0; i < n; ++i)
    if (a.marker_point[def.markers[i]] >= 0) lone = def.markers[i];
  if (lone < 0) return false;
  const int point = a.marker_point[lone];
  a.marker_point[lone] = -1;
  cloud.Release(point);
  const bool found = ReachBone(a, actor_index, bone, shell_m, Eigen::Vector3d::Zero(),
                               a.bones[bone].translation());
  int labelled = 0;
  for (int i = 0; i < n; ++i) labelled += a.marker_point[def.markers[i]] >= 0;
  if (found && labelled >= 2) return true;
  for (int i = 0; i < n; ++i)
    if (const int p = a.marker_point[def.markers[i]]; p >= 0) {
      cloud.Release(p);
      a.marker_point[def.markers[i]] = -1;
    }
  if (cloud.owner(point) < 0) {
    a.marker_point[lone] = point;
    cloud.Claim(point, actor_index, lone);
  }
  return false;
}

bool SkeletonTracker::Impl::Reacquire(ActorState& a, int actor_index) {
  const model::Skeleton& s = a.model.skeleton;
  model::ForwardKinematics(s, a.params.data(), a.bones.data());
  bool changed = false;
  auto labelled = [&](int b) {
    int k = 0;
    for (int m : s.bone(b).markers) k += a.marker_point[m] >= 0;
    return k;
  };
  // 0: unknown, 1: joint centre and direction known, 2: fully posed.
  if (ReachRoot(a, actor_index)) changed = true;
  // The root is posed by its own markers, or through the fit by those of the bones next to it
  // (a pelvis hidden by a bent trunk is held by the chest and the thighs).
  int around_root = labelled(0);
  for (int c : s.bone(0).children) around_root += labelled(c);
  a.posed[0] = labelled(0) >= 3 || around_root >= 4 ? 2 : around_root >= 2 ? 1 : 0;
  for (int b = 1; b < s.bone_count(); ++b) {
    const model::BoneDef& def = s.bone(b);
    const int up = a.posed[def.parent];
    int have = labelled(b);
    if (up > 0 && have < std::min<int>(kMaxBoneMarkers, def.markers.size())) {
      const double shell = up == 2 ? options.reach_shell_m : 2 * options.reach_shell_m;
      if (ReachBone(a, actor_index, b, shell, Eigen::Vector3d::Zero(), a.bones[b].translation()) ||
          (have == 1 && ReachBoneWithoutLoneLabel(a, actor_index, b, shell))) {
        changed = true;
        have = labelled(b);
      }
    } else if (up == 0 && have == 0 && ReachChain(a, actor_index, b)) {
      changed = true;
      have = labelled(b);
      a.posed[b] = 2;
      continue;
    }
    const bool few_dof = def.joint == v1::JOINT_TYPE_HINGE || def.joint == v1::JOINT_TYPE_UNIVERSAL;
    if (have >= 3 || (up == 2 && (have >= 2 || (have >= 1 && few_dof))))
      a.posed[b] = 2;
    else
      a.posed[b] = up > 0 && have >= 1 ? 1 : 0;
  }
  return changed;
}

}  // namespace mocap::tracker
