#include "skeleton_tracker/rigid_alignment.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace mocap::tracker {

RigidAlignment AlignRigid(const Eigen::Vector3d* model, const Eigen::Vector3d* observed,
                          int count) {
  RigidAlignment result;
  if (count <= 0) return result;
  Eigen::Vector3d cm = Eigen::Vector3d::Zero(), co = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    cm += model[i];
    co += observed[i];
  }
  cm /= count;
  co /= count;
  // Horn's 4x4 matrix from the cross-covariance; its top eigenvector is the rotation.
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (int i = 0; i < count; ++i) s += (model[i] - cm) * (observed[i] - co).transpose();
  Eigen::Matrix4d n;
  n << s(0, 0) + s(1, 1) + s(2, 2), s(1, 2) - s(2, 1), s(2, 0) - s(0, 2), s(0, 1) - s(1, 0),
      s(1, 2) - s(2, 1), s(0, 0) - s(1, 1) - s(2, 2), s(0, 1) + s(1, 0), s(2, 0) + s(0, 2),
      s(2, 0) - s(0, 2), s(0, 1) + s(1, 0), -s(0, 0) + s(1, 1) - s(2, 2), s(1, 2) + s(2, 1),
      s(0, 1) - s(1, 0), s(2, 0) + s(0, 2), s(1, 2) + s(2, 1), -s(0, 0) - s(1, 1) + s(2, 2);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eigen(n);
  const Eigen::Vector4d q = eigen.eigenvectors().col(3);
  const Eigen::Quaterniond rotation = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).normalized();
  result.transform.linear() = rotation.toRotationMatrix();
  result.transform.translation() = co - rotation * cm;
  double sum = 0;
  for (int i = 0; i < count; ++i) sum += (result.transform * model[i] - observed[i]).squaredNorm();
  result.rms_m = std::sqrt(sum / count);
  // Collinear or fewer than three points: the spread's second singular value vanishes.
  if (count >= 3) {
    Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
    for (int i = 0; i < count; ++i) spread += (model[i] - cm) * (model[i] - cm).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(spread);
    result.full_pose = e.eigenvalues()(1) > 1e-8 * std::max(1e-12, e.eigenvalues()(2)) &&
                       e.eigenvalues()(1) > 1e-10;
  }
  return result;
}

}  // namespace mocap::tracker
