// Skeleton calibration on the demo's own calibration take: the studio's gym motion (seed 7, the
// demo's noise, ghosts and occlusion), each actor's share written as an unlabelled point-cloud
// C3D exactly as `./mocap demo` writes it (WriteCalibrationTrial) and read back as the
// calibrator reads it. Every track is traced back to the studio marker it was made of, and the
// calibrated skeleton is compared with the studio's truth: one model marker per worn marker, each
// on the bone of its truth, and the truth's tree.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <tuple>

#include "calibrator/marker_file_input.h"
#include "calibrator/skeleton_calibrator.h"
#include "calibrator/track_pieces.h"
#include "deploy/demo/calibration_trial.h"
#include "services/sim/scenario.h"
#include "tests/util/test_paths.h"

namespace mocap::calibrator {
namespace {

// The demo's studio (deploy/demo/demo_main.cc: DemoOptions and StudioOptions for the gym take).
sim::ScenarioOptions DemoGym(int actors) {
  sim::ScenarioOptions o;
  o.name = "gym";
  o.seed = 7;
  o.actors = actors;
  o.seconds = 0;
  o.ghost_rate = 0.05;
  o.occlusion = 0.1;
  return o;
}

struct TakeCalibration {
  model::Skeleton truth;
  SkeletonCalibration calibration;
  // Per labelled track: the studio marker most of its samples were (-1: a ghost), and the share
  // of its samples that were.
  std::vector<int> truth_of_track;
  std::vector<double> purity_of_track;
};

// Actor `actor`'s take, as the demo makes it, calibrated with `options`; with `track_order`
// >= 0 the labelled tracks are shuffled (by that seed) before steps 2-5.
Result<TakeCalibration> CalibrateDemoTake(const sim::Scenario& gym, int actor,
                                          const SkeletonCalibrationOptions& options,
                                          int track_order = -1) {
  const auto path = testing::ScratchDir() / ("gym_actor" + std::to_string(actor + 1) + ".c3d");
  Result<demo::CalibrationTrial> trial = demo::WriteCalibrationTrial(gym, actor, path);
  if (!trial.ok()) return trial.status();
  Result<PointCloudSequence> clouds = ReadPointClouds(path);
  if (!clouds.ok()) return clouds.status();
  Result<SkeletonCalibration> c = [&]() -> Result<SkeletonCalibration> {
    if (track_order < 0) return CalibrateSkeleton(clouds.value(), options);
    Result<LabelledSequence> labelled = LabelMarkers(clouds.value(), options.labelling, nullptr);
    if (!labelled.ok()) return labelled.status();
    std::mt19937_64 rng(static_cast<uint64_t>(track_order));
    std::shuffle(labelled->positions.begin(), labelled->positions.end(), rng);
    return CalibrateTrajectories(std::move(labelled.value()), path.string(), options);
  }();
  if (!c.ok()) return c.status();
  TakeCalibration out;
  out.truth = gym.actors[actor].skeleton();
  out.calibration = std::move(c.value());
  const LabelledSequence& labelled = out.calibration.labelled;
  for (int t = 0; t < labelled.marker_count(); ++t) {
    std::map<int, int> votes;
    int samples = 0;
    for (int f = 0; f < labelled.frame_count; ++f) {
      if (!labelled.present(t, f)) continue;
      ++samples;
      const auto& points = clouds->frames[f];
      for (size_t i = 0; i < points.size(); ++i)
        if (points[i] == labelled.positions[t][f]) {
          ++votes[trial->truth[f][i]];
          break;
        }
    }
    int best = -1, best_votes = 0;
    for (const auto& [marker, n] : votes)
      if (n > best_votes) best = marker, best_votes = n;
    out.truth_of_track.push_back(best);
    out.purity_of_track.push_back(samples ? double(best_votes) / samples : 0);
  }
  return out;
}

std::string TruthMarkerName(const TakeCalibration& c, int marker) {
  return marker >= 0 ? c.truth.marker(marker).name : std::string("ghost");
}

// Every calibrated bone with its model markers (and the studio marker of each) and its parent.
std::string Describe(const TakeCalibration& c) {
  const model::Skeleton& s = c.calibration.skeleton;
  std::ostringstream out;
  for (int b = 0; b < s.bone_count(); ++b) {
    out << "  " << s.bone(b).name << " <- "
        << (s.bone(b).parent >= 0 ? s.bone(s.bone(b).parent).name : std::string("-")) << ":";
    for (size_t t = 0; t < c.calibration.bone_of_marker.size(); ++t)
      if (c.calibration.bone_of_marker[t] == b)
        out << " " << TruthMarkerName(c, c.truth_of_track[t]) << "("
            << static_cast<int>(100 * c.purity_of_track[t]) << "%)";
    out << "\n";
  }
  out << "  " << c.calibration.summary.merged_split_tracks << " split tracks merged, "
      << c.calibration.summary.merged_shape_pieces << " by shape; "
      << c.calibration.summary.seconds << " s\n";
  for (const auto& w : c.calibration.summary.warnings) out << "  warning: " << w << "\n";
  return out.str();
}

// What must hold of a skeleton calibrated from a full 41-marker take: each studio marker is the
// truth of exactly one model marker; the model markers of one bone are all of one studio bone
// and carry its name; each bone's parent is that studio bone's parent, skipping studio bones
// the calibration cannot tell apart from their parent (a shoulder bone that carries one marker
// and barely turns against the chest).
void ExpectMatchesTruth(const TakeCalibration& c) {
  const model::Skeleton& s = c.calibration.skeleton;
  const std::vector<int>& bone_of = c.calibration.bone_of_marker;
  SCOPED_TRACE("calibrated:\n" + Describe(c));
  std::map<int, int> model_markers_of_truth;
  for (size_t t = 0; t < bone_of.size(); ++t)
    if (bone_of[t] >= 0) ++model_markers_of_truth[c.truth_of_track[t]];
  EXPECT_EQ(s.marker_count(), c.truth.marker_count());
  for (int m = 0; m < c.truth.marker_count(); ++m)
    EXPECT_EQ(model_markers_of_truth[m], 1) << TruthMarkerName(c, m) << ": model markers";
  EXPECT_EQ(model_markers_of_truth.count(-1), 0u) << "ghost tracks on a bone";
  // Studio bone of each calibrated bone, by its markers.
  std::vector<std::set<int>> truth_bones(s.bone_count());
  for (size_t t = 0; t < bone_of.size(); ++t)
    if (bone_of[t] >= 0 && c.truth_of_track[t] >= 0)
      truth_bones[bone_of[t]].insert(c.truth.marker(c.truth_of_track[t]).bone);
  for (int b = 0; b < s.bone_count(); ++b) {
    ASSERT_EQ(truth_bones[b].size(), 1u) << s.bone(b).name << " holds markers of several bones";
    const int truth_bone = *truth_bones[b].begin();
    EXPECT_EQ(s.bone(b).name, c.truth.bone(truth_bone).name);
    if (s.bone(b).parent < 0) continue;
    // The truth ancestor that is a calibrated bone.
    int up = c.truth.bone(truth_bone).parent;
    while (up >= 0 && s.FindBone(c.truth.bone(up).name) < 0) up = c.truth.bone(up).parent;
    ASSERT_GE(up, 0) << s.bone(b).name << " has no studio ancestor among the calibrated bones";
    EXPECT_EQ(s.bone(s.bone(b).parent).name, c.truth.bone(up).name)
        << "parent of " << s.bone(b).name;
  }
}

// The one-actor take. Each of the calibrator's piece rules is needed here: LFIN comes out of the
// labelling in two pieces (600 frames of the wrist turning, the rest still, 6 frames shared);
// merged across bones they are one hand marker, where before the still piece stayed on the
// forearm and the turning one made a one-marker LeftHand, 42 model markers for 41 (the tracker
// put the demo's labelled ghosts on the spare one). RFIN's wrist-turning samples are a
// 177-frame piece the labelling's 10 % coverage dropped (RFIN then clustered with the forearm:
// no RightHand); kept, it merges. Kept too is a 193-frame track of LWRA and LWRB samples joined
// into one that merges with nothing: dropped after the merges, or the skeleton is refused (a
// two-marker bone that joins nowhere).
TEST(CalibratorDemoTake, OneActorSkeletonHasOneModelMarkerPerWornMarker) {
  Result<sim::Scenario> gym = sim::MakeScenario(DemoGym(1));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<TakeCalibration> c = CalibrateDemoTake(gym.value(), 0, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  std::cout << "actor 1 of 1:\n" << Describe(c.value());
  ExpectMatchesTruth(c.value());
}

// The two-actor take (the demo's `--actors 2`). Before: actor 1 had RWRA in three pieces on three
// clusters (one on its left upper arm, from frames where both arms held still) and LTHI's samples
// of the hip exercise dropped by the labelling, so LTHI clustered with the pelvis and the shank
// joined nowhere (44 model markers, a foot on the hips); actor 2 lost the wrist exercise of both
// finger markers the same way (forearm and hand one bone). With the short pieces kept and merged
// both skeletons match the studio's. Then actor 1 lost its left leg for 0.9 s (frames 1272-1383)
// just before the hip exercise: LTHI came back as a 207-frame piece holding the only hip flexion of
// the take, which the labelling left apart (its one rigid partner, LKNE, agreed, and 21 of 39
// ranges to the rest of the body disagreed, as they must in a pose taken once). LTHI's track
// without that piece clusters with the pelvis or with the knee as the other tracks of the take
// happen to tip the clustering; on the pelvis the piece passes nowhere near its place and was
// dropped, no LeftUpperLeg, and the left leg below joined nowhere (refused, 2 of 14 bones). A range
// that the rigid partner left too, on the same side, is now no contradiction: LTHI is one track.
class CalibratorDemoTakeTwoActors : public ::testing::TestWithParam<int> {};

TEST_P(CalibratorDemoTakeTwoActors, SkeletonMatchesTheStudioActor) {
  Result<sim::Scenario> gym = sim::MakeScenario(DemoGym(2));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<TakeCalibration> c = CalibrateDemoTake(gym.value(), GetParam(), {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  std::cout << "actor " << GetParam() + 1 << " of 2:\n" << Describe(c.value());
  ExpectMatchesTruth(c.value());
}

INSTANTIATE_TEST_SUITE_P(Actors, CalibratorDemoTakeTwoActors, ::testing::Values(0, 1));

// Which cluster LTHI's main track falls in is decided by the rest of the take (above), and the
// row order of the tracks is one such tip. Actor 1's skeleton matches the studio's in every
// order of its labelled tracks.
class CalibratorDemoTakeTrackOrders : public ::testing::TestWithParam<int> {};

TEST_P(CalibratorDemoTakeTrackOrders, ActorOneOfTwoMatchesTheStudioActor) {
  Result<sim::Scenario> gym = sim::MakeScenario(DemoGym(2));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<TakeCalibration> c = CalibrateDemoTake(gym.value(), 0, {}, GetParam());
  ASSERT_TRUE(c.ok()) << c.status().message();
  std::cout << "track order " << GetParam() << ": joint cost "
            << c->calibration.summary.joint_cost_m * 1000 << " mm\n";
  ExpectMatchesTruth(c.value());
}

INSTANTIATE_TEST_SUITE_P(Orders, CalibratorDemoTakeTrackOrders, ::testing::Range(1, 7));

// CMU 85_12 labelled once, then calibrated from its tracks in several row orders: the
// clustering (order-free seeding and refinement), the piece merges and the joints do not hang on
// the order, so each order gives the same bones, each track on the same named bone, and the same
// joint cost (to rounding).
TEST(CalibratorTrackOrder, Cmu8512GivesTheSameSkeletonForEveryOrderOfTheTracks) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject85_gapfilled/85_12.c3d");
  Result<PointCloudSequence> clouds = ReadPointClouds(path);
  ASSERT_TRUE(clouds.ok()) << clouds.status().message();
  const SkeletonCalibrationOptions options;
  Result<LabelledSequence> labelled = LabelMarkers(clouds.value(), options.labelling, nullptr);
  ASSERT_TRUE(labelled.ok()) << labelled.status().message();
  // A track is named by its first sample (frame and position): no two tracks share one.
  auto bone_of_track = [](const SkeletonCalibration& c) {
    std::map<std::tuple<int, double, double, double>, std::string> out;
    for (int t = 0; t < c.labelled.marker_count(); ++t) {
      int f = 0;
      while (f < c.labelled.frame_count && !c.labelled.present(t, f)) ++f;
      if (f == c.labelled.frame_count) continue;
      const Eigen::Vector3d& p = c.labelled.positions[t][f];
      const int bone = c.bone_of_marker[t];
      out[{f, p.x(), p.y(), p.z()}] = bone >= 0 ? c.skeleton.bone(bone).name : "";
    }
    return out;
  };
  std::map<std::tuple<int, double, double, double>, std::string> first_bones;
  std::vector<std::string> first_tree;
  double first_cost = 0;
  for (uint64_t order : {0, 1, 2, 3, 4}) {
    LabelledSequence tracks = labelled.value();
    if (order > 0) {
      std::mt19937_64 rng(order);
      std::shuffle(tracks.positions.begin(), tracks.positions.end(), rng);
    }
    Result<SkeletonCalibration> c = CalibrateTrajectories(std::move(tracks), "85_12", options);
    ASSERT_TRUE(c.ok()) << "order " << order << ": " << c.status().message();
    std::cout << "order " << order << ": " << c->skeleton.bone_count() << " bones, "
              << c->skeleton.marker_count() << " markers, joint cost "
              << c->summary.joint_cost_m * 1000 << " mm\n";
    std::vector<std::string> tree;
    for (const auto& b : c->skeleton.bones())
      tree.push_back(b.name + "<-" + (b.parent >= 0 ? c->skeleton.bone(b.parent).name : ""));
    std::sort(tree.begin(), tree.end());
    const auto bones = bone_of_track(c.value());
    if (order == 0) {
      first_tree = tree;
      first_bones = bones;
      first_cost = c->summary.joint_cost_m;
      continue;
    }
    EXPECT_EQ(tree, first_tree) << "order " << order;
    EXPECT_EQ(bones, first_bones) << "order " << order;
    EXPECT_NEAR(c->summary.joint_cost_m, first_cost, 1e-6) << "order " << order;
  }
}

// The clustering of a distance-std matrix whose bones are not clean (36 markers on 9 bones,
// each pair's std drawn around its bone's level, a tenth of the markers loosely attached): every
// row order gives the same partition of the markers.
TEST(CalibratorTrackOrder, ClusteringIsTheSameForEveryRowOrder) {
  constexpr int kMarkers = 36;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<int> bone(kMarkers);
  for (int m = 0; m < kMarkers; ++m) bone[m] = m % 9;
  DistanceVariation v;
  v.mean = Eigen::MatrixXd::Constant(kMarkers, kMarkers, 0.2);
  v.stddev = Eigen::MatrixXd::Zero(kMarkers, kMarkers);
  v.count = Eigen::MatrixXi::Constant(kMarkers, kMarkers, 1000);
  for (int a = 0; a < kMarkers; ++a)
    for (int b = a + 1; b < kMarkers; ++b) {
      const bool loose = a % 10 == 3 || b % 10 == 3;
      const double level = bone[a] == bone[b] ? (loose ? 0.008 : 0.002) : 0.005 + 0.03 * u(rng);
      v.stddev(a, b) = v.stddev(b, a) = level * (0.7 + 0.6 * u(rng));
    }
  // Co-membership of the markers, in the original numbering.
  auto together = [&](const std::vector<int>& perm) {
    DistanceVariation p = v;
    for (int a = 0; a < kMarkers; ++a)
      for (int b = 0; b < kMarkers; ++b) {
        p.mean(a, b) = v.mean(perm[a], perm[b]);
        p.stddev(a, b) = v.stddev(perm[a], perm[b]);
        p.count(a, b) = v.count(perm[a], perm[b]);
      }
    Result<MarkerClusters> c = ClusterMarkers(p, {}, nullptr);
    EXPECT_TRUE(c.ok());
    std::set<std::pair<int, int>> out;
    if (!c.ok()) return out;
    for (int a = 0; a < kMarkers; ++a)
      for (int b = 0; b < kMarkers; ++b)
        if (c->bone_of_marker[a] == c->bone_of_marker[b])
          out.insert({std::min(perm[a], perm[b]), std::max(perm[a], perm[b])});
    return out;
  };
  std::vector<int> perm(kMarkers);
  std::iota(perm.begin(), perm.end(), 0);
  const auto first = together(perm);
  for (int order = 1; order <= 8; ++order) {
    std::shuffle(perm.begin(), perm.end(), rng);
    EXPECT_EQ(together(perm), first) << "order " << order;
  }
}

// The piece rules on exact data: a rigid bone of four markers turning and moving; marker 3's
// track is absent in frames 500-699, where a piece (sharing three frames with it, where the
// labelling gave it a stray point) holds marker 3; it is absent again in 800-999, where a
// point of another body part sweeps past marker 3's place, within the radius in about a tenth
// of its frames only. The piece merges into marker 3 (keeping marker 3's own samples where both
// hold one), the passer-by stays a track of its own.
TEST(CalibratorTrackPieces, PieceMergesIntoItsMarkerAndAPasserByDoesNot) {
  constexpr int kFrames = 1200;
  const std::vector<Eigen::Vector3d> local = {
      {0.1, 0, 0}, {0, 0.12, 0}, {0, 0, 0.09}, {0.07, 0.07, 0.03}};
  auto pose = [](int f) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() =
        (Eigen::AngleAxisd(0.5 * std::sin(2 * M_PI * f / 400.0), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(0.3 * std::sin(2 * M_PI * f / 290.0), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    t.translation() = Eigen::Vector3d(0.001 * f, 0, 1);
    return t;
  };
  LabelledSequence seq;
  seq.frame_count = kFrames;
  seq.positions.assign(6, std::vector<Eigen::Vector3d>(kFrames, MissingPoint()));
  for (int f = 0; f < kFrames; ++f) {
    for (int m = 0; m < 4; ++m) seq.positions[m][f] = pose(f) * local[m];
    const Eigen::Vector3d marker3 = seq.positions[3][f];
    if (f >= 497 && f < 700) seq.positions[4][f] = marker3;  // the piece
    if (f >= 497 && f < 500) seq.positions[4][f] = marker3 + Eigen::Vector3d(0, 0, 0.05);
    if (f >= 800 && f < 1000)  // the passer-by, 10 cm off but near marker 3 at both ends
      seq.positions[5][f] =
          marker3 + Eigen::Vector3d(0.1 * std::abs(std::sin(M_PI * (f - 800) / 200.0)), 0, 0);
    if ((f >= 500 && f < 700) || (f >= 800 && f < 1000)) seq.positions[3][f] = MissingPoint();
  }
  const std::vector<Eigen::Vector3d> truth3 = [&] {
    std::vector<Eigen::Vector3d> t;
    for (int f = 0; f < kFrames; ++f) t.push_back(pose(f) * local[3]);
    return t;
  }();
  std::vector<std::vector<int>> clusters = {{0, 1, 2, 3}, {4}, {5}};
  EXPECT_EQ(MergeTrackPiecesAcrossBones({}, &seq, &clusters), 1);
  ASSERT_EQ(seq.marker_count(), 5);
  EXPECT_EQ(clusters, (std::vector<std::vector<int>>{{0, 1, 2, 3}, {4}}));
  for (int f = 0; f < 800; ++f) {
    ASSERT_TRUE(seq.present(3, f)) << f;
    EXPECT_LT((seq.positions[3][f] - truth3[f]).norm(), 1e-12) << f;
  }
  for (int f = 800; f < 1000; ++f) EXPECT_FALSE(seq.present(3, f)) << f;
}

// The demo take's LTHI on exact data: a pelvis of three markers (0-2) and a thigh of three
// (3-5) plus marker 6 on the thigh, the body turning and moving. The hip holds still except in
// frames 500-699, where it flexes to 0.9 rad and back; marker 6's track is absent there, and a
// piece (sharing four frames with it, two with a stray point) holds marker 6 with the flexion.
// Marker 6's track is then rigid with both bones, and the clustering put it on the pelvis: its
// piece passes its place in the pelvis frame in a few frames only, and sits at its place on the
// thigh in every frame. The piece merges into marker 6 (which stays on the cluster it was on, to
// be clustered afresh), keeping marker 6's own samples where both hold one.
TEST(CalibratorTrackPieces, PieceMergesOnTheBoneItsTrackIsRigidWithNotOnlyItsCluster) {
  constexpr int kFrames = 1200;
  const std::vector<Eigen::Vector3d> pelvis = {{0.12, 0, 0.05}, {-0.12, 0, 0.05}, {0, 0.1, 0.08}};
  const std::vector<Eigen::Vector3d> thigh = {
      {0.05, 0, -0.15}, {-0.04, 0.03, -0.25}, {0, 0.05, -0.38}, {0.06, 0.04, -0.3}};
  auto body = [](int f) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() =
        (Eigen::AngleAxisd(0.6 * std::sin(2 * M_PI * f / 410.0), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(0.25 * std::sin(2 * M_PI * f / 270.0), Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
    t.translation() = Eigen::Vector3d(0.001 * f, 0.0005 * f, 1);
    return t;
  };
  auto hip = [](int f) {
    const double flexion = f >= 500 && f < 700 ? 0.9 * std::sin(M_PI * (f - 500) / 200.0) : 0;
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(0.1, 0, 0);
    t.linear() = Eigen::AngleAxisd(flexion, Eigen::Vector3d::UnitX()).toRotationMatrix();
    return t;
  };
  LabelledSequence seq;
  seq.frame_count = kFrames;
  seq.positions.assign(8, std::vector<Eigen::Vector3d>(kFrames, MissingPoint()));
  std::vector<Eigen::Vector3d> truth6;
  for (int f = 0; f < kFrames; ++f) {
    for (int m = 0; m < 3; ++m) seq.positions[m][f] = body(f) * pelvis[m];
    for (int m = 0; m < 4; ++m) seq.positions[3 + m][f] = body(f) * hip(f) * thigh[m];
    truth6.push_back(seq.positions[6][f]);
    if (f >= 498 && f < 702) seq.positions[7][f] = truth6[f];  // the piece
    if (f == 498 || f == 701) seq.positions[7][f] += Eigen::Vector3d(0, 0.04, 0);
    if (f >= 500 && f < 700) seq.positions[6][f] = MissingPoint();
  }
  std::vector<std::vector<int>> clusters = {{0, 1, 2, 6}, {3, 4, 5}, {7}};
  EXPECT_EQ(MergeTrackPiecesAcrossBones({}, &seq, &clusters), 1);
  ASSERT_EQ(seq.marker_count(), 7);
  EXPECT_EQ(clusters, (std::vector<std::vector<int>>{{0, 1, 2, 6}, {3, 4, 5}}));
  for (int f = 0; f < kFrames; ++f) {
    ASSERT_TRUE(seq.present(6, f)) << f;
    EXPECT_LT((seq.positions[6][f] - truth6[f]).norm(), 1e-12) << f;
  }
}

}  // namespace
}  // namespace mocap::calibrator
