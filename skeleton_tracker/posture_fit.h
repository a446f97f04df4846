// Posture estimation (paper 5.1 step 5): all joint parameters and the root pose that minimise the
// model alignment error of the labelled markers, by Levenberg-Marquardt with analytic Jacobians.
//
// Rotations are updated on the manifold: a ball joint or the root turns by R(q) exp(delta), so
// the derivative of a point x on a descendant bone is (R_bone e_k) x (x - joint centre); hinge
// and universal joints derive about their world axes. A weak prior pulls every parameter towards
// the predicted pose, which keeps unobserved joints where the prediction has them.
//
// All buffers are sized once in Prepare(); Fit() allocates nothing.
//
//   PostureFitter fitter;
//   fitter.Prepare(model);
//   PostureFitter::Summary s = fitter.Fit(model, predicted, weights, targets, has_target, 6, params);
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <span>
#include <vector>

#include "skeleton_tracker/actor_model.h"

namespace mocap::tracker {

// Columns d x / d (parameters of `bone`) for a point x fixed to `bone` or to a descendant, at the
// pose where `bone` has world_from_bone `world`. Writes JointParameterCount(bone.joint) columns.
void JointJacobianColumns(const model::BoneDef& bone, const Eigen::Isometry3d& world,
                          const double* params, const Eigen::Vector3d& x, Eigen::Vector3d* columns);

// Applies an increment of the parameters of `bone` (same layout and meaning as the columns).
void ApplyJointIncrement(const model::BoneDef& bone, const double* delta, double* params);

// The rotation vector equivalent to `v` (same rotation) closest to `reference`: keeps a rotation
// vector continuous from frame to frame across the angle pi.
Eigen::Vector3d ContinuousRotationVector(const Eigen::Vector3d& v, const Eigen::Vector3d& reference);

class PostureFitter {
 public:
  struct Summary {
    int iterations = 0;
    int observations = 0;
    // RMS distance of the labelled markers to their model markers after the fit, metres.
    double rms_m = 0;
  };

  void Prepare(const ActorModel& model);

  // Fits `params` (in: the start, out: the result) to the targets. `targets[m]` is the observed
  // position of model marker m, used when has_target[m]. `prior` and `prior_weight` (squared
  // weights, per parameter) regularise towards the prediction.
  Summary Fit(const ActorModel& model, std::span<const double> prior,
              std::span<const double> prior_weight, std::span<const Eigen::Vector3d> targets,
              std::span<const uint8_t> has_target, int max_iterations, std::span<double> params);

  // world_from_bone of the last evaluated pose.
  const std::vector<Eigen::Isometry3d>& world_from_bone() const { return pose_; }

 private:
  double Cost(const ActorModel& model, std::span<const double> prior,
              std::span<const double> prior_weight, std::span<const Eigen::Vector3d> targets,
              std::span<const uint8_t> has_target, std::span<const double> params);
  void BuildNormalEquations(const ActorModel& model, std::span<const double> prior,
                            std::span<const double> prior_weight,
                            std::span<const Eigen::Vector3d> targets,
                            std::span<const uint8_t> has_target, std::span<const double> params);

  Eigen::MatrixXd normal_;
  Eigen::VectorXd gradient_, delta_, diagonal_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
  std::vector<double> trial_;
  std::vector<Eigen::Isometry3d> pose_;
  std::vector<Eigen::Vector3d> columns_;
  std::vector<int> column_index_;
};

}  // namespace mocap::tracker
