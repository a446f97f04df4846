#include "skeleton_tracker/skeleton_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>

#include "services/model/kinematics.h"
#include "skeleton_tracker/rigid_alignment.h"
#include "skeleton_tracker/sdls_ik.h"
#include "skeleton_tracker/tracker_state.h"

namespace mocap::tracker {
namespace {

using Clock = std::chrono::steady_clock;
double Micros(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

bool IsRotationVector(const model::BoneDef& bone) {
  return bone.joint == v1::JOINT_TYPE_BALL || bone.joint == v1::JOINT_TYPE_FREE;
}

// Rotation vectors are kept continuous from frame to frame so that smoothing never sees a jump
// at the angle pi; an actor walking in circles then turns its root's vector ever longer, and
// near 2 pi (the identity again) a small turn moves the vector's components by radians, which
// the smoothing extrapolates into nonsense. Past 1.5 pi the vector is taken back to the
// equivalent one shorter than pi (hysteresis: it comes back at 0.5 pi). True when it was.
bool RewrapRotationVector(const model::BoneDef& bone, double* params) {
  if (!IsRotationVector(bone)) return false;
  double* v = params + bone.first_parameter + (bone.joint == v1::JOINT_TYPE_FREE ? 3 : 0);
  const double angle = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (angle <= 1.5 * M_PI) return false;
  const double scale = (angle - 2 * M_PI) / angle;
  for (int k = 0; k < 3; ++k) v[k] *= scale;
  return true;
}

}  // namespace

// --- 1. prediction --------------------------------------------------------------------------

void SkeletonTracker::Impl::Predict(ActorState& a) {
  const model::Skeleton& s = a.model.skeleton;
  a.initialising = !a.has_track;
  if (a.initialising) {
    // The rest pose is the T-pose; where the actor stands is for the clique search to find.
    std::fill(a.predicted.begin(), a.predicted.end(), 0.0);
  } else {
    for (size_t k = 0; k < a.predicted.size(); ++k) a.predicted[k] = a.smoothers[k].Predict(1);
    model::ClampToLimits(s, a.predicted);
  }
  model::ForwardKinematics(s, a.predicted.data(), a.predicted_bones.data());
  for (int m = 0; m < s.marker_count(); ++m)
    a.predicted_markers[m] = a.predicted_bones[s.marker(m).bone] * s.marker(m).offset;
}

double SkeletonTracker::Impl::Gate(const ActorState& a, int bone) const {
  return std::min(options.max_gate_m, options.gate_m + options.gate_growth_m * a.unseen_frames[bone]);
}

// --- 2. rigid clique search -----------------------------------------------------------------

void SkeletonTracker::Impl::BuildPool(ActorState& a, int actor_index) {
  a.pool.clear();
  if (a.initialising) {
    for (int p = 0; p < cloud.size(); ++p)
      if (cloud.owner(p) < 0 || cloud.owner(p) == actor_index) a.pool.push_back(p);
    a.pool_lo.setConstant(-std::numeric_limits<double>::infinity());
    a.pool_hi.setConstant(std::numeric_limits<double>::infinity());
    return;
  }
  // Points in the box around the predicted markers, widened by the largest gate.
  Eigen::Vector3d lo = a.predicted_markers[0], hi = a.predicted_markers[0];
  for (const Eigen::Vector3d& m : a.predicted_markers) {
    lo = lo.cwiseMin(m);
    hi = hi.cwiseMax(m);
  }
  double widest = a.model.widest_label_radius;
  for (int b = 0; b < a.model.skeleton.bone_count(); ++b) widest = std::max(widest, Gate(a, b));
  lo.array() -= widest;
  hi.array() += widest;
  a.pool_lo = lo;
  a.pool_hi = hi;
  for (int p = 0; p < cloud.size(); ++p) {
    const Eigen::Vector3d& x = cloud.point(p);
    if ((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all() &&
        (cloud.owner(p) < 0 || cloud.owner(p) == actor_index))
      a.pool.push_back(p);
  }
}

void SkeletonTracker::Impl::Hypotheses(ActorState& a, int actor_index) {
  BuildPool(a, actor_index);
  a.graph.Clear();
  const int max_h = a.initialising ? options.max_hypotheses_initialising : options.max_hypotheses;
  for (int b = 0; b < a.model.skeleton.bone_count(); ++b) {
    BonePrior prior;
    prior.markers = a.predicted_markers.data();
    prior.bone = a.predicted_bones[b];
    prior.gate_m = Gate(a, b);
    prior.max_rotation_rad = a.unseen_frames[b] > 0 ? 2 * M_PI : options.prune_rotation_rad;
    search.Search(a.model, b, cloud, a.pool, a.initialising ? nullptr : &prior, options, max_h,
                  a.initialising ? a.model.initialising_clique_markers : 2, &a.graph.hypotheses(b));
    summary.hypotheses += static_cast<int>(a.graph.hypotheses(b).size());
  }
  a.graph.Select(a.model, cloud, options);
  for (int round = 0; round < 4 && ExcludeOutOfReach(a); ++round) a.graph.Reselect(a.model);
}

// The classification graph joins only adjacent bones; a bone chosen below an unchosen one (the
// forearm under an unseen upper arm) is tied to the rest of its actor by nothing, and could be
// another actor's. Its joint centre must lie within the reach of the chain from the nearest
// chosen ancestor.
bool SkeletonTracker::Impl::ExcludeOutOfReach(ActorState& a) {
  const model::Skeleton& s = a.model.skeleton;
  bool excluded = false;
  for (int b = 1; b < s.bone_count(); ++b) {
    const int sel = a.graph.selected(b);
    if (sel < 0 || a.graph.selection(s.bone(b).parent)) continue;
    Hypothesis& h = a.graph.hypotheses(b)[sel];
    double reach_m = 0;
    int first = b;
    while (first > 0 && !a.graph.selection(s.bone(first).parent)) {
      reach_m += s.bone(first).rest_offset.norm();
      first = s.bone(first).parent;
    }
    const Hypothesis* ancestor = first > 0 ? a.graph.selection(s.bone(first).parent) : nullptr;
    if (!ancestor || !ancestor->full_pose || !h.full_pose) continue;
    const Eigen::Vector3d origin = ancestor->pose * s.bone(first).rest_offset;
    if ((h.pose.translation() - origin).norm() > reach_m + options.joint_tolerance_m) {
      h.excluded = true;
      excluded = true;
    }
  }
  return excluded;
}

// --- 3. conflicts between actors ------------------------------------------------------------

void SkeletonTracker::Impl::ResolveConflicts(bool tracked) {
  const int n = cloud.size();
  if (static_cast<int>(claim_actor.size()) < n) {
    claim_actor.resize(n);
    claim_bone.resize(n);
  }
  for (int round = 0; round < 8; ++round) {
    std::fill(claim_actor.begin(), claim_actor.begin() + n, -1);
    bool conflict = false;
    for (int ai = 0; ai < static_cast<int>(actors.size()); ++ai) {
      ActorState& a = actors[ai];
      a.dirty = false;
      if (a.initialising == tracked) continue;
      for (int b = 0; b < a.model.skeleton.bone_count(); ++b) {
        const int sel = a.graph.selected(b);
        if (sel < 0) continue;
        Hypothesis& h = a.graph.hypotheses(b)[sel];
        for (int i = 0; i < kMaxBoneMarkers; ++i) {
          const int p = h.point[i];
          if (p < 0) continue;
          if (claim_actor[p] < 0 || claim_actor[p] == ai) {
            claim_actor[p] = ai;
            claim_bone[p] = b;
            continue;
          }
          ActorState& other = actors[claim_actor[p]];
          const int other_sel = other.graph.selected(claim_bone[p]);
          if (other_sel < 0) continue;
          Hypothesis& g = other.graph.hypotheses(claim_bone[p])[other_sel];
          // The better-fitting actor keeps the point; the other chooses again without it.
          if (h.score <= g.score) {
            h.excluded = true;
            a.dirty = true;
          } else {
            g.excluded = true;
            other.dirty = true;
          }
          conflict = true;
          break;
        }
      }
    }
    if (!conflict) return;
    for (ActorState& a : actors)
      if (a.dirty) a.graph.Reselect(a.model);
  }
}

void SkeletonTracker::Impl::ClaimSelections(int actor_index) {
  ActorState& a = actors[actor_index];
  for (int b = 0; b < a.model.skeleton.bone_count(); ++b) {
    const Hypothesis* h = a.graph.selection(b);
    if (!h) continue;
    const auto& markers = a.model.skeleton.bone(b).markers;
    for (int i = 0; i < std::min<int>(kMaxBoneMarkers, markers.size()); ++i)
      if (h->point[i] >= 0 && cloud.owner(h->point[i]) < 0) cloud.Claim(h->point[i], actor_index, markers[i]);
  }
}

void SkeletonTracker::Impl::ReleaseClaims(int actor_index) {
  for (int p = 0; p < cloud.size(); ++p)
    if (cloud.owner(p) == actor_index) cloud.Release(p);
}

// --- 4. posture from hypotheses and filling in ---------------------------------------------

void SetWorldRotation(const model::BoneDef& bone, const Eigen::Isometry3d& world_parent,
                      const Eigen::Matrix3d& world_rotation, const double* reference,
                      double* params) {
  const Eigen::Matrix3d base = world_parent.linear() * bone.rest_rotation.toRotationMatrix();
  const Eigen::Quaterniond joint(base.transpose() * world_rotation);
  model::SetJointRotation(bone, joint.normalized(), params);
  if (IsRotationVector(bone)) {
    const int o = bone.first_parameter + (bone.joint == v1::JOINT_TYPE_FREE ? 3 : 0);
    const Eigen::Vector3d v = ContinuousRotationVector(
        {params[o], params[o + 1], params[o + 2]},
        {reference[o], reference[o + 1], reference[o + 2]});
    params[o] = v.x();
    params[o + 1] = v.y();
    params[o + 2] = v.z();
  }
}

namespace {

// World rotation of the bone a hypothesis implies; with two markers the joint centre (from the
// parent) is the third point. False when it does not determine one.
bool HypothesisRotation(const ActorModel& model, const FrameCloud& cloud, const Hypothesis& h,
                        const Eigen::Isometry3d& world_parent, Eigen::Matrix3d* rotation) {
  if (h.full_pose) {
    *rotation = h.pose.linear();
    return true;
  }
  const model::BoneDef& bone = model.skeleton.bone(h.bone);
  if (bone.parent < 0 || h.count < 2) return false;
  std::array<Eigen::Vector3d, kMaxBoneMarkers + 1> model_points, observed;
  model_points[0] = Eigen::Vector3d::Zero();
  observed[0] = world_parent * bone.rest_offset;
  int n = 1;
  for (int i = 0; i < std::min<int>(kMaxBoneMarkers, bone.markers.size()); ++i) {
    if (h.point[i] < 0) continue;
    model_points[n] = model.skeleton.marker(bone.markers[i]).offset;
    observed[n] = cloud.point(h.point[i]);
    ++n;
  }
  const RigidAlignment a = AlignRigid(model_points.data(), observed.data(), n);
  if (!a.full_pose) return false;
  *rotation = a.transform.linear();
  return true;
}
}  // namespace

// A marker alone on its bone poses that bone by itself: where the fit puts it unlabelled is the
// prediction's guess of a turn nobody measured, so nearness to it says little, and a ghost a
// centimetre nearer than the true marker (one that follows the hand) would win. What does hold
// is its distance to its bone's joint centre, which the parent's markers place: a point off
// that sphere by more than epsilon (of the bone's sigma) is not it. Markers of bones with more
// markers pass.
bool SkeletonTracker::Impl::OnLoneMarkerSphere(const ActorState& a, int marker, int point) const {
  const model::Skeleton& s = a.model.skeleton;
  const int bone = s.marker(marker).bone;
  if (bone <= 0 || s.bone(bone).markers.size() != 1) return true;
  const double radius = s.marker(marker).offset.norm();
  return std::abs((cloud.point(point) - a.bones[bone].translation()).norm() - radius) <=
         options.epsilon_sigmas * a.model.bone_sigma[bone];
}

bool SkeletonTracker::Impl::PoseFromHypotheses(ActorState& a) {
  const model::Skeleton& s = a.model.skeleton;
  std::copy(a.predicted.begin(), a.predicted.end(), a.params.begin());
  if (a.initialising) {
    // The root from the bone nearest the root that the cliques pose fully.
    int anchor = -1;
    for (int b = 0; b < s.bone_count() && anchor < 0; ++b) {
      const Hypothesis* h = a.graph.selection(b);
      if (h && h->full_pose) anchor = b;
    }
    if (anchor < 0) return false;
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
    const Eigen::Isometry3d root_from_anchor = a.bones[0].inverse() * a.bones[anchor];
    const Eigen::Isometry3d world_root = a.graph.selection(anchor)->pose * root_from_anchor.inverse();
    const model::BoneDef& root = s.bone(0);
    for (int k = 0; k < 3; ++k)
      a.params[root.first_parameter + k] = world_root.translation()[k] - root.rest_offset[k];
    SetWorldRotation(root, Eigen::Isometry3d::Identity(), world_root.linear(), a.predicted.data(),
                     a.params.data());
  }
  for (int b = 0; b < s.bone_count(); ++b) {
    const Hypothesis* h = a.graph.selection(b);
    if (!h || (!a.initialising && h->prediction_rms_m <= options.stale_prediction_m)) continue;
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
    const model::BoneDef& bone = s.bone(b);
    if (b == 0) {
      if (!h->full_pose || a.initialising) continue;
      for (int k = 0; k < 3; ++k)
        a.params[bone.first_parameter + k] = h->pose.translation()[k] - bone.rest_offset[k];
      SetWorldRotation(bone, Eigen::Isometry3d::Identity(), h->pose.linear(), a.predicted.data(),
                       a.params.data());
      continue;
    }
    Eigen::Matrix3d rotation;
    if (HypothesisRotation(a.model, cloud, *h, a.bones[bone.parent], &rotation))
      SetWorldRotation(bone, a.bones[bone.parent], rotation, a.predicted.data(), a.params.data());
  }
  model::ClampToLimits(s, a.params);
  return true;
}

void SkeletonTracker::Impl::FillIn(ActorState& a, int actor_index) {
  const model::Skeleton& s = a.model.skeleton;
  bool searched_again = false;
  for (int e = 1; e < s.bone_count(); ++e) {
    const Hypothesis* h = a.graph.selection(e);
    if (!h || a.graph.selection(s.bone(e).parent)) continue;
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
    // The effector's markers against where the current chain puts them.
    a.ik_markers.clear();
    a.ik_targets.clear();
    double sum = 0;
    const auto& markers = s.bone(e).markers;
    for (int i = 0; i < std::min<int>(kMaxBoneMarkers, markers.size()); ++i) {
      if (h->point[i] < 0) continue;
      a.ik_markers.push_back(markers[i]);
      a.ik_targets.push_back(cloud.point(h->point[i]));
      sum += (a.bones[e] * s.marker(markers[i]).offset - cloud.point(h->point[i])).squaredNorm();
    }
    if (a.ik_markers.empty() || std::sqrt(sum / a.ik_markers.size()) <= options.stale_prediction_m)
      continue;
    // The occluded chain: up from the effector's parent to the first bone that is seen.
    a.ik_chain.clear();
    for (int c = s.bone(e).parent; c > 0 && !a.graph.selection(c); c = s.bone(c).parent)
      a.ik_chain.push_back(c);
    if (a.ik_chain.empty()) continue;
    std::reverse(a.ik_chain.begin(), a.ik_chain.end());
    a.ik_chain.push_back(e);
    SolveChainSdls(a.model, a.ik_chain, e, a.ik_markers, a.ik_targets, options.ik_iterations,
                   a.params);
    // Steps 3 and 4 again: the chain's bones searched near their new place.
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
    for (int m = 0; m < s.marker_count(); ++m)
      a.predicted_markers[m] = a.bones[s.marker(m).bone] * s.marker(m).offset;
    for (size_t k = 0; k + 1 < a.ik_chain.size(); ++k) {
      const int c = a.ik_chain[k];
      BonePrior prior;
      prior.markers = a.predicted_markers.data();
      prior.bone = a.bones[c];
      prior.gate_m = options.gate_m;
      prior.max_rotation_rad = 2 * M_PI;
      search.Search(a.model, c, cloud, a.pool, &prior, options, options.max_hypotheses, 2,
                    &a.graph.hypotheses(c));
      searched_again = true;
    }
  }
  if (searched_again) {
    ReleaseClaims(actor_index);
    // Points another actor claimed meanwhile stay out of reach.
    for (int b = 0; b < s.bone_count(); ++b)
      for (Hypothesis& h : a.graph.hypotheses(b))
        for (int p : h.point)
          if (p >= 0 && cloud.owner(p) >= 0 && cloud.owner(p) != actor_index) h.excluded = true;
    a.graph.Select(a.model, cloud, options);
    ClaimSelections(actor_index);
  }
}

// --- 5. posture estimation and labelling ----------------------------------------------------

void SkeletonTracker::Impl::FitSelected(ActorState& a) {
  const model::Skeleton& s = a.model.skeleton;
  std::fill(a.marker_point.begin(), a.marker_point.end(), -1);
  for (int b = 0; b < s.bone_count(); ++b) {
    const Hypothesis* h = a.graph.selection(b);
    if (!h) continue;
    const auto& markers = s.bone(b).markers;
    for (int i = 0; i < std::min<int>(kMaxBoneMarkers, markers.size()); ++i)
      if (h->point[i] >= 0) a.marker_point[markers[i]] = h->point[i];
  }
  for (int m = 0; m < s.marker_count(); ++m) {
    a.has_target[m] = a.marker_point[m] >= 0;
    if (a.has_target[m]) a.targets[m] = cloud.point(a.marker_point[m]);
  }
  std::copy(a.params.begin(), a.params.end(), a.prior.begin());
  a.fit = a.fitter.Fit(a.model, a.prior, a.prior_weight, a.targets, a.has_target,
                       options.fit_iterations, a.params);
}

void SkeletonTracker::Impl::LabelPass() {
  label_candidates.clear();
  for (int ai = 0; ai < static_cast<int>(actors.size()); ++ai) {
    ActorState& a = actors[ai];
    if (!a.found) continue;
    const model::Skeleton& s = a.model.skeleton;
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
    Eigen::Vector3d lo = a.pool_lo, hi = a.pool_hi;
    for (int m = 0; m < s.marker_count(); ++m) {
      a.fitted_markers[m] = a.bones[s.marker(m).bone] * s.marker(m).offset;
      const double radius = a.model.label_radius[m];
      lo = lo.cwiseMin(a.fitted_markers[m] - Eigen::Vector3d::Constant(radius));
      hi = hi.cwiseMax(a.fitted_markers[m] + Eigen::Vector3d::Constant(radius));
    }
    // The pool was cut around the prediction; a limb the fit found elsewhere (re-acquired after
    // it moved unseen) takes its markers from beyond it.
    if (!(lo.array() >= a.pool_lo.array()).all() || !(hi.array() <= a.pool_hi.array()).all()) {
      for (int p = 0; p < cloud.size(); ++p) {
        const Eigen::Vector3d& x = cloud.point(p);
        const bool inside_old = (x.array() >= a.pool_lo.array()).all() && (x.array() <= a.pool_hi.array()).all();
        if (!inside_old && cloud.owner(p) < 0 && (x.array() >= lo.array()).all() &&
            (x.array() <= hi.array()).all())
          a.pool.push_back(p);
      }
      a.pool_lo = lo;
      a.pool_hi = hi;
    }
    for (int m = 0; m < s.marker_count(); ++m) {
      if (a.marker_point[m] >= 0) continue;
      const float radius = static_cast<float>(a.model.label_radius[m]);
      for (int p : a.pool) {
        if (cloud.owner(p) >= 0) continue;
        const float d = static_cast<float>((cloud.point(p) - a.fitted_markers[m]).norm());
        if (d < radius && OnLoneMarkerSphere(a, m, p)) label_candidates.push_back({d, ai, m, p});
      }
    }
  }
  std::sort(label_candidates.begin(), label_candidates.end(),
            [](const LabelCandidate& x, const LabelCandidate& y) { return x.distance < y.distance; });
  for (const LabelCandidate& c : label_candidates) {
    ActorState& a = actors[c.actor];
    if (a.marker_point[c.marker] >= 0 || cloud.owner(c.point) >= 0) continue;
    a.marker_point[c.marker] = c.point;
    cloud.Claim(c.point, c.actor, c.marker);
    a.dirty = true;
  }
  for (int ai = 0; ai < static_cast<int>(actors.size()); ++ai)
    if (actors[ai].found) LabelUnambiguous(actors[ai], ai);
}

// See TrackerOptions::spread_unambiguous; markers without a measured spread take no part.
void SkeletonTracker::Impl::LabelUnambiguous(ActorState& a, int actor_index) {
  const model::Skeleton& s = a.model.skeleton;
  for (int m = 0; m < s.marker_count(); ++m) {
    if (a.marker_point[m] >= 0 || a.model.unambiguous_radius[m] <= a.model.label_radius[m]) continue;
    int best = -1;
    double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
    for (int p : a.pool) {
      if (cloud.owner(p) >= 0 || !OnLoneMarkerSphere(a, m, p)) continue;
      const double d = (cloud.point(p) - a.fitted_markers[m]).norm();
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = p;
      } else {
        d2 = std::min(d2, d);
      }
    }
    if (best < 0 || d1 > a.model.unambiguous_radius[m] || d2 < 2 * d1) continue;
    bool nearest = true;
    for (int o = 0; o < s.marker_count() && nearest; ++o)
      nearest = o == m || a.marker_point[o] >= 0 || (cloud.point(best) - a.fitted_markers[o]).norm() >= d1;
    if (!nearest) continue;
    a.marker_point[m] = best;
    cloud.Claim(best, actor_index, m);
    a.dirty = true;
  }
}

bool SkeletonTracker::Impl::VerifyLabels(ActorState& a, int actor_index) {
  const model::Skeleton& s = a.model.skeleton;
  bool outlier = false, any_dropped = false;
  for (int pass = 0; pass < 3; ++pass) {
    for (int m = 0; m < s.marker_count(); ++m) {
      a.has_target[m] = a.marker_point[m] >= 0;
      if (a.has_target[m]) a.targets[m] = cloud.point(a.marker_point[m]);
    }
    if (a.dirty || pass > 0)
      a.fit = a.fitter.Fit(a.model, a.prior, a.prior_weight, a.targets, a.has_target,
                           outlier ? options.fit_iterations : std::max(2, options.fit_iterations / 2),
                           a.params);
    a.dirty = false;
    model::ForwardKinematics(s, a.params.data(), a.bones.data());
    // The worst label in units of its marker's reject radius.
    double worst = 0;
    for (int m = 0; m < s.marker_count(); ++m) {
      a.fitted_markers[m] = a.bones[s.marker(m).bone] * s.marker(m).offset;
      if (a.marker_point[m] >= 0)
        worst = std::max(worst, (cloud.point(a.marker_point[m]) - a.fitted_markers[m]).norm() /
                                    a.model.reject_radius[m]);
    }
    // One label far off (a point of another actor or a ghost taken for an occluded limb) drags
    // the fit, and with it labels that are right past the reject radius: then only the worst
    // go, and the fit runs again without them.
    outlier = worst > 2;
    const double limit = outlier ? 0.5 * worst : 1.0;
    bool dropped = false;
    for (int m = 0; m < s.marker_count(); ++m) {
      const int p = a.marker_point[m];
      if (p < 0 || (cloud.point(p) - a.fitted_markers[m]).norm() <= limit * a.model.reject_radius[m])
        continue;
      cloud.Release(p);
      a.marker_point[m] = -1;
      dropped = true;
    }
    any_dropped |= dropped;
    if (!dropped) break;
  }
  (void)actor_index;
  return any_dropped;
}

void SkeletonTracker::Impl::Finalize(ActorState& a, int actor_index) {
  const model::Skeleton& s = a.model.skeleton;
  int labelled = 0;
  for (int m = 0; m < s.marker_count(); ++m) labelled += a.marker_point[m] >= 0 ? 1 : 0;
  const bool tracking = a.found && labelled >= std::min(options.min_labelled_markers, s.marker_count()) &&
                        a.fit.rms_m <= a.model.max_tracking_rms;
  if (!tracking) {
    ReleaseClaims(actor_index);
    std::fill(a.marker_point.begin(), a.marker_point.end(), -1);
    std::copy(a.last_good.begin(), a.last_good.end(), a.params.begin());
    a.has_track = false;
    a.found = false;
    ++a.lost_frames;
    return;
  }
  // Which joints this frame observed: a bone with labelled markers, and all its ancestors.
  std::fill(a.bone_seen.begin(), a.bone_seen.end(), 0);
  for (int m = 0; m < s.marker_count(); ++m)
    if (a.marker_point[m] >= 0) a.bone_seen[s.marker(m).bone] = 1;
  std::copy(a.bone_seen.begin(), a.bone_seen.end(), a.chain_seen.begin());
  for (int b = s.bone_count() - 1; b > 0; --b)
    if (a.chain_seen[b]) a.chain_seen[s.bone(b).parent] = 1;
  for (int b = 0; b < s.bone_count(); ++b) {
    const model::BoneDef& bone = s.bone(b);
    // A joint with no labelled marker below it was not measured: whatever inverse kinematics
    // or the fit made of it without support, its estimate is the prediction.
    if (!a.chain_seen[b] && !a.initialising)
      for (int k = 0; k < model::JointParameterCount(bone.joint); ++k)
        a.params[bone.first_parameter + k] = a.predicted[bone.first_parameter + k];
    a.unseen_frames[b] = a.bone_seen[b] ? 0 : a.unseen_frames[b] + 1;
    // A joint seen again after a gap jumps to where it went meanwhile: that jump is no velocity.
    // So does a rotation vector taken back to the short way round.
    const bool rewrapped = RewrapRotationVector(bone, a.params.data());
    const bool regained = (a.chain_seen[b] && a.chain_unseen_frames[b] > 0) || rewrapped;
    a.chain_unseen_frames[b] = a.chain_seen[b] ? 0 : a.chain_unseen_frames[b] + 1;
    for (int k = 0; k < model::JointParameterCount(bone.joint); ++k) {
      auto& smoother = a.smoothers[bone.first_parameter + k];
      const double v = a.params[bone.first_parameter + k];
      if (a.initialising || regained) smoother.Reset();
      // An unobserved joint holds still: fed its own level, the trend decays.
      smoother.Update(a.chain_seen[b] || !smoother.initialised() ? v : smoother.Current());
    }
  }
  AdaptOffsets(a);
  std::copy(a.params.begin(), a.params.end(), a.last_good.begin());
  a.has_track = true;
  a.lost_frames = 0;
}

// A marker re-placed between trials sits a centimetre or two from its calibrated offset on the
// bone. Its offset follows a running mean of where it is seen in the bone's frame, bounded so
// that a wrong label cannot drag it: only a label within the marker's label radius, with the
// next nearest point at least twice as far, on a bone posed by two labelled markers or more,
// moves it, by offset_adaptation_rate of its residual (at most rate x label radius per frame);
// and it never leaves the sphere of max_offset_drift_m about the calibrated offset. Only markers
// the calibrator measured (spread_m > 0) adapt: a skeleton without spreads (the simulator's
// truth, an older file) is tracked as it is. A bone
// whose markers moved by a millimetre since its distance table was built gets the table rebuilt
// (in place) and the range tolerance across its joints widened by the drift.
void SkeletonTracker::Impl::AdaptOffsets(ActorState& a) {
  if (options.offset_adaptation_rate <= 0 || a.initialising) return;
  model::Skeleton& s = a.model.skeleton;
  model::ForwardKinematics(s, a.params.data(), a.bones.data());
  for (int b = 0; b < s.bone_count(); ++b) {
    const model::BoneDef& bone = s.bone(b);
    int labelled = 0;
    for (int m : bone.markers) labelled += a.marker_point[m] >= 0;
    if (labelled < 2) continue;
    const Eigen::Isometry3d bone_from_world = a.bones[b].inverse();
    bool moved = false;
    for (int m : bone.markers) {
      const int p = a.marker_point[m];
      if (p < 0 || s.marker(m).spread_m <= 0) continue;
      const Eigen::Vector3d fitted = a.bones[b] * s.marker(m).offset;
      const double r = (cloud.point(p) - fitted).norm();
      if (r > a.model.label_radius[m]) continue;
      bool alone = true;
      for (int q : a.pool)
        if (q != p && (cloud.point(q) - fitted).norm() < std::max(2 * r, a.model.label_radius[m])) alone = false;
      if (!alone) continue;
      const Eigen::Vector3d seen = bone_from_world * cloud.point(p);
      Eigen::Vector3d offset =
          s.marker(m).offset + options.offset_adaptation_rate * (seen - s.marker(m).offset);
      const Eigen::Vector3d drift = offset - a.calibrated_offsets[m];
      if (drift.norm() > options.max_offset_drift_m)
        offset = a.calibrated_offsets[m] + drift * (options.max_offset_drift_m / drift.norm());
      s.set_marker_offset(m, offset);
      moved |= (offset - a.table_offsets[m]).norm() > 0.001;
    }
    if (!moved) continue;
    a.model.tables.UpdateBone(s, b);
    for (int m : bone.markers) a.table_offsets[m] = s.marker(m).offset;
    auto drift_of = [&](int c) {
      double d = 0;
      for (int m : s.bone(c).markers) d = std::max(d, (s.marker(m).offset - a.calibrated_offsets[m]).norm());
      return d;
    };
    for (int c : bone.children)
      a.model.joint_range_tolerance[c] = a.base_range_tolerance[c] + drift_of(b) + drift_of(c);
    if (b > 0)
      a.model.joint_range_tolerance[b] = a.base_range_tolerance[b] + drift_of(b) + drift_of(bone.parent);
  }
}

void SkeletonTracker::Impl::Output(const ActorState& a, ActorFrame* out) const {
  const model::Skeleton& s = a.model.skeleton;
  out->tracking = a.has_track && a.found;
  out->acquired = out->tracking && a.initialising;
  std::copy(a.params.begin(), a.params.end(), out->parameters.begin());
  model::ForwardKinematics(s, a.params.data(), out->world_from_bone.data());
  out->labelled = 0;
  double sum = 0;
  const float sigma = static_cast<float>(std::max(options.sigma_m, 0.3 * options.label_radius_m));
  for (int m = 0; m < s.marker_count(); ++m) {
    const Eigen::Vector3d model_position = out->world_from_bone[s.marker(m).bone] * s.marker(m).offset;
    const int p = out->tracking ? a.marker_point[m] : -1;
    if (p < 0) {
      out->marker_point[m] = -1;
      out->marker_position[m] = model_position;
      out->confidence[m] = 0;
      continue;
    }
    out->marker_point[m] = cloud.input_index(p);
    out->marker_position[m] = cloud.point(p);
    const float r = static_cast<float>((cloud.point(p) - model_position).norm());
    sum += double(r) * r;
    ++out->labelled;
    // Confidence: the residual against the fit's accuracy, times how clearly the point stands
    // apart from the next nearest point to the model marker.
    float second = std::numeric_limits<float>::infinity();
    for (int q : a.pool)
      if (q != p) second = std::min(second, static_cast<float>((cloud.point(q) - model_position).norm()));
    const float separation =
        std::clamp((second - r) / static_cast<float>(options.label_radius_m), 0.f, 1.f);
    out->confidence[m] = std::exp(-0.5f * (r / sigma) * (r / sigma)) * separation;
  }
  out->alignment_rms_m = out->labelled ? std::sqrt(sum / out->labelled) : 0;
}

// --- the frame --------------------------------------------------------------------------------

SkeletonTracker::SkeletonTracker() : impl_(std::make_unique<Impl>()) {}
SkeletonTracker::~SkeletonTracker() = default;

Result<std::unique_ptr<SkeletonTracker>> SkeletonTracker::Create(
    std::vector<model::Skeleton> skeletons, const TrackerOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (skeletons.empty()) return InvalidArgument("tracker: no skeleton given");
  std::set<std::string> names;
  std::unique_ptr<SkeletonTracker> tracker(new SkeletonTracker());
  Impl& impl = *tracker->impl_;
  impl.options = options;
  impl.actors.resize(skeletons.size());
  impl.reach_pool.reserve(options.max_points);
  impl.reach_hypotheses.reserve(options.max_hypotheses);
  for (size_t i = 0; i < skeletons.size(); ++i) {
    if (!names.insert(skeletons[i].name()).second)
      return InvalidArgument("tracker: two skeletons are named '" + skeletons[i].name() + "'");
    Result<ActorModel> model = ActorModel::Build(std::move(skeletons[i]), options);
    if (!model.ok()) return model.status();
    ActorState& a = impl.actors[i];
    a.model = std::move(model).value();
    const model::Skeleton& s = a.model.skeleton;
    const int n = s.parameter_count();
    a.smoothers.assign(n, model::DoubleExponentialSmoother<double>(options.smoothing_alpha));
    for (auto* v : {&a.params, &a.predicted, &a.prior, &a.prior_weight, &a.last_good, &a.trial})
      v->assign(n, 0.0);
    for (const model::BoneDef& bone : s.bones())
      for (int k = 0; k < model::JointParameterCount(bone.joint); ++k) {
        const bool translation = bone.joint == v1::JOINT_TYPE_FREE && k < 3;
        const double w = translation ? options.prior_translation : options.prior_m_per_rad;
        a.prior_weight[bone.first_parameter + k] = w * w;
      }
    a.predicted_bones.resize(s.bone_count());
    a.bones.resize(s.bone_count());
    a.trial_bones.resize(s.bone_count());
    a.predicted_markers.resize(s.marker_count());
    a.fitted_markers.resize(s.marker_count());
    a.unseen_frames.assign(s.bone_count(), 0);
    a.chain_unseen_frames.assign(s.bone_count(), 0);
    a.bone_seen.assign(s.bone_count(), 0);
    a.chain_seen.assign(s.bone_count(), 0);
    a.posed.assign(s.bone_count(), 0);
    a.effector_candidates.assign(s.bone_count(), EffectorCandidates{});
    a.calibrated_offsets.resize(s.marker_count());
    for (int m = 0; m < s.marker_count(); ++m) a.calibrated_offsets[m] = s.marker(m).offset;
    a.table_offsets = a.calibrated_offsets;
    a.base_range_tolerance = a.model.joint_range_tolerance;
    a.graph.Prepare(a.model, std::max(options.max_hypotheses, options.max_hypotheses_initialising) * 2);
    a.fitter.Prepare(a.model);
    a.targets.resize(s.marker_count());
    a.has_target.assign(s.marker_count(), 0);
    a.marker_point.assign(s.marker_count(), -1);
    a.pool.reserve(options.max_points);
    a.confidence.assign(s.marker_count(), 0.f);
    a.ik_chain.reserve(s.bone_count());
    a.ik_markers.reserve(kMaxIkTargets * 2);
    a.ik_targets.reserve(kMaxIkTargets * 2);
  }
  return tracker;
}

void SkeletonTracker::Reset() {
  for (ActorState& a : impl_->actors) {
    a.has_track = false;
    a.lost_frames = 0;
    std::fill(a.unseen_frames.begin(), a.unseen_frames.end(), 0);
    std::fill(a.chain_unseen_frames.begin(), a.chain_unseen_frames.end(), 0);
    for (auto& s : a.smoothers) s.Reset();
    std::fill(a.effector_candidates.begin(), a.effector_candidates.end(), EffectorCandidates{});
  }
}

int SkeletonTracker::actor_count() const { return static_cast<int>(impl_->actors.size()); }
const model::Skeleton& SkeletonTracker::skeleton(int actor) const {
  return impl_->actors[actor].model.skeleton;
}
const TrackerOptions& SkeletonTracker::options() const { return impl_->options; }

namespace {
void SizeOutput(const std::vector<ActorState>& actors, size_t points, TrackedFrame* out) {
  out->actors.resize(actors.size());
  for (size_t i = 0; i < actors.size(); ++i) {
    const model::Skeleton& s = actors[i].model.skeleton;
    ActorFrame& f = out->actors[i];
    f.parameters.resize(s.parameter_count());
    f.world_from_bone.resize(s.bone_count());
    f.marker_point.resize(s.marker_count());
    f.marker_position.resize(s.marker_count());
    f.confidence.resize(s.marker_count());
  }
  out->point_actor.assign(points, -1);
  out->point_marker.assign(points, -1);
}
}  // namespace

Status SkeletonTracker::Track(std::span<const Eigen::Vector3d> points, TrackedFrame* out) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  ++m.frame_index;
  m.summary = {};
  SizeOutput(m.actors, points.size(), out);
  const Status status = m.cloud.Set(points, m.options.max_points, m.options.max_coordinate_m);
  if (!status.ok()) {
    for (size_t i = 0; i < m.actors.size(); ++i) {
      ActorState& a = m.actors[i];
      a.found = false;
      m.Output(a, &out->actors[i]);
    }
    out->summary = m.summary;
    return status;
  }
  m.summary.points = m.cloud.size();
  m.summary.rejected_points = m.cloud.rejected();
  const auto t1 = Clock::now();
  for (ActorState& a : m.actors) m.Predict(a);
  const auto t2 = Clock::now();
  const int actors = static_cast<int>(m.actors.size());
  // Tracked actors first, on every point; then the lost ones on what is left.
  double search_us = 0, pruning_us = 0;
  for (bool tracked : {true, false}) {
    const auto a0 = Clock::now();
    for (int i = 0; i < actors; ++i)
      if (m.actors[i].initialising != tracked) m.Hypotheses(m.actors[i], i);
    const auto a1 = Clock::now();
    m.ResolveConflicts(tracked);
    for (int i = 0; i < actors; ++i)
      if (m.actors[i].initialising != tracked) m.ClaimSelections(i);
    const auto a2 = Clock::now();
    search_us += Micros(a0, a1);
    pruning_us += Micros(a1, a2);
  }
  const auto t3 = Clock::now();
  for (int i = 0; i < actors; ++i) {
    ActorState& a = m.actors[i];
    a.found = m.PoseFromHypotheses(a);
    if (a.found) m.FillIn(a, i);
  }
  const auto t4 = Clock::now();
  for (ActorState& a : m.actors)
    if (a.found) m.FitSelected(a);
  m.LabelPass();
  for (int i = 0; i < actors; ++i)
    if (m.actors[i].found) m.VerifyLabels(m.actors[i], i);
  for (int i = 0; i < actors; ++i)
    if (m.actors[i].found && m.Reacquire(m.actors[i], i)) m.actors[i].dirty = true;
  // Again after the refit with the first labels, after re-acquisition, and after every round
  // that changed labels: new labels move the fit (a forearm's carry its hand into the label
  // radius), and a fit dragged by a wrong label drops right ones with it, which are back within
  // the label radius once the fit has let the wrong one go.
  for (int round = 0; round < 3; ++round) {
    m.LabelPass();
    bool changed = false;
    for (int i = 0; i < actors; ++i)
      if (m.actors[i].found && m.actors[i].dirty) {
        changed = true;
        m.VerifyLabels(m.actors[i], i);
      }
    if (!changed) break;
  }
  for (int i = 0; i < actors; ++i) m.Finalize(m.actors[i], i);
  for (int i = 0; i < actors; ++i) {
    m.Output(m.actors[i], &out->actors[i]);
    const ActorFrame& f = out->actors[i];
    for (size_t k = 0; k < f.marker_point.size(); ++k)
      if (f.marker_point[k] >= 0) {
        out->point_actor[f.marker_point[k]] = i;
        out->point_marker[f.marker_point[k]] = static_cast<int>(k);
      }
  }
  const auto t5 = Clock::now();
  m.summary.prepare_us = Micros(t0, t1);
  m.summary.prediction_us = Micros(t1, t2);
  m.summary.clique_search_us = search_us;
  m.summary.pruning_us = pruning_us;
  m.summary.fill_in_us = Micros(t3, t4);
  m.summary.posture_us = Micros(t4, t5);
  m.summary.total_us = Micros(t0, t5);
  out->summary = m.summary;
  return Status::Ok();
}

}  // namespace mocap::tracker
