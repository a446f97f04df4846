#include "services/model/skeleton.h"

#include <cmath>
#include <unordered_map>

namespace mocap::model {

int JointParameterCount(JointType joint) {
  switch (joint) {
    case v1::JOINT_TYPE_FREE: return 6;
    case v1::JOINT_TYPE_BALL: return 3;
    case v1::JOINT_TYPE_UNIVERSAL: return 2;
    case v1::JOINT_TYPE_HINGE: return 1;
    default: return 0;
  }
}

int JointRotationCount(JointType joint) {
  return joint == v1::JOINT_TYPE_FREE ? 3 : JointParameterCount(joint);
}

const char* JointTypeName(JointType joint) {
  switch (joint) {
    case v1::JOINT_TYPE_FREE: return "free";
    case v1::JOINT_TYPE_BALL: return "ball";
    case v1::JOINT_TYPE_UNIVERSAL: return "universal";
    case v1::JOINT_TYPE_HINGE: return "hinge";
    case v1::JOINT_TYPE_FIXED: return "fixed";
    default: return "unspecified";
  }
}

Eigen::Vector3d ToEigen(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Quaterniond ToEigen(const v1::Quaternion& q) {
  if (q.w() == 0 && q.x() == 0 && q.y() == 0 && q.z() == 0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized();
}

void ToProto(const Eigen::Vector3d& v, v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void ToProto(const Eigen::Quaterniond& q, v1::Quaternion* out) {
  out->set_w(q.w());
  out->set_x(q.x());
  out->set_y(q.y());
  out->set_z(q.z());
}

namespace {
bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }
}  // namespace

Result<Skeleton> Skeleton::FromProto(const v1::SkeletonModel& model) {
  Skeleton s;
  s.name_ = model.name();
  s.description_ = model.description();
  const std::string where = "skeleton '" + model.name() + "'";
  if (model.bones().empty()) return InvalidArgument(where + ": no bones");

  std::unordered_map<std::string, int> bone_index;
  for (int i = 0; i < model.bones_size(); ++i) {
    const v1::Bone& b = model.bones(i);
    const std::string at = where + ", bone " + std::to_string(i) + " '" + b.name() + "'";
    if (b.name().empty()) return InvalidArgument(at + ": empty name");
    if (bone_index.count(b.name())) return InvalidArgument(at + ": duplicate bone name");
    BoneDef def;
    def.name = b.name();
    def.joint = b.joint() == v1::JOINT_TYPE_UNSPECIFIED ? v1::JOINT_TYPE_BALL : b.joint();
    if (b.parent().empty()) {
      if (i != 0) return InvalidArgument(at + ": only bones[0] may be the root (no parent)");
      def.joint = v1::JOINT_TYPE_FREE;
    } else {
      auto it = bone_index.find(b.parent());
      if (it == bone_index.end())
        return InvalidArgument(at + ": parent '" + b.parent() +
                               "' is not an earlier bone (bones must be in topological order)");
      def.parent = it->second;
    }
    if (i == 0 && !b.parent().empty()) return InvalidArgument(at + ": bones[0] must be the root");
    def.rest_offset = ToEigen(b.rest_offset());
    def.rest_rotation = ToEigen(b.rest_rotation());
    if (!Finite(def.rest_offset)) return InvalidArgument(at + ": rest_offset is not finite");
    def.length_m = b.length_m();
    if (!(b.fit_rms_m() >= 0) || !std::isfinite(b.fit_rms_m()))
      return InvalidArgument(at + ": fit_rms_m must be finite and not negative");
    def.fit_rms_m = b.fit_rms_m();
    for (const auto& a : b.axes()) {
      Eigen::Vector3d axis = ToEigen(a);
      if (!Finite(axis) || axis.norm() < 1e-9) return InvalidArgument(at + ": zero or bad axis");
      def.axes.push_back(axis.normalized());
    }
    const int need_axes = def.joint == v1::JOINT_TYPE_HINGE       ? 1
                          : def.joint == v1::JOINT_TYPE_UNIVERSAL ? 2
                                                                  : 0;
    if (static_cast<int>(def.axes.size()) != need_axes)
      return InvalidArgument(at + ": a " + JointTypeName(def.joint) + " joint needs " +
                             std::to_string(need_axes) + " axes, has " +
                             std::to_string(def.axes.size()));
    for (const auto& l : b.limits()) def.limits.push_back({l.min_rad(), l.max_rad()});
    if (!def.limits.empty() && static_cast<int>(def.limits.size()) != JointRotationCount(def.joint))
      return InvalidArgument(at + ": " + std::to_string(def.limits.size()) + " limits for a " +
                             JointTypeName(def.joint) + " joint");
    def.first_parameter = s.parameter_count_;
    s.parameter_count_ += JointParameterCount(def.joint);
    bone_index[def.name] = i;
    if (def.parent >= 0) s.bones_[def.parent].children.push_back(i);
    s.bones_.push_back(std::move(def));
  }

  std::unordered_map<std::string, int> marker_index;
  for (int i = 0; i < model.markers_size(); ++i) {
    const v1::ModelMarker& m = model.markers(i);
    const std::string at = where + ", marker " + std::to_string(i) + " '" + m.name() + "'";
    if (m.name().empty()) return InvalidArgument(at + ": empty name");
    if (marker_index.count(m.name())) return InvalidArgument(at + ": duplicate marker name");
    auto it = bone_index.find(m.bone());
    if (it == bone_index.end()) return InvalidArgument(at + ": unknown bone '" + m.bone() + "'");
    MarkerDef def{m.name(), it->second, ToEigen(m.offset())};
    if (!Finite(def.offset)) return InvalidArgument(at + ": offset is not finite");
    if (!(m.spread_m() >= 0) || !std::isfinite(m.spread_m()))
      return InvalidArgument(at + ": spread_m must be finite and not negative");
    def.spread_m = m.spread_m();
    s.bones_[def.bone].markers.push_back(i);
    marker_index[def.name] = i;
    s.markers_.push_back(std::move(def));
  }
  return s;
}

v1::SkeletonModel Skeleton::ToProto() const {
  v1::SkeletonModel model;
  model.set_name(name_);
  model.set_description(description_);
  for (const BoneDef& def : bones_) {
    v1::Bone* b = model.add_bones();
    b->set_name(def.name);
    if (def.parent >= 0) b->set_parent(bones_[def.parent].name);
    b->set_joint(def.joint);
    model::ToProto(def.rest_offset, b->mutable_rest_offset());
    model::ToProto(def.rest_rotation, b->mutable_rest_rotation());
    for (const auto& a : def.axes) model::ToProto(a, b->add_axes());
    for (const auto& l : def.limits) {
      v1::JointLimit* limit = b->add_limits();
      limit->set_min_rad(l.min_rad);
      limit->set_max_rad(l.max_rad);
    }
    b->set_length_m(def.length_m);
    b->set_fit_rms_m(def.fit_rms_m);
  }
  for (const MarkerDef& def : markers_) {
    v1::ModelMarker* m = model.add_markers();
    m->set_name(def.name);
    m->set_bone(bones_[def.bone].name);
    model::ToProto(def.offset, m->mutable_offset());
    m->set_spread_m(def.spread_m);
  }
  return model;
}

int Skeleton::FindBone(const std::string& name) const {
  for (int i = 0; i < bone_count(); ++i)
    if (bones_[i].name == name) return i;
  return -1;
}

namespace {
double Known(double v) { return std::isfinite(v) && v > 0 ? v : 0; }
}  // namespace

void Skeleton::set_bone_fit_rms(int bone, double rms_m) { bones_[bone].fit_rms_m = Known(rms_m); }
void Skeleton::set_marker_spread(int marker, double spread_m) {
  markers_[marker].spread_m = Known(spread_m);
}

int Skeleton::FindMarker(const std::string& name) const {
  for (int i = 0; i < marker_count(); ++i)
    if (markers_[i].name == name) return i;
  return -1;
}

}  // namespace mocap::model
