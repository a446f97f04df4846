#include "services/sim/motion.h"

#include <gtest/gtest.h>

#include "services/model/kinematics.h"

namespace mocap::sim {
namespace {

Motion Make(MotionKind kind, const ActorBody& body, double seconds = 10) {
  MotionOptions o;
  o.seconds = seconds;
  Result<Motion> m = MakeMotion(kind, body, o);
  EXPECT_TRUE(m.ok()) << m.status().message();
  return std::move(m).value();
}

class SimMotionTest : public ::testing::TestWithParam<MotionKind> {};

TEST_P(SimMotionTest, BoneLengthsConstantJointsWithinLimitsFeetOnTheFloorAndSmooth) {
  BodyOptions bo;
  bo.articulation = Articulation::kFull;
  const HumanoidBody body = MakeHumanoid(11, bo);
  const model::Skeleton& s = body.skeleton;
  const Motion m = Make(GetParam(), body, GetParam() == MotionKind::kGym ? 20 : 10);
  ASSERT_EQ(m.frame_count, GetParam() == MotionKind::kGym ? 2400 : 1200);
  std::vector<Eigen::Isometry3d> poses, rest;
  model::ForwardKinematics(s, std::vector<double>(s.parameter_count(), 0.0), &rest);
  double lowest = 1e9, highest = -1e9;
  for (int f = 0; f < m.frame_count; ++f) {
    std::vector<double> p(m.Frame(f).begin(), m.Frame(f).end());
    ASSERT_FALSE(model::ClampToLimits(s, p)) << "frame " << f << " outside the joint limits";
    model::ForwardKinematics(s, m.Frame(f), &poses);
    for (int b = 1; b < s.bone_count(); ++b) {
      const int parent = s.bone(b).parent;
      const double length = (poses[b].translation() - poses[parent].translation()).norm();
      const double rest_length = (rest[b].translation() - rest[parent].translation()).norm();
      ASSERT_NEAR(length, rest_length, 1e-9) << s.bone(b).name << " frame " << f;
    }
    for (const char* foot : {"LeftFoot", "RightFoot"}) {
      lowest = std::min(lowest, poses[s.FindBone(foot)].translation().z());
      highest = std::max(highest, poses[s.FindBone(foot)].translation().z());
    }
  }
  EXPECT_GT(lowest, 0.0) << "an ankle went below the floor";
  // Smooth: the third difference of every parameter stays small (C2 trajectories).
  double max_jerk_step = 0;
  for (int f = 3; f < m.frame_count; ++f)
    for (int k = 6; k < m.parameter_count; ++k) {
      const double d3 = m.Frame(f)[k] - 3 * m.Frame(f - 1)[k] + 3 * m.Frame(f - 2)[k] - m.Frame(f - 3)[k];
      max_jerk_step = std::max(max_jerk_step, std::abs(d3));
    }
  EXPECT_LT(max_jerk_step, 2e-3) << "a joint jerks (third difference per frame, rad)";
  // The root turns smoothly (its rotation vector flips where the heading passes pi; the
  // rotation does not).
  for (int f = 1; f < m.frame_count; ++f) {
    const auto q0 = model::QuaternionFromRotationVector(m.Frame(f - 1).data() + 3);
    const auto q1 = model::QuaternionFromRotationVector(m.Frame(f).data() + 3);
    ASSERT_LT(q0.angularDistance(q1), 0.02) << "root turns too fast at frame " << f;
  }
}

INSTANTIATE_TEST_SUITE_P(AllHumanMotions, SimMotionTest,
                         ::testing::Values(MotionKind::kTPose, MotionKind::kGym, MotionKind::kWalk,
                                           MotionKind::kReach, MotionKind::kHead),
                         [](const auto& info) { return std::string(MotionKindName(info.param)); });

// The calibration exercise must move every joint through most of its range, or a calibrator
// cannot find it.
TEST(SimMotion, GymCoversEveryJointRange) {
  for (Articulation articulation : {Articulation::kObservable, Articulation::kFull}) {
    BodyOptions bo;
    bo.articulation = articulation;
    const HumanoidBody body = MakeHumanoid(12, bo);
    const model::Skeleton& s = body.skeleton;
    const Motion m = Make(MotionKind::kGym, body, 20);
    // The first second is the T-pose.
    for (int f = 0; f < 110; ++f)
      for (int k = 6; k < m.parameter_count; ++k) ASSERT_NEAR(m.Frame(f)[k], 0.0, 1e-12);
    for (const model::BoneDef& b : s.bones()) {
      if (b.parent < 0) continue;
      for (size_t c = 0; c < b.limits.size(); ++c) {
        double lo = 1e9, hi = -1e9;
        for (int f = 0; f < m.frame_count; ++f) {
          const double v = m.Frame(f)[b.first_parameter + c];
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        const double range = b.limits[c].max_rad - b.limits[c].min_rad;
        EXPECT_GE((hi - lo) / range, 0.85) << b.name << " component " << c;
      }
    }
  }
}

TEST(SimMotion, WalkLoopsAroundTheVolume) {
  const HumanoidBody body = MakeHumanoid(13, {});
  const Motion m = Make(MotionKind::kWalk, body, 12);
  double travelled = 0;
  for (int f = 1; f < m.frame_count; ++f)
    travelled += (Eigen::Vector2d(m.Frame(f)[0], m.Frame(f)[1]) -
                  Eigen::Vector2d(m.Frame(f - 1)[0], m.Frame(f - 1)[1])).norm();
  EXPECT_NEAR(travelled, 1.2 * 11.5, 0.5);
  for (int f = 0; f < m.frame_count; ++f)
    EXPECT_NEAR(Eigen::Vector2d(m.Frame(f)[0], m.Frame(f)[1]).norm(), 1.6, 1e-9);
}

TEST(SimMotion, WandSweepsTheVolume) {
  const ActorBody wand = MakeWand();
  const Motion m = Make(MotionKind::kWand, wand, 30);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int f = 0; f < m.frame_count; ++f) {
    const Eigen::Vector3d p(m.Frame(f)[0], m.Frame(f)[1], m.Frame(f)[2]);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  EXPECT_GT(hi.x() - lo.x(), 2.0);
  EXPECT_GT(hi.y() - lo.y(), 2.0);
  EXPECT_GT(hi.z() - lo.z(), 1.0);
  EXPECT_GT(lo.z(), 0.2);
}

TEST(SimMotion, BadRequestsAreRefusedWithAReason) {
  const HumanoidBody body = MakeHumanoid(1, {});
  MotionOptions o;
  o.seconds = -1;
  const Result<Motion> bad = MakeMotion(MotionKind::kGym, body, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("seconds"), std::string::npos);
  EXPECT_FALSE(MakeMotion(MotionKind::kWand, body, {}).ok());
  EXPECT_FALSE(MakeMotion(MotionKind::kWalk, MakeWand(), {}).ok());
  EXPECT_FALSE(ParseMotionKind("dance").ok());
}

}  // namespace
}  // namespace mocap::sim
