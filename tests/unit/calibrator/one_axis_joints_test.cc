// The rule for ball joints that turned about one axis only (one_axis_joints.h), which CMU 01_01's
// shoulders need (calibrator_real_data_test.cc), on exact ground truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "calibrator/one_axis_joints.h"

namespace mocap::calibrator {
namespace {

// A parent of four markers
// that turns and travels, a child of four markers that swings about the parent's x axis through a
// ball joint (plus a little sway about a second axis), its markers' centroid in the plane of the
// joint. A centre put 100 mm off along the axis (where a joint fit may leave it: the data fix
// only the axis) comes back to the truth; a child that swings about two axes keeps its centre.
struct OneAxisScene {
  LabelledSequence sequence;
  std::vector<Eigen::Vector3d> truth;  // the joint centre per frame
  Eigen::Vector3d axis_in_parent = Eigen::Vector3d::UnitX();
  std::vector<Eigen::Matrix3d> parent_rotation;
};

// `markers_along_axis_m` moves the child's markers along the axis, out of the joint's plane (a
// thigh whose markers are all lateral).
OneAxisScene MakeOneAxisScene(double second_axis_amplitude_rad, double markers_along_axis_m = 0) {
  OneAxisScene scene;
  const int frames = 600;
  scene.sequence.frame_count = frames;
  const std::vector<Eigen::Vector3d> parent_markers = {
      {0.1, 0.05, 0.1}, {-0.1, 0.06, 0.12}, {0.05, -0.08, 0.2}, {-0.06, -0.05, 0.0}};
  const std::vector<Eigen::Vector3d> child_markers = {
      {0.04, 0.03, -0.15}, {-0.04, 0.03, -0.25}, {0.05, -0.03, -0.35}, {-0.05, -0.03, -0.2}};
  const Eigen::Vector3d centre_in_parent(0.15, 0.0, -0.1);
  scene.sequence.positions.assign(8, std::vector<Eigen::Vector3d>(frames));
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    const Eigen::Matrix3d rp =
        Eigen::AngleAxisd(0.3 * std::sin(0.7 * t), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
        Eigen::AngleAxisd(0.1 * std::sin(0.4 * t), Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d tp(0.2 * t, 0.05 * std::sin(t), 1.0);
    const Eigen::Matrix3d rc =
        rp * Eigen::AngleAxisd(0.6 * std::sin(2.1 * t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(second_axis_amplitude_rad * std::sin(1.3 * t + 0.5),
                          Eigen::Vector3d::UnitY());
    const Eigen::Vector3d centre = rp * centre_in_parent + tp;
    scene.truth.push_back(centre);
    scene.parent_rotation.push_back(rp);
    for (int m = 0; m < 4; ++m) {
      scene.sequence.positions[m][f] = rp * parent_markers[m] + tp;
      scene.sequence.positions[4 + m][f] =
          rc * (child_markers[m] + markers_along_axis_m * Eigen::Vector3d::UnitX()) + centre;
    }
  }
  return scene;
}

// A joint estimate whose centre sits `offset_m` from the truth along the parent's x axis.
JointEstimate OffAxisJoint(const OneAxisScene& scene, double offset_m) {
  JointEstimate joint;
  joint.bone_a = 0;
  joint.bone_b = 1;
  joint.feasible = true;
  for (size_t f = 0; f < scene.truth.size(); ++f)
    joint.world.push_back(scene.truth[f] +
                          offset_m * (scene.parent_rotation[f] * scene.axis_in_parent));
  return joint;
}

TEST(CalibratorOneAxisJoints, ACentreLeftFreeAlongItsAxisGoesToThePlaneOfTheLimb) {
  const OneAxisScene scene = MakeOneAxisScene(0.02);
  std::vector<JointEstimate> joints = {OffAxisJoint(scene, 0.1)};
  OneAxisJointsSummary summary;
  PlaceOneAxisJoints(scene.sequence, {{0, 1, 2, 3}, {4, 5, 6, 7}}, {}, &joints, &summary);
  ASSERT_EQ(summary.joints.size(), 1u);
  EXPECT_TRUE(summary.joints[0].one_axis);
  EXPECT_LT(summary.joints[0].spread_rad[1], 0.1 * summary.joints[0].spread_rad[0]);
  EXPECT_NEAR(summary.joints[0].shift_m, -0.1, 0.002);
  EXPECT_EQ(summary.placed, 1);
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_NE(summary.warnings[0].find("moved about one axis only"), std::string::npos);
  double worst = 0;
  for (size_t f = 0; f < scene.truth.size(); ++f)
    worst = std::max(worst, (joints[0].world[f] - scene.truth[f]).norm());
  EXPECT_LT(worst, 0.002);
}

TEST(CalibratorOneAxisJoints, AJointThatTurnedAboutTwoAxesKeepsItsCentre) {
  const OneAxisScene scene = MakeOneAxisScene(0.5);
  std::vector<JointEstimate> joints = {OffAxisJoint(scene, 0.1)};
  const std::vector<Eigen::Vector3d> before = joints[0].world;
  OneAxisJointsSummary summary;
  PlaceOneAxisJoints(scene.sequence, {{0, 1, 2, 3}, {4, 5, 6, 7}}, {}, &joints, &summary);
  ASSERT_EQ(summary.joints.size(), 1u);
  EXPECT_FALSE(summary.joints[0].one_axis);
  EXPECT_EQ(summary.placed, 0);
  EXPECT_TRUE(summary.warnings.empty());
  EXPECT_EQ(joints[0].world, before);
}

// A swing mostly about one axis (the second's spread 0.17 of the main) but with enough turning
// about the second for the child's markers to fix the centre along the axis (FreeDirection 0.66):
// the data place it, and the rule leaves it where they put it.
TEST(CalibratorOneAxisJoints, ACentreTheDataFixAlongTheAxisIsLeftAlone) {
  const OneAxisScene scene = MakeOneAxisScene(0.1);
  std::vector<JointEstimate> joints = {OffAxisJoint(scene, 0.1)};
  const std::vector<Eigen::Vector3d> before = joints[0].world;
  OneAxisJointsSummary summary;
  PlaceOneAxisJoints(scene.sequence, {{0, 1, 2, 3}, {4, 5, 6, 7}}, {}, &joints, &summary);
  ASSERT_EQ(summary.joints.size(), 1u);
  EXPECT_LT(summary.joints[0].spread_rad[1], 0.3 * summary.joints[0].spread_rad[0]);
  EXPECT_GT(summary.joints[0].freedom, OneAxisJointOptions{}.max_freedom);
  EXPECT_FALSE(summary.joints[0].one_axis);
  EXPECT_EQ(summary.placed, 0);
  EXPECT_EQ(joints[0].world, before);
}

// A ball joint that swung mostly about one axis (the second's spread a twelfth of the main's, the
// centre weakly fixed along the axis: FreeDirection under its bound) whose child's markers all
// lie 80 mm along the axis from its centre. The turning about the second axis fixes the centre
// (the markers' distances from it are constant, from the point in their plane they are not): the
// centre stays where the data put it and is not moved into the markers' plane (the studio's 40 s
// right hip was moved 96 mm so).
TEST(CalibratorOneAxisJoints, ACentreTheTurningAboutTheOtherAxesFixesIsNotMovedAlongTheAxis) {
  const OneAxisScene scene = MakeOneAxisScene(0.05, 0.08);
  std::vector<JointEstimate> joints = {OffAxisJoint(scene, 0)};
  const std::vector<Eigen::Vector3d> before = joints[0].world;
  OneAxisJointsSummary summary;
  PlaceOneAxisJoints(scene.sequence, {{0, 1, 2, 3}, {4, 5, 6, 7}}, {}, &joints, &summary);
  ASSERT_EQ(summary.joints.size(), 1u);
  EXPECT_LT(summary.joints[0].spread_rad[1], 0.3 * summary.joints[0].spread_rad[0]);
  EXPECT_GE(summary.joints[0].freedom, 0);
  EXPECT_LT(summary.joints[0].freedom, OneAxisJointOptions{}.max_freedom);
  EXPECT_FALSE(summary.joints[0].one_axis);
  EXPECT_EQ(summary.placed, 0);
  EXPECT_EQ(joints[0].world, before);
}

// A hinge already placed on its axis (JointEstimate::hinge) is measured and left alone.
TEST(CalibratorOneAxisJoints, AHingeAlreadyPlacedIsLeftAlone) {
  const OneAxisScene scene = MakeOneAxisScene(0.02);
  std::vector<JointEstimate> joints = {OffAxisJoint(scene, 0.1)};
  joints[0].hinge = true;
  const std::vector<Eigen::Vector3d> before = joints[0].world;
  OneAxisJointsSummary summary;
  PlaceOneAxisJoints(scene.sequence, {{0, 1, 2, 3}, {4, 5, 6, 7}}, {}, &joints, &summary);
  EXPECT_EQ(summary.placed, 0);
  EXPECT_EQ(joints[0].world, before);
}

}  // namespace
}  // namespace mocap::calibrator
