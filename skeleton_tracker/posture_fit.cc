#include "skeleton_tracker/posture_fit.h"

#include <algorithm>
#include <cmath>

#include "services/model/kinematics.h"

namespace mocap::tracker {

using model::BoneDef;

void JointJacobianColumns(const BoneDef& bone, const Eigen::Isometry3d& world,
                          const double* params, const Eigen::Vector3d& x, Eigen::Vector3d* columns) {
  const Eigen::Matrix3d& r = world.linear();
  const Eigen::Vector3d d = x - world.translation();
  const double* p = params + bone.first_parameter;
  switch (bone.joint) {
    case v1::JOINT_TYPE_FREE:
      for (int k = 0; k < 3; ++k) {
        columns[k] = Eigen::Vector3d::Unit(k);
        columns[3 + k] = r.col(k).cross(d);
      }
      break;
    case v1::JOINT_TYPE_BALL:
      for (int k = 0; k < 3; ++k) columns[k] = r.col(k).cross(d);
      break;
    case v1::JOINT_TYPE_HINGE: columns[0] = (r * bone.axes[0]).cross(d); break;
    case v1::JOINT_TYPE_UNIVERSAL: {
      // R(q) = R(a0, t0) R(a1, t1): t1 turns about its own axis in the bone frame, t0 about a0
      // as seen before the second rotation.
      const Eigen::Vector3d a0 = model::AxisRotation(bone.axes[1], -p[1]) * bone.axes[0];
      columns[0] = (r * a0).cross(d);
      columns[1] = (r * bone.axes[1]).cross(d);
      break;
    }
    default: break;
  }
}

Eigen::Vector3d ContinuousRotationVector(const Eigen::Vector3d& v, const Eigen::Vector3d& reference) {
  const double angle = v.norm();
  if (angle < 1e-9) return v;
  const Eigen::Vector3d axis = v / angle;
  // v + 2 pi k axis is the same rotation for every integer k; pick the nearest to reference.
  const double k = std::round((axis.dot(reference) - angle) / (2 * M_PI));
  return v + 2 * M_PI * k * axis;
}

namespace {
void TurnRotationVector(double* v, const double* delta) {
  const Eigen::Vector3d old(v[0], v[1], v[2]);
  const Eigen::Quaterniond q =
      model::QuaternionFromRotationVector(v) * model::QuaternionFromRotationVector(delta);
  const Eigen::Vector3d next =
      ContinuousRotationVector(model::RotationVectorFromQuaternion(q), old);
  v[0] = next.x();
  v[1] = next.y();
  v[2] = next.z();
}
}  // namespace

void ApplyJointIncrement(const BoneDef& bone, const double* delta, double* params) {
  double* p = params + bone.first_parameter;
  switch (bone.joint) {
    case v1::JOINT_TYPE_FREE:
      for (int k = 0; k < 3; ++k) p[k] += delta[k];
      TurnRotationVector(p + 3, delta + 3);
      break;
    case v1::JOINT_TYPE_BALL: TurnRotationVector(p, delta); break;
    case v1::JOINT_TYPE_HINGE: p[0] += delta[0]; break;
    case v1::JOINT_TYPE_UNIVERSAL:
      p[0] += delta[0];
      p[1] += delta[1];
      break;
    default: break;
  }
}

void PostureFitter::Prepare(const ActorModel& model) {
  const int n = model.skeleton.parameter_count();
  normal_.setZero(n, n);
  gradient_.setZero(n);
  delta_.setZero(n);
  diagonal_.setZero(n);
  ldlt_ = Eigen::LDLT<Eigen::MatrixXd>(n);
  trial_.assign(n, 0.0);
  pose_.resize(model.skeleton.bone_count());
  columns_.resize(model.max_chain_parameters);
  column_index_.resize(model.max_chain_parameters);
}

double PostureFitter::Cost(const ActorModel& model, std::span<const double> prior,
                           std::span<const double> prior_weight,
                           std::span<const Eigen::Vector3d> targets,
                           std::span<const uint8_t> has_target, std::span<const double> params) {
  const model::Skeleton& s = model.skeleton;
  model::ForwardKinematics(s, params.data(), pose_.data());
  double cost = 0;
  for (int m = 0; m < s.marker_count(); ++m) {
    if (!has_target[m]) continue;
    cost += (pose_[s.marker(m).bone] * s.marker(m).offset - targets[m]).squaredNorm();
  }
  for (size_t k = 0; k < params.size(); ++k) {
    const double e = params[k] - prior[k];
    cost += prior_weight[k] * e * e;
  }
  return cost;
}

void PostureFitter::BuildNormalEquations(const ActorModel& model, std::span<const double> prior,
                                         std::span<const double> prior_weight,
                                         std::span<const Eigen::Vector3d> targets,
                                         std::span<const uint8_t> has_target,
                                         std::span<const double> params) {
  const model::Skeleton& s = model.skeleton;
  model::ForwardKinematics(s, params.data(), pose_.data());
  normal_.setZero();
  gradient_.setZero();
  for (int m = 0; m < s.marker_count(); ++m) {
    if (!has_target[m]) continue;
    const int b = s.marker(m).bone;
    const Eigen::Vector3d x = pose_[b] * s.marker(m).offset;
    const Eigen::Vector3d r = x - targets[m];
    int k = 0;
    for (int a : model.chain[b]) {
      const BoneDef& bone = s.bone(a);
      JointJacobianColumns(bone, pose_[a], params.data(), x, columns_.data() + k);
      for (int j = 0; j < model::JointParameterCount(bone.joint); ++j)
        column_index_[k + j] = bone.first_parameter + j;
      k += model::JointParameterCount(bone.joint);
    }
    // Only the upper triangle; the chain's parameters are in ascending order.
    for (int u = 0; u < k; ++u) {
      const int iu = column_index_[u];
      gradient_(iu) += columns_[u].dot(r);
      for (int v = u; v < k; ++v) normal_(iu, column_index_[v]) += columns_[u].dot(columns_[v]);
    }
  }
  for (size_t k = 0; k < params.size(); ++k) {
    normal_(k, k) += prior_weight[k];
    gradient_(k) += prior_weight[k] * (params[k] - prior[k]);
  }
  normal_.triangularView<Eigen::StrictlyLower>() = normal_.transpose();
}

PostureFitter::Summary PostureFitter::Fit(const ActorModel& model, std::span<const double> prior,
                                          std::span<const double> prior_weight,
                                          std::span<const Eigen::Vector3d> targets,
                                          std::span<const uint8_t> has_target, int max_iterations,
                                          std::span<double> params) {
  const model::Skeleton& s = model.skeleton;
  const int n = s.parameter_count();
  Summary summary;
  for (int m = 0; m < s.marker_count(); ++m) summary.observations += has_target[m] ? 1 : 0;
  double cost = Cost(model, prior, prior_weight, targets, has_target, params);
  double lambda = 1e-4;
  for (int it = 0; it < max_iterations; ++it) {
    BuildNormalEquations(model, prior, prior_weight, targets, has_target, params);
    diagonal_ = normal_.diagonal().cwiseMax(1e-9);
    bool accepted = false;
    double applied = 0;
    for (int attempt = 0; attempt < 4 && !accepted; ++attempt) {
      normal_.diagonal() += (lambda - applied) * diagonal_;
      applied = lambda;
      ldlt_.compute(normal_);
      delta_ = ldlt_.solve(gradient_);
      delta_ = -delta_;
      std::copy(params.begin(), params.end(), trial_.begin());
      for (const BoneDef& bone : s.bones())
        ApplyJointIncrement(bone, delta_.data() + bone.first_parameter, trial_.data());
      model::ClampToLimits(s, trial_);
      const double trial_cost = Cost(model, prior, prior_weight, targets, has_target, trial_);
      if (std::isfinite(trial_cost) && trial_cost <= cost) {
        std::copy(trial_.begin(), trial_.end(), params.begin());
        cost = trial_cost;
        lambda = std::max(lambda * 0.1, 1e-7);
        accepted = true;
      } else {
        lambda *= 10;
      }
    }
    summary.iterations = it + 1;
    // Converged: steps below a micrometre or a microradian change nothing a user sees.
    if (!accepted || delta_.lpNorm<Eigen::Infinity>() < 1e-6) break;
  }
  // pose_ and the residual for the parameters kept.
  model::ForwardKinematics(s, params.data(), pose_.data());
  double sum = 0;
  for (int m = 0; m < s.marker_count(); ++m)
    if (has_target[m]) sum += (pose_[s.marker(m).bone] * s.marker(m).offset - targets[m]).squaredNorm();
  summary.rms_m = summary.observations ? std::sqrt(sum / summary.observations) : 0;
  (void)n;
  return summary;
}

}  // namespace mocap::tracker
