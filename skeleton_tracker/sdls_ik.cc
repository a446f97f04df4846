#include "skeleton_tracker/sdls_ik.h"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>

#include "services/model/kinematics.h"
#include "skeleton_tracker/posture_fit.h"

namespace mocap::tracker {
namespace {

using JacobianMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3 * kMaxIkTargets, kMaxIkParameters>;
using ErrorVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3 * kMaxIkTargets, 1>;
using StepVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxIkParameters, 1>;

// Scales `v` down so that its largest component is at most `limit` (Buss and Kim's ClampMaxAbs).
template <typename V>
void ClampMaxAbs(V& v, double limit) {
  const double m = v.template lpNorm<Eigen::Infinity>();
  if (m > limit) v *= limit / m;
}

double Rms(const model::Skeleton& s, const Eigen::Isometry3d* pose, std::span<const int> markers,
           std::span<const Eigen::Vector3d> targets, int count) {
  double sum = 0;
  for (int i = 0; i < count; ++i)
    sum += (pose[s.marker(markers[i]).bone] * s.marker(markers[i]).offset - targets[i]).squaredNorm();
  return count ? std::sqrt(sum / count) : 0;
}

}  // namespace

IkSummary SolveChainSdls(const ActorModel& model, std::span<const int> chain, int effector,
                         std::span<const int> markers, std::span<const Eigen::Vector3d> targets,
                         int iterations, std::span<double> params) {
  const model::Skeleton& s = model.skeleton;
  IkSummary summary;
  const int targets_used = std::min<int>({static_cast<int>(markers.size()),
                                          static_cast<int>(targets.size()), kMaxIkTargets});
  std::array<int, kMaxIkParameters> bone_of{}, local_of{};
  int n = 0;
  for (int b : chain)
    for (int j = 0; j < model::JointParameterCount(s.bone(b).joint) && n < kMaxIkParameters; ++j) {
      bone_of[n] = b;
      local_of[n] = j;
      ++n;
    }
  std::array<Eigen::Isometry3d, 64> pose_storage;
  if (s.bone_count() > static_cast<int>(pose_storage.size()) || targets_used == 0 || n == 0)
    return summary;
  Eigen::Isometry3d* pose = pose_storage.data();
  model::ForwardKinematics(s, params.data(), pose);
  summary.initial_rms_m = Rms(s, pose, markers, targets, targets_used);
  const double gamma_max = M_PI / 4;  // Buss and Kim's maximum joint change per step
  JacobianMatrix jacobian(3 * targets_used, n);
  ErrorVector error(3 * targets_used);
  StepVector step(n), phi(n);
  std::array<Eigen::Vector3d, 6> columns;
  for (int it = 0; it < iterations; ++it) {
    for (int t = 0; t < targets_used; ++t) {
      const model::MarkerDef& m = s.marker(markers[t]);
      const Eigen::Vector3d x = pose[m.bone] * m.offset;
      error.segment<3>(3 * t) = targets[t] - x;
      for (int c = 0; c < n; ++c) {
        const model::BoneDef& bone = s.bone(bone_of[c]);
        // Only bones on the marker's chain move it.
        const bool moves = std::find(model.chain[m.bone].begin(), model.chain[m.bone].end(),
                                     bone_of[c]) != model.chain[m.bone].end();
        if (!moves) {
          jacobian.block<3, 1>(3 * t, c).setZero();
          continue;
        }
        JointJacobianColumns(bone, pose[bone_of[c]], params.data(), x, columns.data());
        jacobian.block<3, 1>(3 * t, c) = columns[local_of[c]];
      }
    }
    if (error.norm() < 1e-6) break;
    Eigen::JacobiSVD<JacobianMatrix> svd(jacobian, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sigma = svd.singularValues();
    // rho_j: how far joint j moves all targets per radian (norms of the Jacobian's 3-blocks).
    StepVector rho(n);
    for (int c = 0; c < n; ++c) {
      rho(c) = 0;
      for (int t = 0; t < targets_used; ++t) rho(c) += jacobian.block<3, 1>(3 * t, c).norm();
    }
    step.setZero();
    for (int i = 0; i < sigma.size(); ++i) {
      if (sigma(i) < 1e-9) continue;
      const auto u = svd.matrixU().col(i);
      const auto v = svd.matrixV().col(i);
      const double alpha = u.dot(error);
      double big_n = 0;
      for (int t = 0; t < targets_used; ++t) big_n += u.segment<3>(3 * t).norm();
      double big_m = 0;
      for (int c = 0; c < n; ++c) big_m += std::abs(v(c)) * rho(c);
      big_m /= sigma(i);
      const double gamma = big_m > 0 ? std::min(1.0, big_n / big_m) * gamma_max : gamma_max;
      phi = (alpha / sigma(i)) * v;
      ClampMaxAbs(phi, gamma);
      step += phi;
    }
    ClampMaxAbs(step, gamma_max);
    // Apply per bone through the manifold increment.
    for (int c = 0; c < n;) {
      const model::BoneDef& bone = s.bone(bone_of[c]);
      std::array<double, 6> delta{};
      int k = 0;
      while (c + k < n && bone_of[c + k] == bone_of[c]) {
        delta[local_of[c + k]] = step(c + k);
        ++k;
      }
      ApplyJointIncrement(bone, delta.data(), params.data());
      c += k;
    }
    model::ClampToLimits(s, params);
    model::ForwardKinematics(s, params.data(), pose);
    summary.iterations = it + 1;
  }
  summary.final_rms_m = Rms(s, pose, markers, targets, targets_used);
  (void)effector;
  return summary;
}

}  // namespace mocap::tracker
