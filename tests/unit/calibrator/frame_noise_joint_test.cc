#include "calibrator/frame_noise_joint.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <random>

#include "calibrator/bone_motion.h"
#include "calibrator/joint_estimation.h"

namespace mocap::calibrator {
namespace {

// A foot's three markers and a shin's two about an ankle at the origin of both bones, the foot
// turning 0.15 rad RMS about the ankle's main axis and 0.08 about the next (the studio's ankles
// in a gym motion) unless told otherwise, every marker with 2 mm of noise per axis in every frame.
struct AnkleScene {
  LabelledSequence sequence;
  std::vector<Eigen::Vector3d> foot_shape = {{-0.05, 0.0, -0.05}, {0.12, 0.0, -0.05},
                                             {0.09, 0.045, -0.04}};
  std::vector<Eigen::Vector3d> shin_shape = {{0.03, 0.02, 0.25}, {0.0, 0.045, 0.0}};
};

AnkleScene MakeAnkleScene(int frames, double noise_m, uint64_t seed, double turn_rad = 0.15) {
  AnkleScene scene;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, noise_m), main_turn(0, turn_rad),
      next_turn(0, turn_rad * 8 / 15);
  LabelledSequence& s = scene.sequence;
  s.frame_count = frames;
  s.positions.assign(5, std::vector<Eigen::Vector3d>(frames));
  for (int f = 0; f < frames; ++f) {
    // The shin wanders through the room; the foot turns relative to it about the ankle.
    const Eigen::Isometry3d shin =
        Eigen::Translation3d(0.3 * std::sin(0.01 * f), 0.2 * std::cos(0.013 * f), 0.5) *
        Eigen::AngleAxisd(0.5 * std::sin(0.007 * f), Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d foot =
        shin * Eigen::AngleAxisd(main_turn(rng), Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(next_turn(rng), Eigen::Vector3d::UnitX());
    auto seen = [&](const Eigen::Vector3d& p) {
      return Eigen::Vector3d(p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    };
    for (int k = 0; k < 3; ++k) s.positions[k][f] = seen(foot * scene.foot_shape[k]);
    for (int k = 0; k < 2; ++k) s.positions[3 + k][f] = seen(shin * scene.shin_shape[k]);
  }
  return scene;
}

// The error of a centre found in the foot's fitted local frame, against the ankle.
double AnkleError(const AnkleScene& scene, const BoneMotion& foot, const Eigen::Vector3d& centre) {
  const Eigen::Isometry3d foot_from_local = FitRigidTransform(foot.shape, scene.foot_shape);
  return (foot_from_local * centre).norm();
}

TEST(FrameNoiseJoint, AnkleCarriedByANoisyFootIsNotPulledTowardsItsMarkers) {
  const AnkleScene scene = MakeAnkleScene(6000, 0.002, 7);
  const BoneMotion foot = EstimateBoneMotion(scene.sequence, {0, 1, 2});
  const BoneMotion shin = EstimateBoneMotion(scene.sequence, {3, 4});
  ASSERT_TRUE(foot.rigid);
  ASSERT_FALSE(shin.rigid);
  JointEstimationOptions options;
  options.rest_range_fraction = 0;
  std::vector<int> all(scene.sequence.frame_count);
  for (int f = 0; f < scene.sequence.frame_count; ++f) all[f] = f;
  const JointEstimate sample = SolveJoint(scene.sequence, shin, foot, all, options);
  ASSERT_TRUE(sample.feasible);
  const JointEstimate exact_frames =
      SolveJointAllFrames(scene.sequence, shin, foot, options, sample);
  const FrameNoiseJoint refined = SolveJointWithFrameNoise(
      scene.sequence, foot, shin, all, exact_frames.centre_in_b, exact_frames.radius_a, options);
  ASSERT_TRUE(refined.converged);
  const double before = AnkleError(scene, foot, exact_frames.centre_in_b);
  const double after = AnkleError(scene, foot, refined.centre);
  std::printf("ankle error with the frames taken as exact %.2f mm, with their noise %.2f mm\n",
              before * 1000, after * 1000);
  // 2026-12-25: 18.75 mm and 0.77 mm.
  EXPECT_GT(before, 0.005);
  EXPECT_LT(after, 0.0015);
}

// Without noise the foot's frames are exact: the solve keeps the ankle and its distances.
TEST(FrameNoiseJoint, ExactMarkersKeepTheAnkle) {
  const AnkleScene scene = MakeAnkleScene(600, 0, 7);
  const BoneMotion foot = EstimateBoneMotion(scene.sequence, {0, 1, 2});
  const BoneMotion shin = EstimateBoneMotion(scene.sequence, {3, 4});
  JointEstimationOptions options;
  std::vector<int> all(scene.sequence.frame_count);
  for (int f = 0; f < scene.sequence.frame_count; ++f) all[f] = f;
  const JointEstimate sample = SolveJoint(scene.sequence, shin, foot, all, options);
  ASSERT_TRUE(sample.feasible);
  const FrameNoiseJoint refined = SolveJointWithFrameNoise(
      scene.sequence, foot, shin, all, sample.centre_in_b, sample.radius_a, options);
  ASSERT_TRUE(refined.converged);
  EXPECT_LT(AnkleError(scene, foot, refined.centre), 1e-4);
  EXPECT_NEAR(refined.radius[0], scene.shin_shape[0].norm(), 1e-4);
  EXPECT_NEAR(refined.radius[1], scene.shin_shape[1].norm(), 1e-4);
}

// A correction the frames do not determine better than one frame's fit places the foot's origin
// is not applied: from a dozen frames the solve keeps the centre it was given.
TEST(FrameNoiseJoint, CorrectionFewFramesDoNotDetermineIsNotApplied) {
  const AnkleScene scene = MakeAnkleScene(12, 0.002, 7);
  const BoneMotion foot = EstimateBoneMotion(scene.sequence, {0, 1, 2});
  const BoneMotion shin = EstimateBoneMotion(scene.sequence, {3, 4});
  JointEstimationOptions options;
  options.min_moving_frames = 10;
  std::vector<int> all(scene.sequence.frame_count);
  for (int f = 0; f < scene.sequence.frame_count; ++f) all[f] = f;
  const Eigen::Vector3d start(0.01, -0.01, 0.02);
  const FrameNoiseJoint refined =
      SolveJointWithFrameNoise(scene.sequence, foot, shin, all, start, {0.25, 0.05}, options);
  ASSERT_TRUE(refined.converged);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(refined.centre_covariance);
  EXPECT_GT(std::sqrt(axes.eigenvalues()[2]), foot.fit_rms_m / std::sqrt(3.0));
  EXPECT_LT((refined.centre - start).norm(), 1e-9);
}

}  // namespace
}  // namespace mocap::calibrator
