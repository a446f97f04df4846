// Marker clustering (marker_clustering.h) on exact ground truth: what the distance variations
// can and cannot tell about a limb whose joint barely turned.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "calibrator/marker_clustering.h"

namespace mocap::calibrator {
namespace {

// A pelvis of four markers that travels and turns, a chest of four that bends over it by a
// quarter radian, and a leg hung from the hip whose knee and ankle stay still: thigh, shank and
// foot markers move as one body, swinging about the hip by `hip_rad` (two slow sinusoids). Every
// marker wobbles 2 mm RMS at 0.3-2.5 Hz on its bone (the studio's soft tissue) plus 0.5 mm of
// sensor noise. The studio's gym legs (seeds 2 and 6) move that little in the frames the
// labelling's foot tracks hold (none of their leg's own exercise): a foot marker keeps its
// distances to the pelvis's markers within 2.6-3.5 mm std, its own foot's within 2.8-3.2.
struct StillLegScene {
  LabelledSequence sequence;
  std::vector<int> pelvis, chest, leg, foot;  // foot: the leg's markers below the ankle
  std::vector<int> thigh, shank;               // the leg above and below the knee
};

// `knee_rad`: the knee (0.70 m below the hip, between the thigh's three markers and the rest)
// bends by that much (a slow sinusoid) and carries the lowest shank marker and the foot's.
StillLegScene MakeStillLegScene(double hip_rad, uint64_t seed, double knee_rad = 0) {
  StillLegScene scene;
  const int frames = 2400;
  const double rate = 120;
  const std::vector<Eigen::Vector3d> pelvis = {
      {0.12, 0.08, 0.0}, {-0.12, 0.08, 0.0}, {0.10, -0.09, 0.02}, {-0.10, -0.09, 0.02}};
  const std::vector<Eigen::Vector3d> chest = {
      {0.15, 0.09, 0.30}, {-0.15, 0.09, 0.30}, {0.0, -0.11, 0.38}, {0.02, 0.12, 0.45}};
  // In the hip's frame (the hip 0.09 m right of the pelvis's centre, 0.08 m below it).
  const std::vector<Eigen::Vector3d> leg = {{0.06, 0.02, -0.25},  {0.05, 0.0, -0.45},
                                            {0.05, 0.03, -0.65},  {0.04, 0.0, -0.84},
                                            {0.0, -0.07, -0.92},  {0.0, 0.16, -0.93},
                                            {0.05, 0.11, -0.92}};
  const Eigen::Vector3d hip(0.09, 0.0, -0.08), waist(0.0, 0.0, 0.1), knee(0.05, 0.0, -0.70);
  const int n = static_cast<int>(pelvis.size() + chest.size() + leg.size());
  for (int i = 0; i < 4; ++i) scene.pelvis.push_back(i);
  for (int i = 4; i < 8; ++i) scene.chest.push_back(i);
  for (int i = 8; i < n; ++i) scene.leg.push_back(i);
  scene.foot = {12, 13, 14};
  scene.thigh = {8, 9, 10};
  scene.shank = {11, 12, 13, 14};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  std::normal_distribution<double> noise(0, 0.0005);
  std::vector<Eigen::Matrix3d> amp(n), freq(n), phase(n);
  for (int m = 0; m < n; ++m)
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < 3; ++k) {
        amp[m](a, k) = 0.002 * std::sqrt(2.0 / 3.0);
        freq[m](a, k) = 0.3 + 2.2 * uni(rng);
        phase[m](a, k) = 2 * M_PI * uni(rng);
      }
  scene.sequence.rate_hz = rate;
  scene.sequence.frame_count = frames;
  scene.sequence.positions.assign(n, std::vector<Eigen::Vector3d>(frames));
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate;
    const Eigen::Isometry3d world_from_pelvis =
        Eigen::Translation3d(0.4 * std::sin(0.2 * t), 0.3 * std::cos(0.15 * t), 1.0) *
        Eigen::AngleAxisd(0.8 * std::sin(0.25 * t), Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d pelvis_from_chest =
        Eigen::Translation3d(waist) *
        Eigen::AngleAxisd(0.25 * std::sin(0.9 * t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.2 * std::sin(0.6 * t + 1), Eigen::Vector3d::UnitY()) *
        Eigen::Translation3d(-waist);
    const Eigen::Isometry3d pelvis_from_leg =
        Eigen::Translation3d(hip) *
        Eigen::AngleAxisd(hip_rad * std::sin(0.8 * t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(hip_rad * std::sin(0.5 * t + 2), Eigen::Vector3d::UnitY());
    for (int m = 0; m < n; ++m) {
      Eigen::Vector3d p;
      if (m < 4)
        p = world_from_pelvis * pelvis[m];
      else if (m < 8)
        p = world_from_pelvis * (pelvis_from_chest * chest[m - 4]);
      else if (m < 11 || knee_rad == 0)
        p = world_from_pelvis * (pelvis_from_leg * leg[m - 8]);
      else
        p = world_from_pelvis *
            (pelvis_from_leg *
             (Eigen::Translation3d(knee) *
              Eigen::AngleAxisd(knee_rad * std::sin(0.7 * t + 0.5), Eigen::Vector3d::UnitX()) *
              Eigen::Translation3d(-knee) * leg[m - 8]));
      for (int a = 0; a < 3; ++a) {
        for (int k = 0; k < 3; ++k)
          p[a] += amp[m](a, k) * std::sin(2 * M_PI * freq[m](a, k) * t + phase[m](a, k));
        p[a] += noise(rng);
      }
      scene.sequence.positions[m][f] = p;
    }
  }
  return scene;
}

// With the hip swinging 0.015 rad (0.9 degrees) a foot marker's distances to the pelvis's markers
// vary within the clustering's own rigid threshold (1.6 times the recording's pair noise level):
// they hold no evidence that it is not on the pelvis. In the pelvis's frame the same swing moves
// it by a centimetre and more: put on the pelvis, it is the one track there that does not follow
// the frame of the others (4.3-4.6 times the pelvis's own residual; the studio's gym 3.5-4.2); on
// the truth's bones no track is off its frame.
TEST(CalibratorClusteringStillLeg, FootMarkerOnThePelvisIsOffItsFrame) {
  for (uint64_t seed : {1, 2, 3}) {
    const StillLegScene scene = MakeStillLegScene(0.015, seed);
    const DistanceVariation v = ComputeDistanceVariation(scene.sequence, 30);
    const double rigid = MarkerClusteringOptions{}.noise_ratio * PairNoiseLevel(v.stddev, 0.002);
    const int heel = scene.foot[0];
    double worst_to_pelvis = 0;
    for (int p : scene.pelvis) worst_to_pelvis = std::max(worst_to_pelvis, v.stddev(heel, p));
    EXPECT_LT(worst_to_pelvis, rigid) << "seed " << seed << ": the distances do tell";

    const std::vector<std::vector<int>> truth = {scene.pelvis, scene.chest, scene.leg};
    std::vector<double> ratio;
    EXPECT_TRUE(TracksOffTheirFrame(scene.sequence, {}, truth, &ratio).empty()) << "seed " << seed;
    std::vector<std::vector<int>> wrong = truth;
    wrong[0].push_back(heel);
    std::erase(wrong[2], heel);
    const std::vector<int> off = TracksOffTheirFrame(scene.sequence, {}, wrong, &ratio);
    ASSERT_EQ(off.size(), 1u) << "seed " << seed;
    EXPECT_EQ(off[0], heel) << "seed " << seed;
    EXPECT_GT(ratio[0], 1.5 * MarkerClusteringOptions{}.off_frame_ratio) << "seed " << seed;
    std::printf("seed %d: heel to the pelvis's markers %.2f mm std (rigid below %.2f), in the "
                "pelvis's frame %.1f times the pelvis's own residual\n",
                static_cast<int>(seed), worst_to_pelvis * 1000, rigid * 1000, ratio[0]);
    // Off, the rule finds nothing.
    MarkerClusteringOptions no_rule;
    no_rule.off_frame_ratio = 0;
    EXPECT_TRUE(TracksOffTheirFrame(scene.sequence, no_rule, wrong, &ratio).empty());
  }
}

// The pelvis's bones below it: the chest and the leg (or its thigh and shank).
std::vector<std::vector<int>> BelowThePelvis(size_t bones) {
  std::vector<std::vector<int>> candidates(bones);
  for (size_t b = 1; b < bones; ++b) candidates[0].push_back(static_cast<int>(b));
  return candidates;
}

// The heel put on the pelvis goes to the one frame it follows: the leg's, where it leaves about
// the leg's own markers' residual (the chest's frame many times more).
TEST(CalibratorClusteringStillLeg, FootMarkerOnThePelvisGoesToTheLegItFollows) {
  for (uint64_t seed : {1, 2, 3}) {
    const StillLegScene scene = MakeStillLegScene(0.015, seed);
    const int heel = scene.foot[0];
    std::vector<std::vector<int>> bones = {scene.pelvis, scene.chest, scene.leg};
    bones[0].push_back(heel);
    std::erase(bones[2], heel);
    const std::vector<OffFrameTrack> placed =
        JudgeTracksOffTheirFrame(scene.sequence, {}, BelowThePelvis(bones.size()), bones);
    ASSERT_EQ(placed.size(), 1u) << "seed " << seed;
    EXPECT_EQ(placed[0].track, heel);
    EXPECT_EQ(placed[0].from_bone, 0);
    ASSERT_EQ(placed[0].follows_bone, 2) << "seed " << seed;
    ASSERT_EQ(placed[0].candidates.size(), 2u);
    EXPECT_LT(placed[0].candidates[0].ratio(), 1.3);
    // Moved into the bone it follows, the heel makes the truth's bones again.
    std::erase(bones[placed[0].from_bone], heel);
    bones[placed[0].follows_bone].push_back(heel);
    std::sort(bones[2].begin(), bones[2].end());
    EXPECT_EQ(bones[2], scene.leg);
    EXPECT_EQ(bones[0], scene.pelvis);
    std::printf("seed %d: heel on the pelvis %.1f times its members' residual, in the leg's frame "
                "%.2f, the chest's %.1f\n",
                static_cast<int>(seed), placed[0].ratio_here, placed[0].candidates[0].ratio(),
                placed[0].candidates[1].ratio());
  }
}

// A bone of three has no frame of two others to measure its own members in, so how far a track
// is from it says nothing fair: the heel that is on the shank (three markers without it) leaves
// 2.4-2.6 times the shank's members' residual in the frame of all three (unbiased for the fit's
// six degrees of freedom) whether the knee bends or not, and the still knee's thigh of three 3.7-4.0.
// Such bones are no candidates: the heel stays on the pelvis, named.
TEST(CalibratorClusteringStillLeg, ABoneOfThreeIsNoEvidence) {
  for (uint64_t seed : {1, 2}) {
    for (double knee_rad : {0.3, 0.0}) {
      const StillLegScene scene = MakeStillLegScene(0.015, seed, knee_rad);
      const int heel = scene.foot[0];
      std::vector<std::vector<int>> bones = {scene.pelvis, scene.chest, scene.thigh, scene.shank};
      bones[0].push_back(heel);
      std::erase(bones[3], heel);
      const std::vector<std::vector<int>> before = bones;
      const std::vector<OffFrameTrack> placed =
          JudgeTracksOffTheirFrame(scene.sequence, {}, BelowThePelvis(bones.size()), bones);
      ASSERT_EQ(placed.size(), 1u) << "seed " << seed << " knee " << knee_rad;
      EXPECT_EQ(placed[0].track, heel);
      EXPECT_EQ(placed[0].follows_bone, -1) << "seed " << seed << " knee " << knee_rad;
      ASSERT_EQ(placed[0].candidates.size(), 1u);  // the chest
      EXPECT_EQ(placed[0].candidates[0].bone, 1);
      EXPECT_EQ(bones, before);
      const FrameFollowing shank = FollowFrame(scene.sequence, bones[3], heel, 600);
      EXPECT_TRUE(std::isfinite(shank.residual_m));
      EXPECT_FALSE(std::isfinite(shank.members_m));
    }
  }
}

// The margin: a candidate is taken only when the others are clearly worse; asked for fifty times
// worse, the chest's 41.5 times the leg's 1.01 is not enough and the heel stays.
TEST(CalibratorClusteringStillLeg, FootMarkerStaysWhenNoFrameIsClearlyBest) {
  const StillLegScene scene = MakeStillLegScene(0.015, 1);
  const int heel = scene.foot[0];
  std::vector<std::vector<int>> bones = {scene.pelvis, scene.chest, scene.leg};
  bones[0].push_back(heel);
  std::erase(bones[2], heel);
  const std::vector<std::vector<int>> before = bones;
  MarkerClusteringOptions strict;
  strict.follow_margin = 1.0 / 50;
  const std::vector<OffFrameTrack> placed =
      JudgeTracksOffTheirFrame(scene.sequence, strict, BelowThePelvis(bones.size()), bones);
  ASSERT_EQ(placed.size(), 1u);
  EXPECT_EQ(placed[0].follows_bone, -1);
  EXPECT_EQ(bones, before);
  // Nor when the best is far above its members' own (asked for half of it).
  MarkerClusteringOptions tight;
  tight.follow_ratio = 0.5;
  EXPECT_EQ(JudgeTracksOffTheirFrame(scene.sequence, tight, BelowThePelvis(bones.size()), bones)
                .at(0)
                .follows_bone,
            -1);
  EXPECT_EQ(bones, before);
}

// On the truth's bones nothing is off its frame and nothing moves; with the rule off neither.
TEST(CalibratorClusteringStillLeg, TruthBonesStayAsTheyAre) {
  const StillLegScene scene = MakeStillLegScene(0.015, 1, 0.3);
  const std::vector<std::vector<int>> truth = {scene.pelvis, scene.chest, scene.thigh,
                                               scene.shank};
  std::vector<std::vector<int>> bones = truth;
  EXPECT_TRUE(
      JudgeTracksOffTheirFrame(scene.sequence, {}, BelowThePelvis(bones.size()), bones).empty());
  EXPECT_EQ(bones, truth);
  bones[0].push_back(scene.foot[0]);
  std::erase(bones[3], scene.foot[0]);
  const std::vector<std::vector<int>> wrong = bones;
  MarkerClusteringOptions no_rule;
  no_rule.off_frame_ratio = 0;
  EXPECT_TRUE(
      JudgeTracksOffTheirFrame(scene.sequence, no_rule, BelowThePelvis(bones.size()), bones)
          .empty());
  EXPECT_EQ(bones, wrong);
  // No candidates: judged, left.
  const std::vector<OffFrameTrack> placed = JudgeTracksOffTheirFrame(
      scene.sequence, {}, std::vector<std::vector<int>>(bones.size()), bones);
  ASSERT_EQ(placed.size(), 1u);
  EXPECT_EQ(placed[0].follows_bone, -1);
  EXPECT_EQ(bones, wrong);
}

// The distance stds (mm) of the studio's right leg on the 40 s gym motion of seed 1 (the truth's
// trajectories), as the clustering left it: the thigh's RTHI with the knee's RKNE, the shank's
// RSHN alone, the ankle's RANK with the foot's three. RKNE and RANK sit on their joints' axes and
// keep their distances to the markers on both sides (RKNE 2.80 to RTHI, 2.83 to RSHN; RANK 2.92 to
// RSHN, 2.60-3.34 to the foot's). The lone RSHN took the more rigid RKNE and left RTHI alone: the
// shank and the foot then joined the skeleton nowhere. The ankle's marker, from the foot of four,
// gives the truth's bones; the thigh of two keeps its knee marker.
struct JointAxisLeg {
  enum { kP0, kP1, kP2, kP3, kThigh, kKnee, kShin, kAnkle, kHeel, kToe, kMt5, kCount };
  Eigen::MatrixXd stddev = Eigen::MatrixXd::Zero(kCount, kCount);
  // The take's rigid level: 1.6 times its pair noise (2.80 mm).
  double rigid_std = 0.00449;
  JointAxisLeg() {
    for (int a = kP0; a <= kP3; ++a)
      for (int b = a + 1; b <= kP3; ++b) Set(a, b, 2.7 + 0.1 * (a + b));
    const double from_pelvis[] = {18.3, 24.1, 53.9, 71.4, 88.8, 63.3, 62.4};
    for (int a = kP0; a <= kP3; ++a)
      for (int b = kThigh; b < kCount; ++b) Set(a, b, from_pelvis[b - kThigh] + 2 * a);
    const double thigh[] = {2.80, 41.71, 54.98, 67.63, 48.37, 51.13};
    const double knee[] = {2.83, 2.82, 12.42, 17.88, 13.64};
    const double shin[] = {2.92, 10.15, 16.07, 12.79};
    const double ankle[] = {3.34, 2.60, 3.33};
    for (int b = kKnee; b < kCount; ++b) Set(kThigh, b, thigh[b - kKnee]);
    for (int b = kShin; b < kCount; ++b) Set(kKnee, b, knee[b - kShin]);
    for (int b = kAnkle; b < kCount; ++b) Set(kShin, b, shin[b - kAnkle]);
    for (int b = kHeel; b < kCount; ++b) Set(kAnkle, b, ankle[b - kHeel]);
    Set(kHeel, kToe, 2.99);
    Set(kHeel, kMt5, 3.04);
    Set(kToe, kMt5, 3.21);
  }
  void Set(int a, int b, double mm) { stddev(a, b) = stddev(b, a) = mm / 1000; }
};

std::vector<std::vector<int>> Sorted(std::vector<std::vector<int>> bones) {
  for (auto& bone : bones) std::sort(bone.begin(), bone.end());
  std::sort(bones.begin(), bones.end());
  return bones;
}

// The leg's bones as the studio's body has them: knee marker on the thigh, ankle's on the shank.
std::vector<std::vector<int>> TruthBones() {
  using L = JointAxisLeg;
  return {{L::kP0, L::kP1, L::kP2, L::kP3},
          {L::kThigh, L::kKnee},
          {L::kShin, L::kAnkle},
          {L::kHeel, L::kToe, L::kMt5}};
}

TEST(CalibratorClusteringLoneMarkers, ShankTakesTheAnkleMarkerNotTheThighsKneeMarker) {
  using L = JointAxisLeg;
  const JointAxisLeg leg;
  std::vector<std::vector<int>> bones = {{L::kP0, L::kP1, L::kP2, L::kP3},
                                         {L::kThigh, L::kKnee},
                                         {L::kShin},
                                         {L::kAnkle, L::kHeel, L::kToe, L::kMt5}};
  AbsorbIntoSingletons(leg.stddev, leg.rigid_std, &bones);
  EXPECT_EQ(Sorted(bones), Sorted(TruthBones()));
}

// A lone marker whose only rigid partner is on a bone of two still takes it, and the partner left
// alone takes its own (the 90 s take's left leg: LTHI alone, LKNE with LSHN, LANK with the foot).
TEST(CalibratorClusteringLoneMarkers, ABoneOfTwoGivesWhenNoLargerBoneCan) {
  using L = JointAxisLeg;
  const JointAxisLeg leg;
  std::vector<std::vector<int>> bones = {{L::kP0, L::kP1, L::kP2, L::kP3},
                                         {L::kThigh},
                                         {L::kKnee, L::kShin},
                                         {L::kAnkle, L::kHeel, L::kToe, L::kMt5}};
  AbsorbIntoSingletons(leg.stddev, leg.rigid_std, &bones);
  EXPECT_EQ(Sorted(bones), Sorted(TruthBones()));
  // A bone of three keeps its frame: the ankle's marker stays with the heel and the toe.
  std::vector<std::vector<int>> three = {
      {L::kP0, L::kP1, L::kP2, L::kP3}, {L::kShin}, {L::kAnkle, L::kHeel, L::kToe}};
  const std::vector<std::vector<int>> before = three;
  AbsorbIntoSingletons(leg.stddev, leg.rigid_std, &three);
  EXPECT_EQ(three, before);
}

// A pelvis (0) with a chest (1) and a head (4) above it and a thigh (2) and shank (3) below.
TEST(CalibratorClusteringBonesBelow, ChildrenAndTheirsInATree) {
  const std::vector<std::vector<int>> below = BonesBelow(5, {{0, 1}, {0, 2}, {2, 3}, {1, 4}});
  EXPECT_EQ(below[0], (std::vector<int>{1, 2, 3, 4}));
  EXPECT_EQ(below[1], (std::vector<int>{4}));
  EXPECT_EQ(below[2], (std::vector<int>{3}));
  EXPECT_TRUE(below[3].empty());
  // Edges naming no bone are ignored; a cycle ends.
  const std::vector<std::vector<int>> odd = BonesBelow(3, {{0, 1}, {1, 0}, {2, 7}, {-1, 2}});
  EXPECT_EQ(odd[0], (std::vector<int>{1}));
  EXPECT_EQ(odd[1], (std::vector<int>{0}));
  EXPECT_TRUE(odd[2].empty());
}

}  // namespace
}  // namespace mocap::calibrator
