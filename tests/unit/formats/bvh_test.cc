// BVH: the writer's text, a round trip through the reader, the ZXY Euler conversion against
// rotation matrices, and the Z-up → Y-up change of axes.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "services/formats/bvh.h"

namespace mocap::formats {
namespace {

BvhFile ThreeJointArm() {
  BvhFile bvh;
  bvh.frame_time_s = 1.0 / 120;
  bvh.joints.push_back(MakeBvhJoint("Hips", -1, {0, 0, 0}, true));
  bvh.joints.push_back(MakeBvhJoint("Spine", 0, {0, 10, 0}));
  bvh.joints.push_back(MakeBvhJoint("Head", 1, {0, 30, 0}));
  bvh.joints[2].end_site = Eigen::Vector3d(0, 15, 0);
  bvh.joints.push_back(MakeBvhJoint("LeftUpperLeg", 0, {9, -5, 0}));
  for (int f = 0; f < 5; ++f)
    bvh.frames.push_back({0.5 * f, 95, -1, 10.0 * f, -5, 2, 1, 2, 3, 0, 0, 45, -30, 20, 10});
  return bvh;
}

TEST(FormatsBvh, WritesTheHierarchyAnimationToolsExpect) {
  auto text = SerializeBvh(ThreeJointArm());
  ASSERT_TRUE(text.ok()) << text.status().message();
  EXPECT_EQ(text->rfind("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.000000 0.000000 0.000000\n"
                        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                        "\tJOINT Spine\n\t{\n\t\tOFFSET 0.000000 10.000000 0.000000\n"
                        "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Head\n",
                        0),
            0u)
      << text.value();
  EXPECT_NE(text->find("\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0.000000 15.000000 0.000000\n\t\t\t}\n"),
            std::string::npos);
  EXPECT_NE(text->find("MOTION\nFrames: 5\nFrame Time: 0.00833333\n"), std::string::npos);
  // A leaf without an end site still gets one (readers require it).
  EXPECT_NE(text->find("JOINT LeftUpperLeg\n\t{\n\t\tOFFSET 9.000000 -5.000000 0.000000\n"
                       "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site"),
            std::string::npos);
}

TEST(FormatsBvh, RoundTripThroughTheReader) {
  const BvhFile original = ThreeJointArm();
  auto text = SerializeBvh(original);
  ASSERT_TRUE(text.ok());
  auto read = ParseBvh(text.value());
  ASSERT_TRUE(read.ok()) << read.status().message();
  ASSERT_EQ(read->joints.size(), original.joints.size());
  for (size_t j = 0; j < original.joints.size(); ++j) {
    EXPECT_EQ(read->joints[j].name, original.joints[j].name);
    EXPECT_EQ(read->joints[j].parent, original.joints[j].parent);
    EXPECT_EQ(read->joints[j].offset, original.joints[j].offset);
    EXPECT_EQ(read->joints[j].channels, original.joints[j].channels);
  }
  EXPECT_EQ(*read->joints[2].end_site, Eigen::Vector3d(0, 15, 0));
  EXPECT_NEAR(read->frame_time_s, 1.0 / 120, 1e-8);
  EXPECT_EQ(read->frames, original.frames);
  EXPECT_EQ(SerializeBvh(read.value()).value(), text.value());
  EXPECT_EQ(read->ChannelIndex(1, BvhChannel::kXrotation), 7);
  EXPECT_EQ(read->ChannelIndex(0, BvhChannel::kYposition), 1);
  EXPECT_EQ(read->FindJoint("Head"), 2);
  // Large values print in full (a short buffer once cut them).
  BvhFile big = original;
  big.frames[0][4] = 4.4e90;
  auto big_read = ParseBvh(SerializeBvh(big).value());
  ASSERT_TRUE(big_read.ok());
  EXPECT_EQ(big_read->frames[0][4], 4.4e90);
}

TEST(FormatsBvh, RefusesWhatReadersCannotRead) {
  BvhFile bvh = ThreeJointArm();
  bvh.frames[2].pop_back();
  EXPECT_NE(SerializeBvh(bvh).status().message().find("frame 2 has 14 values for 15"), std::string::npos);
  BvhFile order = ThreeJointArm();
  order.joints[3].parent = 2;  // fine: Head's child
  EXPECT_TRUE(SerializeBvh(order).ok());
  order.joints[2].parent = 0;  // Head under Hips but listed before LeftUpperLeg's parent...
  order.joints[3].parent = 1;  // ... LeftUpperLeg under Spine after Head: not depth-first
  EXPECT_FALSE(SerializeBvh(order).ok());
  const auto bad = ParseBvh("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 x\n", "bad.bvh");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("bad.bvh: line 4: expected a number, found 'x'"), std::string::npos)
      << bad.status().message();
  auto text = SerializeBvh(ThreeJointArm()).value();
  const auto cut = ParseBvh(text.substr(0, text.size() - 20), "cut.bvh");
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().message().find("frame 4 of 5"), std::string::npos) << cut.status().message();
  EXPECT_FALSE(ParseBvh("HIERARCHY ROOT a { OFFSET 0 0 0 CHANNELS 1 Wrotation }").ok());
  EXPECT_FALSE(ParseBvh("HIERARCHY ROOT a { OFFSET 0 0 0 CHANNELS 0 } MOTION Frames: 1e12 Frame Time: 1").ok());
}

TEST(FormatsBvh, EulerZxyMatchesRotationMatrices) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-179, 179), tilt(-89, 89);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d zxy(angle(rng), tilt(rng), angle(rng));
    const Eigen::Matrix3d r = RotationFromEulerZxyDegrees(zxy);
    // Intrinsic Z, then X, then Y.
    const Eigen::Matrix3d expected =
        (Eigen::AngleAxisd(zxy[0] * M_PI / 180, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(zxy[1] * M_PI / 180, Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(zxy[2] * M_PI / 180, Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
    ASSERT_TRUE(r.isApprox(expected, 1e-12));
    ASSERT_TRUE(EulerZxyDegrees(r).isApprox(zxy, 1e-9)) << zxy.transpose();
  }
  // Gimbal lock: x = 90°, the angles differ but the rotation is the same.
  const Eigen::Matrix3d locked = RotationFromEulerZxyDegrees({30, 90, 20});
  EXPECT_TRUE(RotationFromEulerZxyDegrees(EulerZxyDegrees(locked)).isApprox(locked, 1e-9));
}

TEST(FormatsBvh, ZUpBecomesYUp) {
  const Eigen::Matrix3d c = ZUpToYUp();
  EXPECT_EQ(c * Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 1, 0));  // up stays up
  EXPECT_EQ(c * Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(c * Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, -1));
  EXPECT_NEAR(c.determinant(), 1.0, 1e-15);  // still right-handed
}

}  // namespace
}  // namespace mocap::formats
