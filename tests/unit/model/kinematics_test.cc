#include "services/model/kinematics.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/unit/model/test_skeletons.h"

namespace mocap::model {
namespace {

Skeleton Arm() { return Skeleton::FromProto(testing::PlanarArm()).value(); }

TEST(ModelKinematics, RestPoseIsTheOffsetsAddedUp) {
  const Skeleton s = Arm();
  std::vector<double> params(s.parameter_count(), 0.0);
  std::vector<Eigen::Isometry3d> world;
  ForwardKinematics(s, params, &world);
  std::vector<Eigen::Vector3d> markers;
  MarkerPositions(s, world, &markers);
  EXPECT_NEAR((markers[0] - Eigen::Vector3d(0.3, 0, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((markers[1] - Eigen::Vector3d(0.55, 0, 0)).norm(), 0, 1e-15);
}

TEST(ModelKinematics, HandComputedChain) {
  // Root moved to (1, 2, 0) and turned 90 degrees about z; shoulder turned -90 degrees about z;
  // elbow bent 90 degrees about z. On paper: the upper arm points along +x again from (1, 2, 0),
  // the elbow at (1.3, 2, 0), the forearm along +y: the wrist at (1.3, 2.25, 0).
  const Skeleton s = Arm();
  std::vector<double> p(s.parameter_count(), 0.0);
  p[0] = 1;
  p[1] = 2;
  p[5] = M_PI / 2;   // root rotation vector z
  p[8] = -M_PI / 2;  // shoulder rotation vector z
  p[9] = M_PI / 2;   // elbow hinge
  std::vector<Eigen::Isometry3d> world;
  ForwardKinematics(s, p, &world);
  std::vector<Eigen::Vector3d> m;
  MarkerPositions(s, world, &m);
  EXPECT_NEAR((world[2].translation() - Eigen::Vector3d(1.3, 2, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((m[0] - Eigen::Vector3d(1.3, 2, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((m[1] - Eigen::Vector3d(1.3, 2.25, 0)).norm(), 0, 1e-12);
}

TEST(ModelKinematics, RotationVectorRoundTrip) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d v(u(rng), u(rng), u(rng));
    if (v.norm() >= M_PI) v *= (M_PI - 0.01) / v.norm();
    const Eigen::Quaterniond q = QuaternionFromRotationVector(v.data());
    const Eigen::Quaterniond ref(Eigen::AngleAxisd(v.norm(), v.normalized()));
    EXPECT_NEAR(q.angularDistance(ref), 0, 1e-12);
    EXPECT_NEAR((RotationVectorFromQuaternion(q) - v).norm(), 0, 1e-9);
  }
}

TEST(ModelKinematics, SetJointRotationInvertsEveryJointType) {
  v1::SkeletonModel m = testing::PlanarArm();
  auto* wrist = m.add_bones();
  wrist->set_name("Hand");
  wrist->set_parent("Lower");
  wrist->set_joint(v1::JOINT_TYPE_UNIVERSAL);
  wrist->mutable_rest_offset()->set_x(0.25);
  wrist->add_axes()->set_z(1);
  wrist->add_axes()->set_y(1);
  const Skeleton s = Skeleton::FromProto(m).value();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (int trial = 0; trial < 100; ++trial) {
    std::vector<double> p(s.parameter_count());
    for (double& x : p) x = u(rng);
    std::vector<double> q(s.parameter_count(), 0.0);
    for (const BoneDef& b : s.bones()) {
      const Eigen::Quaterniond r = JointRotation(b, p.data() + b.first_parameter);
      SetJointRotation(b, r, q.data());
    }
    for (int b = 0; b < s.bone_count(); ++b) {
      const BoneDef& bone = s.bone(b);
      const auto rp = JointRotation(bone, p.data() + bone.first_parameter);
      const auto rq = JointRotation(bone, q.data() + bone.first_parameter);
      EXPECT_NEAR(rp.angularDistance(rq), 0, 1e-9) << bone.name;
    }
  }
}

TEST(ModelKinematics, ClampToLimits) {
  const Skeleton s = Arm();
  std::vector<double> p(s.parameter_count(), 0.0);
  p[9] = 3.0;
  EXPECT_TRUE(ClampToLimits(s, p));
  EXPECT_DOUBLE_EQ(p[9], 2.5);
  EXPECT_FALSE(ClampToLimits(s, p));
}

}  // namespace
}  // namespace mocap::model
