#include "calibrator/marker_spread.h"

#include <Eigen/Geometry>
#include <cmath>

namespace mocap::calibrator {
namespace {

// The fit points of one bone in one frame: bone-frame positions and their world observations;
// `marker` is the model marker of a point, -1 for a joint centre.
struct FitPoints {
  std::vector<Eigen::Vector3d> local, world;
  std::vector<int> marker;
  void Clear() {
    local.clear();
    world.clear();
    marker.clear();
  }
  void Add(const Eigen::Vector3d& l, const Eigen::Vector3d& w, int m) {
    local.push_back(l);
    world.push_back(w);
    marker.push_back(m);
  }
  int size() const { return static_cast<int>(local.size()); }
};

// Per bone: (bone-frame point, joint trajectory) of its own joint centre (the frame's origin)
// and of its children's (their rest offsets).
using JointPoints = std::vector<std::vector<std::pair<Eigen::Vector3d, const JointTrajectory*>>>;

JointPoints JointCentresOfBones(const model::Skeleton& skeleton,
                                const std::vector<JointTrajectory>& joints) {
  JointPoints out(skeleton.bone_count());
  for (const JointTrajectory& j : joints) {
    const int b = skeleton.FindBone(j.bone);
    if (b < 0) continue;
    out[b].push_back({Eigen::Vector3d::Zero(), &j});
    const int parent = skeleton.bone(b).parent;
    if (parent >= 0) out[parent].push_back({skeleton.bone(b).rest_offset, &j});
  }
  return out;
}

}  // namespace

MarkerSpreadSummary MeasureMarkerSpread(const LabelledSequence& labelled,
                                        const std::vector<std::string>& model_marker_of,
                                        const std::vector<JointTrajectory>& joints,
                                        const MarkerSpreadOptions& options,
                                        model::Skeleton* skeleton) {
  MarkerSpreadSummary summary;
  const model::Skeleton& s = *skeleton;
  summary.frames_fitted.assign(s.bone_count(), 0);
  // Labelled trajectory of every model marker (-1: none).
  std::vector<int> track_of(s.marker_count(), -1);
  for (size_t i = 0; i < model_marker_of.size() && i < labelled.positions.size(); ++i)
    if (!model_marker_of[i].empty()) {
      const int m = s.FindMarker(model_marker_of[i]);
      if (m >= 0) track_of[m] = static_cast<int>(i);
    }
  const JointPoints centres = JointCentresOfBones(s, joints);
  std::vector<double> sum2(s.marker_count(), 0.0);
  std::vector<int> frames(s.marker_count(), 0);
  FitPoints fit;
  for (int b = 0; b < s.bone_count(); ++b) {
    for (int k = 0; k < labelled.frame_count; ++k) {
      fit.Clear();
      for (int m : s.bone(b).markers)
        if (track_of[m] >= 0 && labelled.present(track_of[m], k))
          fit.Add(s.marker(m).offset, labelled.positions[track_of[m]][k], m);
      const int present = fit.size();
      if (present == 0) continue;
      // Joint centres pose a bone its markers alone do not; they are estimates themselves, so
      // they take part only then.
      if (present < 3)
        for (const auto& [local, trajectory] : centres[b])
          if (k < static_cast<int>(trajectory->world.size()) && IsPresent(trajectory->world[k]))
            fit.Add(local, trajectory->world[k], -1);
      if (fit.size() < std::max(3, options.min_points)) continue;
      Eigen::Matrix3Xd from(3, fit.size()), to(3, fit.size());
      for (int i = 0; i < fit.size(); ++i) {
        from.col(i) = fit.local[i];
        to.col(i) = fit.world[i];
      }
      const Eigen::Matrix4d world_from_bone = Eigen::umeyama(from, to, false);
      if (!world_from_bone.allFinite()) continue;
      const Eigen::Isometry3d pose(world_from_bone);
      ++summary.frames_fitted[b];
      for (int i = 0; i < present; ++i) {
        sum2[fit.marker[i]] += (pose * fit.local[i] - fit.world[i]).squaredNorm();
        ++frames[fit.marker[i]];
      }
    }
  }
  for (int b = 0; b < s.bone_count(); ++b) {
    double bone_sum2 = 0;
    int bone_samples = 0;
    for (int m : s.bone(b).markers) {
      if (frames[m] < options.min_frames) continue;
      skeleton->set_marker_spread(m, std::sqrt(sum2[m] / frames[m]));
      ++summary.markers_measured;
      bone_sum2 += sum2[m];
      bone_samples += frames[m];
    }
    if (bone_samples == 0) continue;
    const double rms = std::sqrt(bone_sum2 / bone_samples);
    skeleton->set_bone_fit_rms(b, rms);
    ++summary.bones_measured;
    if (rms > summary.least_rigid_rms_m) {
      summary.least_rigid_rms_m = rms;
      summary.least_rigid_bone = s.bone(b).name;
    }
  }
  return summary;
}

}  // namespace mocap::calibrator
