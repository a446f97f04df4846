#include "services/model/kinematics.h"

#include <algorithm>

namespace mocap::model {

Eigen::Vector3d RotationVectorFromQuaternion(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;  // first order; exact enough below 1e-12 rad
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

void ForwardKinematics(const Skeleton& skeleton, std::span<const double> params,
                       std::vector<Eigen::Isometry3d>* world_from_bone) {
  world_from_bone->resize(skeleton.bone_count());
  ForwardKinematics(skeleton, params.data(), world_from_bone->data());
}

void MarkerPositions(const Skeleton& skeleton, std::span<const Eigen::Isometry3d> world_from_bone,
                     std::vector<Eigen::Vector3d>* positions) {
  positions->resize(skeleton.marker_count());
  for (int i = 0; i < skeleton.marker_count(); ++i) {
    const MarkerDef& m = skeleton.marker(i);
    (*positions)[i] = world_from_bone[m.bone] * m.offset;
  }
}

namespace {
// Angle of the twist of `q` about the unit `axis` (swing-twist decomposition).
double TwistAngle(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis) {
  const double along = q.vec().dot(axis);
  double angle = 2.0 * std::atan2(along, q.w());
  if (angle > M_PI) angle -= 2 * M_PI;
  if (angle < -M_PI) angle += 2 * M_PI;
  return angle;
}
}  // namespace

void SetJointRotation(const BoneDef& bone, const Eigen::Quaterniond& rotation, double* params) {
  double* p = params + bone.first_parameter;
  switch (bone.joint) {
    case v1::JOINT_TYPE_FREE: {
      const Eigen::Vector3d v = RotationVectorFromQuaternion(rotation);
      p[3] = v.x();
      p[4] = v.y();
      p[5] = v.z();
      break;
    }
    case v1::JOINT_TYPE_BALL: {
      const Eigen::Vector3d v = RotationVectorFromQuaternion(rotation);
      p[0] = v.x();
      p[1] = v.y();
      p[2] = v.z();
      break;
    }
    case v1::JOINT_TYPE_HINGE: p[0] = TwistAngle(rotation, bone.axes[0]); break;
    case v1::JOINT_TYPE_UNIVERSAL: {
      // R = R(a0, t0) R(a1, t1): R maps a1 to R(a0, t0) a1, from which t0 follows; t1 is the
      // twist left over about a1.
      const Eigen::Vector3d& a0 = bone.axes[0];
      const Eigen::Vector3d& a1 = bone.axes[1];
      const Eigen::Vector3d image = rotation * a1;
      const Eigen::Vector3d u = a1 - a1.dot(a0) * a0;
      const Eigen::Vector3d w = image - image.dot(a0) * a0;
      double t0 = 0;
      if (u.norm() > 1e-9 && w.norm() > 1e-9)
        t0 = std::atan2(a0.dot(u.cross(w)), u.dot(w));
      const Eigen::Quaterniond rest = AxisRotation(a0, t0).inverse() * rotation;
      p[0] = t0;
      p[1] = TwistAngle(rest, a1);
      break;
    }
    default: break;
  }
}

bool ClampToLimits(const Skeleton& skeleton, std::span<double> params) {
  bool clamped = false;
  for (const BoneDef& bone : skeleton.bones()) {
    if (bone.limits.empty()) continue;
    const int offset = bone.first_parameter + (bone.joint == v1::JOINT_TYPE_FREE ? 3 : 0);
    for (size_t k = 0; k < bone.limits.size(); ++k) {
      double& v = params[offset + k];
      const double c = std::clamp(v, bone.limits[k].min_rad, bone.limits[k].max_rad);
      clamped |= c != v;
      v = c;
    }
  }
  return clamped;
}

}  // namespace mocap::model
