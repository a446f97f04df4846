#include "services/sim/body.h"

#include <gtest/gtest.h>

#include <set>

#include "services/model/humanoid_template.h"
#include "services/model/kinematics.h"

namespace mocap::sim {
namespace {

// World rest positions of all markers.
std::vector<Eigen::Vector3d> RestMarkers(const ActorBody& body) {
  std::vector<double> params(body.skeleton.parameter_count(), 0.0);
  params[2] = body.standing_root_height_m;
  std::vector<Eigen::Isometry3d> poses;
  model::ForwardKinematics(body.skeleton, params, &poses);
  std::vector<Eigen::Vector3d> markers;
  model::MarkerPositions(body.skeleton, poses, &markers);
  return markers;
}

TEST(SimBody, FullBody41FollowsTheCmuLabelsAndTemplate) {
  const HumanoidBody body = MakeHumanoid(1, {});
  const model::Skeleton& s = body.skeleton;
  ASSERT_EQ(s.marker_count(), 41);
  const std::set<std::string> cmu = {
      "LBWT", "RBWT", "LFWT", "LTHI", "RFRM", "RTHI", "RWRB", "RWRA", "STRN", "T10", "RFIN",
      "RUPA", "LKNE", "RKNE", "LUPA", "CLAV", "LELB", "RSHO", "LFRM", "LSHN", "RSHN", "LBHD",
      "LFHD", "RBHD", "RFHD", "RANK", "LANK", "RHEE", "LHEE", "LTOE", "RTOE", "LMT5", "RMT5",
      "RFWT", "RELB", "RBAC", "LSHO", "C7",   "LWRA", "LFIN", "LWRB"};
  std::set<std::string> ours;
  for (const auto& m : s.markers()) ours.insert(m.name);
  EXPECT_EQ(ours, cmu);
  EXPECT_EQ(s.bone(0).name, "Hips");
  EXPECT_EQ(s.bone(0).joint, v1::JOINT_TYPE_FREE);
  for (const auto& b : s.bones()) EXPECT_GE(model::HumanoidTemplateIndex(b.name), 0) << b.name;
  // Observable articulation: the unmarked Spine, Neck, clavicles and toes are folded away.
  EXPECT_EQ(s.FindBone("Spine"), -1);
  EXPECT_EQ(s.FindBone("LeftToes"), -1);
  EXPECT_EQ(s.bone(s.FindBone("LeftLowerLeg")).joint, v1::JOINT_TYPE_HINGE);
  EXPECT_EQ(s.bone(s.FindBone("LeftLowerArm")).joint, v1::JOINT_TYPE_HINGE);
  EXPECT_EQ(s.bone(s.FindBone("LeftHand")).joint, v1::JOINT_TYPE_UNIVERSAL);
  EXPECT_EQ(s.bone(s.FindBone("RightFoot")).joint, v1::JOINT_TYPE_UNIVERSAL);
  EXPECT_EQ(s.bone(s.FindBone("LeftUpperLeg")).joint, v1::JOINT_TYPE_BALL);
  for (const auto& b : s.bones())
    if (b.parent >= 0) {
      EXPECT_FALSE(b.limits.empty()) << b.name;
    }
  for (const auto& b : s.bones()) EXPECT_FALSE(b.markers.empty()) << b.name << " has no marker";
}

TEST(SimBody, FullArticulationHasAll21TemplateBones) {
  BodyOptions o;
  o.articulation = Articulation::kFull;
  const HumanoidBody body = MakeHumanoid(2, o);
  ASSERT_EQ(body.skeleton.bone_count(), 21);
  for (int i = 0; i < 21; ++i)
    EXPECT_EQ(body.skeleton.bone(i).name, model::kHumanoidTemplate[i].name);
  EXPECT_EQ(body.skeleton.bone(body.skeleton.FindBone("Spine")).joint, v1::JOINT_TYPE_BALL);
  EXPECT_EQ(body.skeleton.bone(body.skeleton.FindBone("Neck")).joint, v1::JOINT_TYPE_BALL);
  EXPECT_EQ(body.skeleton.bone(body.skeleton.FindBone("LeftToes")).joint, v1::JOINT_TYPE_HINGE);
}

TEST(SimBody, HeightAndProportionsVaryBySeedWithinRange) {
  std::set<double> heights;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    const HumanoidBody body = MakeHumanoid(seed, {});
    EXPECT_GE(body.height_m, 1.5);
    EXPECT_LE(body.height_m, 1.95);
    heights.insert(body.height_m);
    // Standing in the rest pose: markers between the floor and the head top, none below it.
    for (const auto& m : RestMarkers(body)) {
      EXPECT_GT(m.z(), 0.0);
      EXPECT_LT(m.z(), body.height_m + 0.02);
    }
    const model::Skeleton& s = body.skeleton;
    const double thigh = s.bone(s.FindBone("LeftUpperLeg")).length_m;
    EXPECT_NEAR(thigh / body.height_m, 0.245, 0.04);
  }
  EXPECT_EQ(heights.size(), 40u);
  const HumanoidBody again = MakeHumanoid(7, {});
  EXPECT_EQ(again.skeleton.ToProto().SerializeAsString(),
            MakeHumanoid(7, {}).skeleton.ToProto().SerializeAsString());
}

TEST(SimBody, MarkersSitOnTheSkinAFewCentimetresOffTheBoneAxis) {
  const HumanoidBody body = MakeHumanoid(3, {});
  for (const auto& m : body.skeleton.markers()) {
    // Distance from the marker to the bone's axis (its capsule segments).
    double best = 1e9;
    for (const Capsule& c : body.capsules) {
      if (c.bone != m.bone) continue;
      const Eigen::Vector3d ab = c.b - c.a;
      const double t = std::clamp((m.offset - c.a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
      best = std::min(best, (m.offset - (c.a + t * ab)).norm() - c.radius_m);
    }
    EXPECT_NEAR(best, 0.009, 0.0015) << m.name << " is not on the skin";
  }
}

TEST(SimBody, PartialAndRandomMarkerSets) {
  auto make = [](MarkerSet set) {
    BodyOptions o;
    o.marker_set = set;
    return MakeHumanoid(5, o);
  };
  EXPECT_EQ(make(MarkerSet::kUpperBody).skeleton.marker_count(), 27);
  EXPECT_EQ(make(MarkerSet::kUpperBody).skeleton.FindBone("LeftUpperLeg"), -1);
  EXPECT_EQ(make(MarkerSet::kNoLeftArm).skeleton.marker_count(), 35);
  EXPECT_EQ(make(MarkerSet::kNoLeftArm).skeleton.FindBone("LeftLowerArm"), -1);
  EXPECT_EQ(make(MarkerSet::kNoRightLeg).skeleton.marker_count(), 34);
  const HumanoidBody random = make(MarkerSet::kRandom);
  EXPECT_EQ(random.skeleton.bone_count(), 21);
  for (const auto& b : random.skeleton.bones()) {
    EXPECT_GE(b.markers.size(), 1u) << b.name;
    EXPECT_LE(b.markers.size(), 4u) << b.name;
  }
  EXPECT_TRUE(ParseMarkerSet("upper").ok());
  const Result<MarkerSet> bad = ParseMarkerSet("vicon");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("full41"), std::string::npos);
}

TEST(SimBody, SoftTissueWobbleIsSmallSmoothAndSeeded) {
  BodyOptions o;
  o.wobble_m = 0.003;
  const HumanoidBody body = MakeHumanoid(4, o);
  double sum2 = 0;
  int n = 0;
  double max_step = 0;
  for (const SoftTissue& s : body.soft_tissue)
    for (int f = 0; f < 1200; ++f) {
      const Eigen::Vector3d d = s.At(f / 120.0);
      sum2 += d.squaredNorm() / 3;
      ++n;
      max_step = std::max(max_step, (s.At((f + 1) / 120.0) - d).norm());
    }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.003, 0.0008);
  EXPECT_LT(max_step, 0.0015);  // < 1.5 mm per frame at 120 Hz: smooth
}

TEST(SimBody, WandHasThreeCollinearMarkersAtKnownDistances) {
  const ActorBody wand = MakeWand();
  ASSERT_EQ(wand.skeleton.marker_count(), 3);
  EXPECT_FALSE(wand.humanoid);
  EXPECT_NEAR((wand.skeleton.marker(1).offset - wand.skeleton.marker(0).offset).norm(), 0.20, 1e-12);
  EXPECT_NEAR((wand.skeleton.marker(2).offset - wand.skeleton.marker(0).offset).norm(), 0.50, 1e-12);
}

TEST(SimBody, ValidateNamesTheBadField) {
  BodyOptions o;
  o.height_m = 2.3;
  const Status s = o.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("height_m"), std::string::npos);
  EXPECT_NE(s.message().find("1.5..1.95"), std::string::npos);
}

}  // namespace
}  // namespace mocap::sim
