#include "tests/unit/tracker/test_skeleton.h"

#include <cmath>

#include "services/model/kinematics.h"

namespace mocap::tracker::testing {
namespace {

struct BoneSpec {
  const char* name;
  const char* parent;
  v1::JointType joint;
  Eigen::Vector3d offset;  // joint centre in the parent frame, metres at scale 1
  Eigen::Vector3d extent;  // the bone's direction and length, for placing markers
  int markers;
};

void SetVec(v1::Vec3* v, const Eigen::Vector3d& x) {
  v->set_x(x.x());
  v->set_y(x.y());
  v->set_z(x.z());
}

}  // namespace

model::Skeleton MakeTestSkeleton(const std::string& name, double scale, uint64_t seed) {
  using J = v1::JointType;
  const BoneSpec specs[] = {
      {"Hips", "", J::JOINT_TYPE_FREE, {0, 0, 0}, {0, 0, 0.12}, 4},
      {"Chest", "Hips", J::JOINT_TYPE_BALL, {0, 0, 0.15}, {0, 0, 0.35}, 4},
      {"Head", "Chest", J::JOINT_TYPE_BALL, {0, 0, 0.40}, {0, 0, 0.2}, 4},
      {"LeftUpperArm", "Chest", J::JOINT_TYPE_BALL, {0, 0.19, 0.32}, {0, 0.28, 0}, 3},
      {"LeftLowerArm", "LeftUpperArm", J::JOINT_TYPE_HINGE, {0, 0.29, 0}, {0, 0.26, 0}, 3},
      {"LeftHand", "LeftLowerArm", J::JOINT_TYPE_UNIVERSAL, {0, 0.26, 0}, {0, 0.15, 0}, 2},
      {"RightUpperArm", "Chest", J::JOINT_TYPE_BALL, {0, -0.19, 0.32}, {0, -0.28, 0}, 3},
      {"RightLowerArm", "RightUpperArm", J::JOINT_TYPE_HINGE, {0, -0.29, 0}, {0, -0.26, 0}, 3},
      {"RightHand", "RightLowerArm", J::JOINT_TYPE_UNIVERSAL, {0, -0.26, 0}, {0, -0.15, 0}, 2},
      {"LeftUpperLeg", "Hips", J::JOINT_TYPE_BALL, {0, 0.09, -0.05}, {0, 0, -0.42}, 3},
      {"LeftLowerLeg", "LeftUpperLeg", J::JOINT_TYPE_HINGE, {0, 0, -0.43}, {0, 0, -0.42}, 3},
      {"LeftFoot", "LeftLowerLeg", J::JOINT_TYPE_UNIVERSAL, {0, 0, -0.43}, {0.18, 0, -0.05}, 3},
      {"RightUpperLeg", "Hips", J::JOINT_TYPE_BALL, {0, -0.09, -0.05}, {0, 0, -0.42}, 3},
      {"RightLowerLeg", "RightUpperLeg", J::JOINT_TYPE_HINGE, {0, 0, -0.43}, {0, 0, -0.42}, 3},
      {"RightFoot", "RightLowerLeg", J::JOINT_TYPE_UNIVERSAL, {0, 0, -0.43}, {0.18, 0, -0.05}, 3},
  };
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  v1::SkeletonModel m;
  m.set_name(name);
  int marker = 0;
  for (const BoneSpec& spec : specs) {
    v1::Bone* b = m.add_bones();
    b->set_name(spec.name);
    b->set_parent(spec.parent);
    b->set_joint(spec.joint);
    SetVec(b->mutable_rest_offset(), spec.offset * scale);
    b->set_length_m(spec.extent.norm() * scale);
    if (spec.joint == J::JOINT_TYPE_HINGE) {
      SetVec(b->add_axes(), {0, 1, 0});
      auto* l = b->add_limits();
      l->set_min_rad(0);
      l->set_max_rad(2.4);
    }
    if (spec.joint == J::JOINT_TYPE_UNIVERSAL) {
      SetVec(b->add_axes(), {0, 1, 0});
      SetVec(b->add_axes(), {1, 0, 0});
      for (int k = 0; k < 2; ++k) {
        auto* l = b->add_limits();
        l->set_min_rad(-0.8);
        l->set_max_rad(0.8);
      }
    }
    if (spec.joint == J::JOINT_TYPE_BALL)
      for (int k = 0; k < 3; ++k) {
        auto* l = b->add_limits();
        l->set_min_rad(-1.5);
        l->set_max_rad(1.5);
      }
    for (int k = 0; k < spec.markers; ++k) {
      auto* mk = m.add_markers();
      mk->set_name("m" + std::to_string(marker++));
      mk->set_bone(spec.name);
      // Along the bone at irregular fractions, 4-8 cm off its axis in an irregular direction.
      const double along = 0.15 + 0.7 * (k + 0.5 + 0.3 * u(rng)) / spec.markers;
      Eigen::Vector3d off(u(rng), u(rng), u(rng));
      off -= off.dot(spec.extent.normalized()) * spec.extent.normalized();
      off = off.normalized() * (0.04 + 0.04 * std::abs(u(rng)));
      SetVec(mk->mutable_offset(), (spec.extent * along + off) * scale);
    }
  }
  Result<model::Skeleton> s = model::Skeleton::FromProto(m);
  return s.ok() ? std::move(s).value() : model::Skeleton();
}

std::vector<double> TestPose(const model::Skeleton& skeleton, double t,
                             const Eigen::Vector3d& start) {
  std::vector<double> p(skeleton.parameter_count(), 0.0);
  const double w = 2 * M_PI * 0.8;
  auto set = [&](const char* bone, int k, double v) {
    const int b = skeleton.FindBone(bone);
    if (b >= 0) p[skeleton.bone(b).first_parameter + k] = v;
  };
  set("Hips", 0, start.x() + 1.0 * t);
  set("Hips", 1, start.y() + 0.1 * std::sin(0.5 * w * t));
  set("Hips", 2, start.z() + 0.02 * std::sin(2 * w * t));
  set("Hips", 5, 0.3 * std::sin(0.2 * w * t));
  set("Chest", 1, 0.15 * std::sin(w * t));
  set("Head", 2, 0.5 * std::sin(0.7 * w * t));
  set("Head", 1, 0.3 * std::sin(1.3 * w * t));
  set("LeftUpperArm", 0, -1.1 + 0.2 * std::sin(w * t));
  set("LeftUpperArm", 1, 0.6 * std::sin(w * t));
  set("RightUpperArm", 0, 1.1 + 0.2 * std::sin(w * t));
  set("RightUpperArm", 1, -0.6 * std::sin(w * t));
  set("LeftLowerArm", 0, 0.8 + 0.6 * std::sin(w * t + 1));
  set("RightLowerArm", 0, 0.8 + 0.6 * std::sin(w * t + 2));
  set("LeftHand", 0, 0.4 * std::sin(1.7 * w * t));
  set("RightHand", 1, 0.4 * std::sin(1.9 * w * t));
  set("LeftUpperLeg", 1, 0.5 * std::sin(w * t));
  set("RightUpperLeg", 1, -0.5 * std::sin(w * t));
  set("LeftLowerLeg", 0, 0.6 + 0.5 * std::sin(w * t + 1.5));
  set("RightLowerLeg", 0, 0.6 + 0.5 * std::sin(w * t - 1.5));
  set("LeftFoot", 0, 0.3 * std::sin(w * t));
  set("RightFoot", 0, 0.3 * std::sin(w * t + 1));
  return p;
}

std::vector<Eigen::Vector3d> TestMarkers(const model::Skeleton& skeleton,
                                         const std::vector<double>& params) {
  std::vector<Eigen::Isometry3d> bones;
  model::ForwardKinematics(skeleton, params, &bones);
  std::vector<Eigen::Vector3d> markers;
  model::MarkerPositions(skeleton, bones, &markers);
  return markers;
}

}  // namespace mocap::tracker::testing
