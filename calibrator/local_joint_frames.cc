#include "calibrator/local_joint_frames.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibrator/bone_motion.h"
#include "calibrator/marker_clustering.h"

namespace mocap::calibrator {
namespace {

// The two groups complete linkage on the distance std ends with (the last merge undone): the
// split of a bone along its least rigid seam.
std::vector<std::vector<int>> LeastRigidSplit(const Eigen::MatrixXd& stddev,
                                              const std::vector<int>& markers) {
  const int n = static_cast<int>(markers.size());
  Eigen::MatrixXd s(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) s(i, j) = stddev(markers[i], markers[j]);
  std::vector<std::vector<std::vector<int>>> by_k(n + 1);
  Agglomerate(s, &by_k);
  std::vector<std::vector<int>> groups = by_k[2];
  for (auto& group : groups)
    for (int& m : group) m = markers[m];
  return groups;
}

}  // namespace

void SolveJointsInLocalFrames(const LabelledSequence& sequence, const Eigen::MatrixXd& stddev,
                              const std::vector<std::vector<int>>& markers_of_bone,
                              const JointEstimationOptions& joint_options,
                              const LocalJointFramesOptions& options,
                              std::vector<JointEstimate>* joints,
                              LocalJointFramesSummary* summary) {
  LocalJointFramesSummary local;
  LocalJointFramesSummary& sum = summary ? *summary : local;
  sum = LocalJointFramesSummary{};
  const int bones = static_cast<int>(markers_of_bone.size());
  // Per bone: the motions of its pieces (none when it is left whole).
  std::vector<std::vector<BoneMotion>> pieces(bones);
  std::vector<BoneMotion> whole(bones);
  std::vector<char> whole_done(bones, 0);
  for (int b = 0; b < bones; ++b) {
    if (static_cast<int>(markers_of_bone[b].size()) < options.min_markers) continue;
    for (const auto& piece : LeastRigidSplit(stddev, markers_of_bone[b])) {
      if (piece.size() < 3) {
        pieces[b].clear();
        break;
      }
      BoneMotion motion = EstimateBoneMotion(sequence, piece);
      if (motion.rigid) pieces[b].push_back(std::move(motion));
    }
  }
  auto motion_of = [&](int b) -> const BoneMotion& {
    if (!whole_done[b]) {
      whole[b] = EstimateBoneMotion(sequence, markers_of_bone[b]);
      whole_done[b] = 1;
    }
    return whole[b];
  };
  const std::vector<int> samples =
      SampleFrames(sequence, joint_options.sample_frames, joint_options.seed);
  for (JointEstimate& joint : *joints) {
    if (!std::isfinite(joint.cost_m) || joint.hinge) continue;
    JointEstimate best = joint;
    for (const bool split_a : {true, false}) {
      const int split = split_a ? joint.bone_a : joint.bone_b;
      const int other = split_a ? joint.bone_b : joint.bone_a;
      if (pieces[split].empty()) continue;
      for (const BoneMotion& piece : pieces[split]) {
        const BoneMotion& a = split_a ? piece : motion_of(other);
        const BoneMotion& b = split_a ? motion_of(other) : piece;
        JointEstimate initial = SolveJoint(sequence, a, b, samples, joint_options);
        if (!initial.feasible || !std::isfinite(initial.cost_m)) continue;
        JointEstimate all = SolveJointAllFrames(sequence, a, b, joint_options, initial);
        all.bone_a = joint.bone_a;
        all.bone_b = joint.bone_b;
        if (std::isfinite(all.cost_m) && all.cost_m < options.min_cost_ratio * joint.cost_m &&
            all.cost_m < best.cost_m)
          best = std::move(all);
      }
    }
    if (best.cost_m < joint.cost_m) {
      sum.cost_before_m.push_back(joint.cost_m);
      sum.cost_after_m.push_back(best.cost_m);
      ++sum.joints_moved;
      joint = std::move(best);
    }
  }
  // A joint re-solved here is as free along a one-axis motion's axis as it was before: the
  // rule for such joints comes after the last solve.
  if (options.place_one_axis_joints)
    PlaceOneAxisJoints(sequence, markers_of_bone, options.one_axis, joints, &sum.one_axis);
}

}  // namespace mocap::calibrator
