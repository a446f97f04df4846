#include "calibrator/frame_noise_joint.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "calibrator/point_prior.h"

namespace mocap::calibrator {
namespace {

// The frame's correction D = (turn w, shift t), applied in the fitted local frame: a point x of
// the bone is at D x = R(w) x + t there.
template <typename T>
Eigen::Matrix<T, 3, 1> Corrected(const T* correction, const Eigen::Matrix<T, 3, 1>& x) {
  Eigen::Matrix<T, 3, 1> turned;
  ceres::AngleAxisRotatePoint(correction, x.data(), turned.data());
  return turned + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(correction + 3);
}

// A marker of the rigid bone: D q - m, with m seen in the fitted local frame.
struct OwnMarkerResidual {
  OwnMarkerResidual(const Eigen::Vector3d& shape, const Eigen::Vector3d& seen)
      : shape_(shape), seen_(seen) {}
  template <typename T>
  bool operator()(const T* correction, T* r) const {
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(r);
    out = Corrected(correction, Eigen::Matrix<T, 3, 1>(shape_.cast<T>())) - seen_.cast<T>();
    return true;
  }
  Eigen::Vector3d shape_, seen_;
};

// A marker of the sparse bone: |D c - x| - r (Kirk et al. 2005, the joint carried by the
// corrected frame).
struct SparseMarkerResidual {
  explicit SparseMarkerResidual(const Eigen::Vector3d& seen) : seen_(seen) {}
  template <typename T>
  bool operator()(const T* correction, const T* centre, const T* radius, T* r) const {
    const Eigen::Matrix<T, 3, 1> c = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(centre);
    r[0] = (Corrected(correction, c) - seen_.cast<T>()).norm() - radius[0];
    return true;
  }
  Eigen::Vector3d seen_;
};

// The centre's covariance, each frame's correction eliminated (the Schur complement of the
// Gauss-Newton information), scaled by the residuals' variance per degree of freedom.
Eigen::Matrix3d CentreCovariance(ceres::Problem* problem, const std::vector<double*>& constants,
                                 const std::vector<double*>& frame_blocks) {
  ceres::Problem::EvaluateOptions eval;
  eval.parameter_blocks = constants;
  eval.parameter_blocks.insert(eval.parameter_blocks.end(), frame_blocks.begin(),
                               frame_blocks.end());
  double cost = 0;
  ceres::CRSMatrix jacobian;
  if (!problem->Evaluate(eval, &cost, nullptr, nullptr, &jacobian))
    return Eigen::Matrix3d::Constant(std::numeric_limits<double>::infinity());
  // The constants' columns come first: the centre's three, then one per distance.
  const int g = 3 + static_cast<int>(constants.size()) - 1;
  using Local = Eigen::Matrix<double, 6, 1>;
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(g, g);
  std::vector<Eigen::Matrix<double, 6, 6>> own(frame_blocks.size(),
                                               Eigen::Matrix<double, 6, 6>::Zero());
  std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>> shared(
      frame_blocks.size(), Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, g));
  Eigen::VectorXd global(g);
  for (int row = 0; row < jacobian.num_rows; ++row) {
    global.setZero();
    Local local = Local::Zero();
    int frame = -1;
    for (int k = jacobian.rows[row]; k < jacobian.rows[row + 1]; ++k) {
      const int col = jacobian.cols[k];
      if (col < g) {
        global[col] = jacobian.values[k];
      } else {
        frame = (col - g) / 6;
        local[(col - g) % 6] = jacobian.values[k];
      }
    }
    information += global * global.transpose();
    if (frame < 0) continue;
    own[frame] += local * local.transpose();
    shared[frame] += local * global.transpose();
  }
  for (size_t f = 0; f < frame_blocks.size(); ++f)
    information -= shared[f].transpose() * own[f].ldlt().solve(shared[f]);
  const double dof = jacobian.num_rows - g - 6.0 * frame_blocks.size();
  const double variance = dof > 0 ? 2 * cost / dof : std::numeric_limits<double>::infinity();
  return variance * information.ldlt().solve(Eigen::MatrixXd::Identity(g, g)).topLeftCorner<3, 3>();
}

}  // namespace

FrameNoiseJoint SolveJointWithFrameNoise(const LabelledSequence& s, const BoneMotion& rigid,
                                         const BoneMotion& sparse, const std::vector<int>& frames,
                                         const Eigen::Vector3d& centre,
                                         const std::vector<double>& radius,
                                         const JointEstimationOptions& o) {
  FrameNoiseJoint out;
  out.centre = centre;
  out.radius = radius;
  if (radius.size() != sparse.markers.size()) return out;
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber(o.huber_m);
  std::vector<std::array<double, 6>> corrections(frames.size(), std::array<double, 6>{});
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    if (f < 0 || f >= s.frame_count || !rigid.valid[f]) continue;
    const Eigen::Isometry3d local_from_world = rigid.world_from_local[f].inverse();
    bool sparse_seen = false;
    for (size_t k = 0; k < sparse.markers.size(); ++k) {
      if (!s.present(sparse.markers[k], f)) continue;
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<SparseMarkerResidual, 1, 6, 3, 1>(
              new SparseMarkerResidual(local_from_world * s.positions[sparse.markers[k]][f])),
          &huber, corrections[i].data(), out.centre.data(), &out.radius[k]);
      sparse_seen = true;
    }
    if (!sparse_seen) continue;
    for (size_t j = 0; j < rigid.markers.size(); ++j)
      if (s.present(rigid.markers[j], f))
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<OwnMarkerResidual, 3, 6>(new OwnMarkerResidual(
                rigid.shape[j], local_from_world * s.positions[rigid.markers[j]][f])),
            &huber, corrections[i].data());
    ordering->AddElementToGroup(corrections[i].data(), 0);
    ++out.frames_used;
  }
  if (out.frames_used < o.min_moving_frames) {
    delete ordering;
    return out;
  }
  // The direction a hinge leaves free stays where the solve with exact frames put it (that solve's
  // own weak prior placed it); every other direction is the data's.
  const double weight = o.prior_weight * std::sqrt(static_cast<double>(out.frames_used));
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorResidual, 3, 3>(
                               new PriorResidual(centre, weight)),
                           nullptr, out.centre.data());
  ordering->AddElementToGroup(out.centre.data(), 1);
  for (double& r : out.radius)
    if (problem.HasParameterBlock(&r)) ordering->AddElementToGroup(&r, 1);
  ceres::Solver::Options options;
  options.max_num_iterations = o.max_iterations;
  // Each frame's correction touches only the constants: eliminated first (Schur complement).
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.linear_solver_ordering.reset(ordering);
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.converged = summary.IsSolutionUsable() && out.centre.allFinite();
  if (!out.converged) {
    out.centre = centre;
    out.radius = radius;
    return out;
  }
  std::vector<double*> constants = {out.centre.data()};
  for (double& r : out.radius)
    if (problem.HasParameterBlock(&r)) constants.push_back(&r);
  std::vector<double*> frame_blocks;
  for (auto& c : corrections)
    if (problem.HasParameterBlock(c.data())) frame_blocks.push_back(c.data());
  out.centre_covariance = CentreCovariance(&problem, constants, frame_blocks);
  // The correction is kept only along the directions where it is known better than one frame's
  // fit knows the bone's origin (the marker fit's RMS over the root of the marker count): where
  // the joint's motion barely shows through the frame's noise (the studio's 20 s gym, an ankle
  // whose labelled tracks lost the frames of its widest turns), the correction is itself noise
  // and the fit with exact frames stays. There it was 12.8 mm against 3.0 from the truth's
  // trajectories of the same take, standard deviations 1.9 and 2.2 mm against a 1.1 mm limit:
  // those take the soft tissue for white noise, and its cycles of 0.4-3 s make it worth fewer
  // frames, so they are a lower bound and the limit is no significance test.
  const double limit = rigid.fit_rms_m / std::sqrt(static_cast<double>(rigid.markers.size()));
  const Eigen::Vector3d shift = out.centre - centre;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(out.centre_covariance);
  out.centre = centre;
  for (int k = 0; k < 3; ++k)
    if (std::sqrt(std::max(0.0, axes.eigenvalues()[k])) <= limit)
      out.centre += axes.eigenvectors().col(k).dot(shift) * axes.eigenvectors().col(k);
  return out;
}

}  // namespace mocap::calibrator
