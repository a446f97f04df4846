// Skeleton: the indexed, validated form of a mocap.v1.SkeletonModel that the calibrator, the
// tracker and the simulator compute with.
//
// The protobuf message is the file and bus format; this class resolves names to indices once,
// checks the tree, and keeps per-bone geometry as Eigen types so kinematics does no look-ups.
//
//   Result<Skeleton> skeleton = Skeleton::FromProto(model);
//   if (!skeleton.ok()) return skeleton.status();
//   int elbow = skeleton->FindBone("LeftLowerArm");
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "mocap/v1/skeleton.pb.h"
#include "services/base/status.h"

namespace mocap::model {

using JointType = v1::JointType;

struct JointLimit {
  double min_rad = 0;
  double max_rad = 0;
};

struct BoneDef {
  std::string name;
  // Index of the parent bone, -1 for the root. Parents always precede children.
  int parent = -1;
  JointType joint = v1::JOINT_TYPE_BALL;
  // Joint centre in the parent's bone frame, metres.
  Eigen::Vector3d rest_offset = Eigen::Vector3d::Zero();
  // Bone frame relative to the parent frame at rest.
  Eigen::Quaterniond rest_rotation = Eigen::Quaterniond::Identity();
  // Unit rotation axes in the bone frame: 1 for a hinge, 2 for a universal joint.
  std::vector<Eigen::Vector3d> axes;
  // One per rotational degree of freedom, or empty when unlimited.
  std::vector<JointLimit> limits;
  double length_m = 0;
  std::vector<int> children;
  // Indices of the model markers fixed to this bone.
  std::vector<int> markers;
  // Offset of this bone's parameters in the skeleton's parameter vector.
  int first_parameter = 0;
  // How far from rigid the bone was on the calibration trial: RMS of its markers about their
  // rigid fit, metres; 0 when unknown.
  double fit_rms_m = 0;
};

struct MarkerDef {
  std::string name;
  int bone = -1;
  // Position in the bone frame, metres.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  // RMS distance from where the rigid fit of its bone put it on the calibration trial, metres;
  // 0 when unknown.
  double spread_m = 0;
};

// Number of parameters a joint contributes: FREE 6 (translation, rotation vector), BALL 3
// (rotation vector), UNIVERSAL 2, HINGE 1, FIXED 0.
int JointParameterCount(JointType joint);
// Number of rotational degrees of freedom (the size of BoneDef::limits when limited).
int JointRotationCount(JointType joint);
const char* JointTypeName(JointType joint);

class Skeleton {
 public:
  Skeleton() = default;

  // Validates and indexes `model`: unique bone and marker names, parents before children,
  // exactly one root, markers on existing bones, axes and limits matching the joint types.
  // The error names the offending bone or marker.
  static Result<Skeleton> FromProto(const v1::SkeletonModel& model);
  v1::SkeletonModel ToProto() const;

  const std::string& name() const { return name_; }
  void set_name(std::string name) { name_ = std::move(name); }
  const std::string& description() const { return description_; }

  const std::vector<BoneDef>& bones() const { return bones_; }
  const std::vector<MarkerDef>& markers() const { return markers_; }
  const BoneDef& bone(int i) const { return bones_[i]; }
  const MarkerDef& marker(int i) const { return markers_[i]; }
  int bone_count() const { return static_cast<int>(bones_.size()); }
  int marker_count() const { return static_cast<int>(markers_.size()); }
  // Length of the parameter vector of a pose (see kinematics.h).
  int parameter_count() const { return parameter_count_; }

  // Index by name, -1 when absent.
  int FindBone(const std::string& name) const;
  int FindMarker(const std::string& name) const;

  // The calibrator's measure of non-rigidity (see BoneDef::fit_rms_m, MarkerDef::spread_m).
  // Negative or non-finite values are taken as unknown (0).
  void set_bone_fit_rms(int bone, double rms_m);
  void set_marker_spread(int marker, double spread_m);
  // Moves a marker on its bone (the tracker follows a marker re-placed between trials).
  void set_marker_offset(int marker, const Eigen::Vector3d& offset) { markers_[marker].offset = offset; }

 private:
  std::string name_;
  std::string description_;
  std::vector<BoneDef> bones_;
  std::vector<MarkerDef> markers_;
  int parameter_count_ = 0;
};

// Conversions between the bus's value types and Eigen.
Eigen::Vector3d ToEigen(const v1::Vec3& v);
// An all-zero quaternion (an unset field) reads as the identity.
Eigen::Quaterniond ToEigen(const v1::Quaternion& q);
void ToProto(const Eigen::Vector3d& v, v1::Vec3* out);
void ToProto(const Eigen::Quaterniond& q, v1::Quaternion* out);

}  // namespace mocap::model
