#include "calibrator/skeleton_parameters.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "calibrator/bone_motion.h"
#include "services/model/kinematics.h"

namespace mocap::calibrator {
namespace {

// Mean of the largest consensus set: samples within `tolerance` of a hypothesis sample.
template <typename V>
V RansacMean(const std::vector<V>& samples, double tolerance, int iterations, uint64_t seed,
             double* inlier_fraction, double* rms) {
  auto dist = [](const V& a, const V& b) {
    if constexpr (std::is_same_v<V, double>) return std::abs(a - b);
    else return (a - b).norm();
  };
  V best{};
  if constexpr (!std::is_same_v<V, double>) best = V::Zero();
  if (samples.empty()) return best;
  std::mt19937_64 rng(seed);
  const size_t stride = std::max<size_t>(1, samples.size() / 1500);
  size_t best_count = 0;
  for (int it = 0; it < iterations; ++it) {
    const V& h = samples[std::uniform_int_distribution<size_t>(0, samples.size() - 1)(rng)];
    size_t count = 0;
    for (size_t i = 0; i < samples.size(); i += stride) count += dist(samples[i], h) < tolerance;
    if (count > best_count) {
      best_count = count;
      best = h;
    }
  }
  // Two refinements: the mean of the inliers of the current estimate.
  for (int pass = 0; pass < 2; ++pass) {
    V sum{};
    if constexpr (!std::is_same_v<V, double>) sum = V::Zero();
    size_t n = 0;
    double sq = 0;
    for (const V& s : samples)
      if (dist(s, best) < tolerance) {
        sum = sum + s;
        ++n;
        sq += dist(s, best) * dist(s, best);
      }
    if (n == 0) break;
    best = sum / static_cast<double>(n);
    if (inlier_fraction) *inlier_fraction = static_cast<double>(n) / samples.size();
    if (rms) *rms = std::sqrt(sq / n);
  }
  return best;
}

// Pose of one bone over the sequence.
struct BonePose {
  bool oriented = false;
  std::vector<Eigen::Isometry3d> world_from_bone;
  std::vector<char> valid;
};


// Joint type and limits from the relative rotations seen (both bones need an orientation).
void SetJointType(const BonePose& parent, const BonePose& child, const SkeletonParametersOptions& o,
                  v1::Bone* bone, BoneParameters* report) {
  if (!parent.oriented || !child.oriented) return;
  std::vector<Eigen::Quaterniond> relative;
  std::vector<Eigen::Vector3d> vectors;
  for (size_t f = 0; f < parent.valid.size(); ++f) {
    if (!parent.valid[f] || !child.valid[f]) continue;
    const Eigen::Quaterniond q(parent.world_from_bone[f].linear().transpose() *
                               child.world_from_bone[f].linear());
    relative.push_back(q.normalized());
    vectors.push_back(model::RotationVectorFromQuaternion(relative.back()));
    report->motion_rad = std::max(report->motion_rad, vectors.back().norm());
  }
  if (vectors.size() < 10) return;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& v : vectors) scatter += v * v.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter / vectors.size());
  const Eigen::Vector3d spread = eig.eigenvalues().cwiseMax(0).cwiseSqrt();  // ascending
  model::BoneDef def;
  if (report->motion_rad >= o.min_motion_rad && spread[1] < o.hinge_ratio * spread[2]) {
    def.joint = v1::JOINT_TYPE_HINGE;
    def.axes = {eig.eigenvectors().col(2).normalized()};
  } else if (report->motion_rad >= o.min_motion_rad && spread[0] < o.hinge_ratio * spread[2]) {
    def.joint = v1::JOINT_TYPE_UNIVERSAL;
    def.axes = {eig.eigenvectors().col(2).normalized(), eig.eigenvectors().col(1).normalized()};
  } else {
    def.joint = v1::JOINT_TYPE_BALL;
  }
  bone->set_joint(def.joint);
  bone->clear_axes();
  for (const auto& a : def.axes) model::ToProto(a, bone->add_axes());
  report->joint = def.joint;
  if (!o.set_limits || report->motion_rad < o.min_motion_rad) return;
  const int dof = model::JointRotationCount(def.joint);
  std::vector<double> lo(dof, 1e9), hi(dof, -1e9), params(dof);
  for (const auto& q : relative) {
    model::SetJointRotation(def, q, params.data());
    for (int k = 0; k < dof; ++k) {
      lo[k] = std::min(lo[k], params[k]);
      hi[k] = std::max(hi[k], params[k]);
    }
  }
  bone->clear_limits();
  for (int k = 0; k < dof; ++k) {
    v1::JointLimit* limit = bone->add_limits();
    limit->set_min_rad(std::max(-M_PI, lo[k] - o.limit_margin_rad));
    limit->set_max_rad(std::min(M_PI, hi[k] + o.limit_margin_rad));
  }
}

}  // namespace

int ChooseRestFrame(const LabelledSequence& sequence) {
  const int window = std::min(sequence.frame_count, std::max(1, static_cast<int>(sequence.rate_hz)));
  int best = 0, best_seen = -1;
  for (int f = 0; f < window; ++f) {
    int seen = 0;
    for (int m = 0; m < sequence.marker_count(); ++m) seen += sequence.present(m, f);
    if (seen > best_seen) {
      best_seen = seen;
      best = f;
    }
  }
  return best;
}

Result<model::Skeleton> BuildSkeleton(const LabelledSequence& sequence,
                                      const std::vector<std::vector<int>>& markers_of_bone,
                                      const BoneTree& tree,
                                      const std::vector<std::vector<Eigen::Vector3d>>& joints,
                                      const SkeletonParametersOptions& o,
                                      SkeletonParametersSummary* summary,
                                      std::vector<std::string>* marker_names) {
  const int nb = static_cast<int>(markers_of_bone.size());
  const int frames = sequence.frame_count;
  summary->rest_frame = ChooseRestFrame(sequence);
  const int rest = summary->rest_frame;
  std::vector<std::vector<int>> children(nb);
  for (int b : tree.order)
    if (tree.parent[b] >= 0) children[tree.parent[b]].push_back(b);

  // Per bone: the trajectories of everything fixed to it, and its pose per frame.
  std::vector<BonePose> poses(nb);
  std::vector<LabelledSequence> points(nb);
  for (int b : tree.order) {
    LabelledSequence& p = points[b];
    p.frame_count = frames;
    p.rate_hz = sequence.rate_hz;
    for (int m : markers_of_bone[b]) p.positions.push_back(sequence.positions[m]);
    if (tree.parent[b] >= 0) p.positions.push_back(joints[tree.joint_of[b]]);
    for (int c : children[b]) p.positions.push_back(joints[tree.joint_of[c]]);
    std::vector<int> all(p.positions.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    const BoneMotion motion = EstimateBoneMotion(p, all);
    BonePose& pose = poses[b];
    pose.world_from_bone.assign(frames, Eigen::Isometry3d::Identity());
    pose.valid.assign(frames, 0);
    // The origin: the parent joint, or for the root the centroid of its child joints.
    const int nm = static_cast<int>(markers_of_bone[b].size());
    if (!motion.rigid) continue;
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    if (tree.parent[b] >= 0) {
      origin = motion.shape[nm];
    } else {
      const int first = nm, count = static_cast<int>(children[b].size());
      for (int i = 0; i < count; ++i) origin += motion.shape[first + i];
      origin = count ? Eigen::Vector3d(origin / count) : Eigen::Vector3d::Zero();
    }
    int ref = -1;
    for (int d = 0; d < frames && ref < 0; ++d) {
      if (rest - d >= 0 && motion.valid[rest - d]) ref = rest - d;
      else if (rest + d < frames && motion.valid[rest + d]) ref = rest + d;
    }
    if (ref < 0) continue;
    const Eigen::Matrix3d rest_rotation = motion.world_from_local[ref].linear();
    Eigen::Isometry3d local_from_bone = Eigen::Isometry3d::Identity();
    local_from_bone.translation() = origin;
    local_from_bone.linear() = rest_rotation.transpose();
    pose.oriented = true;
    for (int f = 0; f < frames; ++f)
      if (motion.valid[f]) {
        pose.world_from_bone[f] = motion.world_from_local[f] * local_from_bone;
        pose.valid[f] = 1;
      }
  }

  v1::SkeletonModel model;
  model.set_name(o.name);
  int marker_index = 0;
  if (marker_names) marker_names->assign(sequence.marker_count(), "");
  uint64_t seed = 7;
  for (int b : tree.order) {
    BoneParameters report;
    report.name = tree.names[b];
    report.markers = static_cast<int>(markers_of_bone[b].size());
    v1::Bone* bone = model.add_bones();
    bone->set_name(tree.names[b]);
    const int parent = tree.parent[b];
    if (parent >= 0) bone->set_parent(tree.names[parent]);
    bone->set_joint(parent < 0 ? v1::JOINT_TYPE_FREE : v1::JOINT_TYPE_BALL);
    model::ToProto(Eigen::Quaterniond::Identity(), bone->mutable_rest_rotation());
    // Offsets of a trajectory in this bone's frame.
    auto offset = [&](int bone_index, const std::vector<Eigen::Vector3d>& trajectory,
                      const Eigen::Vector3d& origin_at_rest, const std::vector<Eigen::Vector3d>*
                      origin_track, double* inliers, double* rms) -> Eigen::Vector3d {
      const BonePose& pose = poses[bone_index];
      if (pose.oriented) {
        std::vector<Eigen::Vector3d> samples;
        for (int f = 0; f < frames; ++f)
          if (pose.valid[f] && IsPresent(trajectory[f]))
            samples.push_back(pose.world_from_bone[f].inverse() * trajectory[f]);
        return RansacMean(samples, o.ransac_tolerance_m, o.ransac_iterations, ++seed, inliers, rms);
      }
      // No orientation: the averaged distance along the direction seen at rest.
      std::vector<double> lengths;
      Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
      bool have_direction = false;
      for (int d = 0; d < frames && !have_direction; ++d)
        for (int f : {rest - d, rest + d}) {
          if (f < 0 || f >= frames || have_direction) continue;
          const Eigen::Vector3d origin = origin_track ? (*origin_track)[f] : origin_at_rest;
          if (IsPresent(trajectory[f]) && IsPresent(origin) &&
              (trajectory[f] - origin).norm() > 1e-6) {
            direction = (trajectory[f] - origin).normalized();
            have_direction = true;
          }
        }
      for (int f = 0; f < frames; ++f) {
        const Eigen::Vector3d origin = origin_track ? (*origin_track)[f] : origin_at_rest;
        if (IsPresent(trajectory[f]) && IsPresent(origin))
          lengths.push_back((trajectory[f] - origin).norm());
      }
      const double length =
          RansacMean(lengths, o.ransac_tolerance_m, o.ransac_iterations, ++seed, inliers, rms);
      return length * direction;
    };
    const std::vector<Eigen::Vector3d>* origin_track =
        parent >= 0 ? &joints[tree.joint_of[b]] : nullptr;
    Eigen::Vector3d root_origin = Eigen::Vector3d::Zero();
    if (parent < 0 && !poses[b].oriented) {
      // A root without orientation: its marker centroid at rest.
      int n = 0;
      for (int m : markers_of_bone[b])
        if (sequence.present(m, rest)) {
          root_origin += sequence.positions[m][rest];
          ++n;
        }
      root_origin /= std::max(1, n);
    }
    if (parent >= 0) {
      const Eigen::Vector3d rest_offset =
          offset(parent, joints[tree.joint_of[b]], Eigen::Vector3d::Zero(),
                 tree.parent[parent] >= 0 ? &joints[tree.joint_of[parent]] : nullptr, nullptr,
                 nullptr);
      model::ToProto(rest_offset, bone->mutable_rest_offset());
    }
    // Markers.
    double sq = 0, outliers = 0;
    for (int m : markers_of_bone[b]) {
      double inliers = 1, rms = 0;
      const Eigen::Vector3d off =
          offset(b, sequence.positions[m], root_origin, origin_track, &inliers, &rms);
      sq += rms * rms;
      outliers += 1 - inliers;
      v1::ModelMarker* marker = model.add_markers();
      const std::string name = o.marker_prefix + std::to_string(marker_index++);
      marker->set_name(name);
      marker->set_bone(tree.names[b]);
      model::ToProto(off, marker->mutable_offset());
      if (marker_names) (*marker_names)[m] = name;
    }
    if (report.markers) {
      report.marker_rms_m = std::sqrt(sq / report.markers);
      report.outlier_fraction = outliers / report.markers;
    }
    // Length: to the farthest child joint, or for a leaf to the farthest marker.
    double length = 0;
    for (int c : children[b]) {
      const Eigen::Vector3d off = offset(b, joints[tree.joint_of[c]], root_origin, origin_track,
                                         nullptr, nullptr);
      length = std::max(length, off.norm());
    }
    if (children[b].empty())
      for (int i = 0; i < model.markers_size(); ++i)
        if (model.markers(i).bone() == tree.names[b])
          length = std::max(length, model::ToEigen(model.markers(i).offset()).norm());
    bone->set_length_m(length);
    if (parent >= 0) {
      SetJointType(poses[parent], poses[b], o, bone, &report);
      if (poses[parent].oriented && poses[b].oriented && report.motion_rad < o.min_motion_rad)
        summary->warnings.push_back("joint " + tree.names[b] + " barely moved (" +
                                    std::to_string(report.motion_rad * 180 / M_PI) +
                                    " degrees at most): its centre and type are uncertain");
    }
    report.length_m = length;
    summary->bones.push_back(report);
  }
  (void)children;
  Result<model::Skeleton> skeleton = model::Skeleton::FromProto(model);
  if (!skeleton.ok()) return Internal("calibrated skeleton is invalid: " + skeleton.status().message());
  return skeleton;
}

}  // namespace mocap::calibrator
