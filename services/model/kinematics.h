// Forward kinematics and joint-angle parameterisations of a Skeleton.
//
// A pose is a flat parameter vector of length Skeleton::parameter_count(): for each bone, in bone
// order, its joint's parameters starting at BoneDef::first_parameter:
//   FREE (the root)  [tx, ty, tz, rx, ry, rz]  translation (m) and rotation vector (rad)
//   BALL             [rx, ry, rz]              rotation vector (axis * angle)
//   UNIVERSAL        [a0, a1]                  angle about axes[0], then about axes[1]
//   HINGE            [a0]                      angle about axes[0]
//   FIXED            []
// The zero vector is the rest pose with the root at the world origin. Kinematics follows
// skeleton.proto: world_from_bone = world_from_parent * T(rest_offset) * R(rest_rotation) * R(q).
//
// Everything is templated on the scalar so that Ceres can differentiate it automatically:
//   std::vector<Eigen::Isometry3d> world_from_bone;
//   ForwardKinematics(skeleton, params, &world_from_bone);
//   Eigen::Vector3d elbow = world_from_bone[skeleton.FindBone("LeftLowerArm")].translation();
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <span>
#include <vector>

#include "services/model/skeleton.h"

namespace mocap::model {

// exp of a rotation vector, smooth at zero (the series keeps autodiff derivatives exact there).
template <typename T>
Eigen::Quaternion<T> QuaternionFromRotationVector(const T* v) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  T w, k;
  if (theta2 > T(1e-16)) {
    const T theta = sqrt(theta2);
    w = cos(theta / T(2));
    k = sin(theta / T(2)) / theta;
  } else {
    w = T(1) - theta2 / T(8);
    k = T(0.5) - theta2 / T(48);
  }
  return Eigen::Quaternion<T>(w, k * v[0], k * v[1], k * v[2]);
}

// The rotation vector of a unit quaternion (the shorter way round).
Eigen::Vector3d RotationVectorFromQuaternion(const Eigen::Quaterniond& q);

template <typename T>
Eigen::Quaternion<T> AxisRotation(const Eigen::Vector3d& axis, const T& angle) {
  using std::cos;
  using std::sin;
  const T s = sin(angle / T(2));
  return Eigen::Quaternion<T>(cos(angle / T(2)), T(axis.x()) * s, T(axis.y()) * s,
                              T(axis.z()) * s);
}

// The joint rotation R(q) of `bone` from its parameters (not including the translation of a FREE
// joint).
template <typename T>
Eigen::Quaternion<T> JointRotation(const BoneDef& bone, const T* p) {
  switch (bone.joint) {
    case v1::JOINT_TYPE_FREE: return QuaternionFromRotationVector(p + 3);
    case v1::JOINT_TYPE_BALL: return QuaternionFromRotationVector(p);
    case v1::JOINT_TYPE_UNIVERSAL:
      return AxisRotation(bone.axes[0], p[0]) * AxisRotation(bone.axes[1], p[1]);
    case v1::JOINT_TYPE_HINGE: return AxisRotation(bone.axes[0], p[0]);
    default: return Eigen::Quaternion<T>::Identity();
  }
}

// Transform of `bone` relative to its parent's frame (for the root: relative to the world).
template <typename T>
Eigen::Transform<T, 3, Eigen::Isometry> ParentFromBone(const BoneDef& bone, const T* params) {
  const T* p = params + bone.first_parameter;
  Eigen::Transform<T, 3, Eigen::Isometry> t = Eigen::Transform<T, 3, Eigen::Isometry>::Identity();
  Eigen::Matrix<T, 3, 1> origin = bone.rest_offset.cast<T>();
  if (bone.joint == v1::JOINT_TYPE_FREE) origin += Eigen::Matrix<T, 3, 1>(p[0], p[1], p[2]);
  t.translation() = origin;
  t.linear() = (bone.rest_rotation.cast<T>() * JointRotation(bone, p)).toRotationMatrix();
  return t;
}

// world_from_bone for every bone. `out` must hold skeleton.bone_count() entries.
template <typename T>
void ForwardKinematics(const Skeleton& skeleton, const T* params,
                       Eigen::Transform<T, 3, Eigen::Isometry>* out) {
  for (int i = 0; i < skeleton.bone_count(); ++i) {
    const BoneDef& bone = skeleton.bone(i);
    const auto local = ParentFromBone(bone, params);
    out[i] = bone.parent < 0 ? local : out[bone.parent] * local;
  }
}

// Resizes `world_from_bone` (no allocation once it has the right size) and fills it.
void ForwardKinematics(const Skeleton& skeleton, std::span<const double> params,
                       std::vector<Eigen::Isometry3d>* world_from_bone);

// World positions of every model marker (in marker order), given world_from_bone.
void MarkerPositions(const Skeleton& skeleton, std::span<const Eigen::Isometry3d> world_from_bone,
                     std::vector<Eigen::Vector3d>* positions);

// Sets the parameters of `bone` so that its joint rotation is as close as the joint type allows
// to `rotation` (the local joint rotation R(q), not including rest_rotation). For a hinge this is
// the twist about the axis; for a universal joint the two-angle decomposition; FREE keeps its
// translation parameters.
void SetJointRotation(const BoneDef& bone, const Eigen::Quaterniond& rotation, double* params);

// Clamps every limited degree of freedom into its range. Ball limits clamp the rotation vector
// componentwise. Returns true when anything was clamped.
bool ClampToLimits(const Skeleton& skeleton, std::span<double> params);

}  // namespace mocap::model
