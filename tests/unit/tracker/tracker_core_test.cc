// The tracker's parts against exact truth built from model::ForwardKinematics on a hand-built
// skeleton: the clique solver against libcliquer, rigid alignment, the distance tables, the
// posture fit, SDLS inverse kinematics, and whole-frame tracking of two actors with noise, ghosts,
// occlusion and points shuffled in every frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <random>

#include "services/model/kinematics.h"
#include "services/model/marker_distance_tables.h"
#include "skeleton_tracker/cliquer_max_clique.h"
#include "skeleton_tracker/max_clique.h"
#include "skeleton_tracker/posture_fit.h"
#include "skeleton_tracker/rigid_alignment.h"
#include "skeleton_tracker/sdls_ik.h"
#include "skeleton_tracker/skeleton_tracker.h"
#include "tests/unit/tracker/test_skeleton.h"
#include "tests/util/allocation_counter.h"


namespace mocap::tracker {
namespace {

using testing::MakeTestSkeleton;
using testing::TestMarkers;
using testing::TestPose;

bool IsClique(const CliqueGraph& g, std::span<const int> c) {
  for (size_t a = 0; a < c.size(); ++a)
    for (size_t b = a + 1; b < c.size(); ++b)
      if (!g.Adjacent(c[a], c[b])) return false;
  return true;
}

TEST(TrackerMaxClique, MatchesCliquerOnRandomGraphs) {
  std::mt19937_64 rng(5);
  MaxCliqueSolver ours;
  CliquerMaxClique cliquer;
  CliqueGraph g;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 5 + static_cast<int>(rng() % 120);
    const double density = 0.2 + 0.6 * (rng() % 1000) / 1000.0;
    g.Reset(n);
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b)
        if ((rng() % 1000) / 1000.0 < density) g.AddEdge(a, b);
    VertexSet allowed = g.AllVertices();
    if (trial % 3 == 0)
      for (int v = 0; v < n; v += 4) allowed.Remove(v);
    const int size = ours.Solve(g, allowed, 0);
    const int reference = cliquer.Solve(g, allowed);
    ASSERT_EQ(size, reference) << "trial " << trial << " n " << n;
    ASSERT_TRUE(IsClique(g, ours.clique()));
    for (int v : ours.clique()) ASSERT_TRUE(allowed.Contains(v));
  }
}

TEST(TrackerMaxClique, SizeLimitStopsEarlyWithAValidClique) {
  CliqueGraph g;
  g.Reset(10);
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b) g.AddEdge(a, b);
  MaxCliqueSolver solver;
  EXPECT_EQ(solver.Solve(g, g.AllVertices(), 0), 6);
  EXPECT_EQ(solver.Solve(g, g.AllVertices(), 4), 4);
  EXPECT_TRUE(IsClique(g, solver.clique()));
}

TEST(TrackerRigidAlignment, RecoversAKnownTransform) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n(0, 0.1);
  Eigen::Vector3d model[5], observed[5];
  const Eigen::Isometry3d truth = Eigen::Translation3d(0.4, -1.2, 0.9) *
                                  Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, 2, -1).normalized());
  for (int i = 0; i < 5; ++i) {
    model[i] = Eigen::Vector3d(n(rng), n(rng), n(rng));
    observed[i] = truth * model[i];
  }
  const RigidAlignment a = AlignRigid(model, observed, 5);
  EXPECT_TRUE(a.full_pose);
  EXPECT_LT(a.rms_m, 1e-9);
  EXPECT_TRUE(a.transform.isApprox(truth, 1e-9));
  // Two points: no full pose.
  EXPECT_FALSE(AlignRigid(model, observed, 2).full_pose);
}

// With the tracker's tolerance (TrackerOptions::range_tolerance_m) the tables never refuse a true
// pose: the pairs are exact to the sampling, the multi-marker bins to a few millimetres.
TEST(TrackerDistanceTables, RangesHoldEveryPoseWithinTheLimits) {
  const model::Skeleton s = MakeTestSkeleton();
  Result<model::MarkerDistanceTables> tables = model::MarkerDistanceTables::Build(s, {});
  ASSERT_TRUE(tables.ok()) << tables.status().message();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> params(s.parameter_count(), 0.0);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    for (const model::BoneDef& bone : s.bones())
      for (size_t k = 0; k < bone.limits.size(); ++k)
        params[bone.first_parameter + (bone.joint == v1::JOINT_TYPE_FREE ? 3 : 0) + k] =
            bone.limits[k].min_rad + u(rng) * (bone.limits[k].max_rad - bone.limits[k].min_rad);
    const auto markers = TestMarkers(s, params);
    for (int b = 1; b < s.bone_count(); ++b) {
      const model::JointDistanceTable& j = tables->joint(b);
      for (int x = 0; x < j.parent_size(); ++x)
        for (int y = 0; y < j.child_size(); ++y) {
          const float d = static_cast<float>(
              (markers[j.parent_markers[x]] - markers[j.child_markers[y]]).norm());
          ASSERT_TRUE(j.PairInRange(x, y, d, 0.002f)) << s.bone(b).name << " pair " << x << "," << y;
          for (int z = 0; z < j.child_size(); ++z) {
            if (z == y) continue;
            const int t = j.TripleIndex(x, j.parent_size() + y, j.parent_size() + z);
            ASSERT_GE(t, 0);
            const float dz = static_cast<float>(
                (markers[j.parent_markers[x]] - markers[j.child_markers[z]]).norm());
            ASSERT_TRUE(j.TripleConsistent(t, d, dz, 0.015f)) << s.bone(b).name;
            ++checked;
          }
        }
    }
  }
  EXPECT_GT(checked, 1000);
  // The correlation score peaks at a model distance.
  const model::BoneDistanceTable& hips = tables->bone(0);
  EXPECT_NEAR(hips.Score(static_cast<float>(hips.Distance(0, 1))), 1.0f, 0.02f);
  EXPECT_LT(hips.Score(static_cast<float>(hips.Distance(0, 1)) + 0.05f), 0.5f);
}

TEST(TrackerDistanceTables, TighterThanTheTriangleInequalityForAHinge) {
  // A knee bends 0..2.4 rad: the table must exclude the fully hyperextended distances.
  const model::Skeleton s = MakeTestSkeleton();
  Result<model::MarkerDistanceTables> tables = model::MarkerDistanceTables::Build(s, {});
  ASSERT_TRUE(tables.ok());
  const int knee = s.FindBone("LeftLowerLeg");
  const model::JointDistanceTable& j = tables->joint(knee);
  const Eigen::Vector3d a = s.marker(j.parent_markers[0]).offset - s.bone(knee).rest_offset;
  const Eigen::Vector3d b = s.marker(j.child_markers[0]).offset;
  EXPECT_LT(j.d_max[0] - j.d_min[0], static_cast<float>(2 * std::min(a.norm(), b.norm())) - 0.001f);
}

TEST(TrackerPostureFit, RecoversThePoseFromExactMarkers) {
  Result<ActorModel> model = ActorModel::Build(MakeTestSkeleton(), {});
  ASSERT_TRUE(model.ok());
  const model::Skeleton& s = model->skeleton;
  const std::vector<double> truth = TestPose(s, 0.37);
  const auto markers = TestMarkers(s, truth);
  std::vector<double> start = TestPose(s, 0.30);  // 70 ms earlier: a poor prediction
  std::vector<double> weight(s.parameter_count(), 1e-8);
  std::vector<uint8_t> has(s.marker_count(), 1);
  PostureFitter fitter;
  fitter.Prepare(model.value());
  std::vector<double> params = start;
  const PostureFitter::Summary summary = fitter.Fit(model.value(), start, weight, markers, has, 20, params);
  EXPECT_LT(summary.rms_m, 1e-5);
  const auto fitted = TestMarkers(s, params);
  for (int m = 0; m < s.marker_count(); ++m) EXPECT_LT((fitted[m] - markers[m]).norm(), 1e-4);
}

TEST(TrackerSdls, ReachesASeenHandThroughAnOccludedArm) {
  Result<ActorModel> model = ActorModel::Build(MakeTestSkeleton(), {});
  ASSERT_TRUE(model.ok());
  const model::Skeleton& s = model->skeleton;
  const std::vector<double> truth = TestPose(s, 0.5);
  const auto markers = TestMarkers(s, truth);
  std::vector<double> params = truth;
  const int upper = s.FindBone("LeftUpperArm"), lower = s.FindBone("LeftLowerArm"),
            hand = s.FindBone("LeftHand");
  // The arm's joints forgotten (rest pose), the hand seen.
  for (int b : {upper, lower, hand})
    for (int k = 0; k < model::JointParameterCount(s.bone(b).joint); ++k)
      params[s.bone(b).first_parameter + k] = 0.2;
  const std::vector<int> chain = {upper, lower, hand};
  std::vector<Eigen::Vector3d> targets;
  for (int m : s.bone(hand).markers) targets.push_back(markers[m]);
  const IkSummary ik = SolveChainSdls(model.value(), chain, hand, s.bone(hand).markers, targets, 100, params);
  EXPECT_GT(ik.initial_rms_m, 0.05);
  EXPECT_LT(ik.final_rms_m, 0.005);
}

// Frames of two actors walking side by side: noise, ghosts near the bodies, occlusion (random
// markers and whole limbs), every frame shuffled.
struct SyntheticFrame {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> actor, marker;  // truth per point, -1 for a ghost
};

SyntheticFrame MakeFrame(const std::vector<model::Skeleton>& skeletons, double t, std::mt19937_64& rng,
                         double noise, double occlusion, double ghosts, bool drop_first = false) {
  SyntheticFrame f;
  std::normal_distribution<double> n(0, noise);
  std::uniform_real_distribution<double> u(0, 1);
  for (size_t a = 0; a < skeletons.size(); ++a) {
    const auto params = TestPose(skeletons[a], t + 0.3 * a, Eigen::Vector3d(0, 1.2 * a, 1.0));
    const auto markers = TestMarkers(skeletons[a], params);
    // A whole limb (left arm) hidden for 0.5 s of every 2 s.
    const bool limb_hidden = std::fmod(t + a, 2.0) < 0.5;
    for (int m = 0; m < skeletons[a].marker_count(); ++m) {
      if (drop_first && a == 0) continue;
      const std::string& bone = skeletons[a].bone(skeletons[a].marker(m).bone).name;
      if (limb_hidden && (bone == "LeftLowerArm" || bone == "LeftUpperArm")) continue;
      if (u(rng) < occlusion) continue;
      f.points.push_back(markers[m] + Eigen::Vector3d(n(rng), n(rng), n(rng)));
      f.actor.push_back(static_cast<int>(a));
      f.marker.push_back(m);
      if (u(rng) < ghosts) {
        // A ghost 3-15 cm from this marker.
        Eigen::Vector3d dir(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
        f.points.push_back(markers[m] + dir.normalized() * (0.03 + 0.12 * u(rng)));
        f.actor.push_back(-1);
        f.marker.push_back(-1);
      }
    }
  }
  std::vector<int> order(f.points.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  SyntheticFrame s;
  for (int i : order) {
    s.points.push_back(f.points[i]);
    s.actor.push_back(f.actor[i]);
    s.marker.push_back(f.marker[i]);
  }
  return s;
}

struct Score {
  int64_t present = 0, correct = 0, ghosts = 0, ghosts_unlabelled = 0, wrong = 0;
};

void Accumulate(const SyntheticFrame& f, const TrackedFrame& out, Score* s) {
  for (size_t i = 0; i < f.points.size(); ++i) {
    if (f.actor[i] < 0) {
      ++s->ghosts;
      s->ghosts_unlabelled += out.point_actor[i] < 0;
      continue;
    }
    ++s->present;
    const bool right = out.point_actor[i] == f.actor[i] && out.point_marker[i] == f.marker[i];
    s->correct += right;
    s->wrong += !right && out.point_actor[i] >= 0;
  }
}

// Met: 99.988 % of present markers labelled right, none wrong, 99.875 % of ghosts unlabelled,
// joint error 0.55 mm (2026-12-15; before, 99.78 % and 3.0 mm: 103 of the 105 misses were the
// first actor's left hand in frames 0-59, whose arm is hidden from the first frame, and which is
// now placed by inverse kinematics of the hidden arm once its pair stays, see
// HandAloneBelowAnArmHiddenFromTheStart).
TEST(TrackerTracking, LabelsTwoActorsThroughNoiseGhostsAndOcclusion) {
  const std::vector<model::Skeleton> skeletons = {MakeTestSkeleton("tall", 1.0, 3),
                                                  MakeTestSkeleton("short", 0.9, 4)};
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons);
  ASSERT_TRUE(tracker.ok()) << tracker.status().message();
  std::mt19937_64 rng(11);
  TrackedFrame out;
  Score score;
  double joint_error = 0;
  int joint_samples = 0;
  for (int frame = 0; frame < 600; ++frame) {
    const double t = frame / 120.0;
    const SyntheticFrame f = MakeFrame(skeletons, t, rng, 0.0005, 0.1, 0.1);
    ASSERT_TRUE(tracker.value()->Track(f.points, &out).ok());
    Accumulate(f, out, &score);
    if (std::getenv("TRACKER_DEBUG"))
      for (size_t i = 0; i < f.points.size(); ++i) {
        if (f.actor[i] < 0 && out.point_actor[i] < 0) continue;
        if (f.actor[i] >= 0 && out.point_actor[i] == f.actor[i] && out.point_marker[i] == f.marker[i])
          continue;
        const int a = f.actor[i] >= 0 ? f.actor[i] : out.point_actor[i];
        const int m = f.actor[i] >= 0 ? f.marker[i] : out.point_marker[i];
        std::printf("frame %d truth %d/%d got %d/%d bone %s tracking %d labelled %d rms %.4f\n", frame,
                    f.actor[i], f.marker[i], out.point_actor[i], out.point_marker[i],
                    skeletons[a].bone(skeletons[a].marker(m).bone).name.c_str(),
                    int(out.actors[a].tracking), out.actors[a].labelled, out.actors[a].alignment_rms_m);
      }
    for (size_t a = 0; a < skeletons.size(); ++a) {
      ASSERT_TRUE(out.actors[a].tracking) << "frame " << frame << " actor " << a;
      std::vector<Eigen::Isometry3d> truth;
      model::ForwardKinematics(skeletons[a], TestPose(skeletons[a], t + 0.3 * a, {0, 1.2 * a, 1.0}),
                               &truth);
      for (int b = 0; b < skeletons[a].bone_count(); ++b) {
        joint_error += (truth[b].translation() - out.actors[a].world_from_bone[b].translation()).norm();
        ++joint_samples;
      }
    }
  }
  const double correct = double(score.correct) / score.present;
  std::printf("two actors: %lld present, labelled right %.5f (%lld wrong), ghosts unlabelled %.5f, "
              "joint error %.2f mm\n",
              (long long)score.present, correct, (long long)score.wrong,
              double(score.ghosts_unlabelled) / score.ghosts, 1000 * joint_error / joint_samples);
  EXPECT_GE(correct, 0.999) << score.wrong << " wrong of " << score.present;
  EXPECT_GE(double(score.ghosts_unlabelled) / score.ghosts, 0.99);
  EXPECT_LE(joint_error / joint_samples, 0.005);
}

// A hand whose arm is hidden from the first frame has no pose to come from: its pair is found by
// the hand's distance table within the arm's reach of the shoulder and placed by inverse
// kinematics of the hidden arm, which reaches almost any pair. The hand (hidden as well for the
// first quarter second, then seen) is taken once its pair stays
// (TrackerOptions::hidden_chain_confirm_frames); a pair of ghosts exactly a hand's marker
// distance apart, within reach but new in every frame, never is. Without the confirmation (one
// frame) the ghost pairs are taken while the hand is hidden, so the test can tell. Counted are
// ghosts taken for the hand; measured besides (2026-12-15): one ghost in these 60 frames went to
// a marker of the hidden forearm in the label pass, 2 cm from where the inverse kinematics put
// it (an elbow placed by a hand alone is a guess; that pass takes it as it would a prediction).
int HandAloneBelowAHiddenArm(int confirm_frames, int* hand_right, int* hand_present) {
  const std::vector<model::Skeleton> skeletons = {MakeTestSkeleton("tall", 1.0, 3)};
  const model::Skeleton& s = skeletons[0];
  TrackerOptions options;
  options.hidden_chain_confirm_frames = confirm_frames;
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons, options);
  EXPECT_TRUE(tracker.ok());
  if (!tracker.ok()) return -1;
  const int hand = s.FindBone("LeftHand"), upper = s.FindBone("LeftUpperArm"),
            lower = s.FindBone("LeftLowerArm");
  const double pair = (s.marker(s.bone(hand).markers[0]).offset - s.marker(s.bone(hand).markers[1]).offset).norm();
  std::mt19937_64 rng(21);
  std::normal_distribution<double> n(0, 0.0005);
  std::uniform_real_distribution<double> u(-1, 1);
  TrackedFrame out;
  int ghosts_labelled = 0;
  *hand_right = *hand_present = 0;
  for (int frame = 0; frame < 60; ++frame) {
    const std::vector<double> params = TestPose(s, frame / 120.0);
    const auto markers = TestMarkers(s, params);
    std::vector<Eigen::Vector3d> points;
    std::vector<int> truth;
    for (int m = 0; m < s.marker_count(); ++m) {
      const int b = s.marker(m).bone;
      if (b == upper || b == lower || (b == hand && frame < 30)) continue;
      points.push_back(markers[m] + Eigen::Vector3d(n(rng), n(rng), n(rng)));
      truth.push_back(m);
    }
    // The ghost pair: 10-30 cm from the hand, within the arm's reach.
    std::vector<Eigen::Isometry3d> bones;
    model::ForwardKinematics(s, params, &bones);
    Eigen::Vector3d dir(u(rng), u(rng), u(rng));
    const Eigen::Vector3d g = bones[hand].translation() + dir.normalized() * (0.1 + 0.1 * (1 + u(rng)));
    Eigen::Vector3d e(u(rng), u(rng), u(rng));
    points.push_back(g);
    points.push_back(g + e.normalized() * pair);
    truth.push_back(-1);
    truth.push_back(-1);
    EXPECT_TRUE(tracker.value()->Track(points, &out).ok());
    for (size_t i = 0; i < points.size(); ++i) {
      if (truth[i] < 0) {
        ghosts_labelled += out.point_actor[i] >= 0 && s.marker(out.point_marker[i]).bone == hand;
      } else if (s.marker(truth[i]).bone == hand) {
        ++*hand_present;
        *hand_right += out.point_actor[i] == 0 && out.point_marker[i] == truth[i];
      }
    }
  }
  return ghosts_labelled;
}

TEST(TrackerTracking, HandAloneBelowAnArmHiddenFromTheStart) {
  int right = 0, present = 0;
  EXPECT_EQ(HandAloneBelowAHiddenArm(3, &right, &present), 0);
  EXPECT_GE(right, present - 2 * 3) << "the hand is labelled once its pair stayed three frames";
  int right_unconfirmed = 0;
  EXPECT_GT(HandAloneBelowAHiddenArm(1, &right_unconfirmed, &present), 0)
      << "taken in the first frame found, a ghost pair within reach passes as a hand";
}

// The hot path: once every buffer has met a frame as large, a frame allocates nothing, whether
// the actors are tracked, re-acquired bone by bone, or searched for in the whole volume.
TEST(TrackerTracking, TrackingAFrameAllocatesNothing) {
  const std::vector<model::Skeleton> skeletons = {MakeTestSkeleton("tall", 1.0, 3),
                                                  MakeTestSkeleton("short", 0.9, 4)};
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons);
  ASSERT_TRUE(tracker.ok());
  std::mt19937_64 rng(13);
  std::vector<SyntheticFrame> frames;
  for (int frame = 0; frame < 360; ++frame)
    frames.push_back(MakeFrame(skeletons, frame / 120.0, rng, 0.0005, 0.1, 0.1, frame % 120 < 3));
  TrackedFrame out;
  const int64_t start = mocap::testing::allocations.load();
  for (const SyntheticFrame& f : frames) ASSERT_TRUE(tracker.value()->Track(f.points, &out).ok());
  EXPECT_GT(mocap::testing::allocations.load() - start, 0) << "the counter counts: the first frames size buffers";
  tracker.value()->Reset();
  const int64_t before = mocap::testing::allocations.load();
  int tracked = 0;
  for (const SyntheticFrame& f : frames) {
    const Status s = tracker.value()->Track(f.points, &out);
    tracked += s.ok() && out.actors[1].tracking;
  }
  EXPECT_EQ(mocap::testing::allocations.load() - before, 0);
  EXPECT_GT(tracked, 350);
}

TEST(TrackerTracking, ReacquiresAnActorWithinTwoFramesAfterAFullDropout) {
  const std::vector<model::Skeleton> skeletons = {MakeTestSkeleton("tall", 1.0, 3),
                                                  MakeTestSkeleton("short", 0.9, 4)};
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons);
  ASSERT_TRUE(tracker.ok());
  std::mt19937_64 rng(12);
  TrackedFrame out;
  for (int frame = 0; frame < 200; ++frame) {
    const double t = frame / 120.0;
    const bool dropped = frame >= 60 && frame < 120;  // half a second without actor 0
    const SyntheticFrame f = MakeFrame(skeletons, t, rng, 0.0005, 0.05, 0.05, dropped);
    ASSERT_TRUE(tracker.value()->Track(f.points, &out).ok());
    EXPECT_TRUE(out.actors[1].tracking) << frame;
    if (dropped) {
      EXPECT_FALSE(out.actors[0].tracking) << frame;
      EXPECT_EQ(out.actors[0].labelled, 0) << frame;
    }
    if (frame >= 121) {
      EXPECT_TRUE(out.actors[0].tracking) << "not re-acquired at frame " << frame;
      Score s;
      Accumulate(f, out, &s);
      EXPECT_GE(double(s.correct) / s.present, 0.97) << frame;
    }
  }
}

TEST(TrackerBadInput, EmptyHugeNanAndMismatchedFramesNeverCrash) {
  const std::vector<model::Skeleton> skeletons = {MakeTestSkeleton("a", 1.0, 3)};
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons);
  ASSERT_TRUE(tracker.ok());
  TrackedFrame out;
  // Empty.
  ASSERT_TRUE(tracker.value()->Track({}, &out).ok());
  EXPECT_FALSE(out.actors[0].tracking);
  // 1000 random points in the volume: nobody there.
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-2, 2);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 1000; ++i) cloud.emplace_back(u(rng), u(rng), 1 + 0.5 * u(rng));
  ASSERT_TRUE(tracker.value()->Track(cloud, &out).ok());
  EXPECT_EQ(out.point_actor.size(), 1000u);
  EXPECT_LT(out.summary.total_us, 2e6);
  // NaNs among real markers: ignored, the rest labelled.
  auto markers = TestMarkers(skeletons[0], TestPose(skeletons[0], 0));
  markers[3] = Eigen::Vector3d(NAN, 0, 0);
  markers.push_back(Eigen::Vector3d(INFINITY, 1, 1));
  ASSERT_TRUE(tracker.value()->Track(markers, &out).ok());
  EXPECT_TRUE(out.actors[0].tracking);
  EXPECT_EQ(out.summary.rejected_points, 2);
  EXPECT_EQ(out.point_actor[3], -1);
  EXPECT_EQ(out.point_actor.back(), -1);
  // A skeleton that does not match the markers (a much larger body): a loss of track.
  tracker.value()->Reset();
  const model::Skeleton giant = MakeTestSkeleton("giant", 1.4, 9);
  for (int f = 0; f < 5; ++f) {
    ASSERT_TRUE(tracker.value()->Track(TestMarkers(giant, TestPose(giant, f / 120.0)), &out).ok());
    EXPECT_FALSE(out.actors[0].tracking);
  }
  // Too many points: a clear error, and the next frame works again.
  std::vector<Eigen::Vector3d> flood(5000, Eigen::Vector3d(0, 0, 1));
  const Status s = tracker.value()->Track(flood, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("5000"), std::string::npos);
  EXPECT_FALSE(out.actors[0].tracking);
  ASSERT_TRUE(tracker.value()->Track(TestMarkers(skeletons[0], TestPose(skeletons[0], 0)), &out).ok());
  EXPECT_TRUE(out.actors[0].tracking);
}

TEST(TrackerBadInput, RejectsBadSkeletonsAndOptions) {
  EXPECT_FALSE(SkeletonTracker::Create({}).ok());
  EXPECT_FALSE(SkeletonTracker::Create({MakeTestSkeleton("a"), MakeTestSkeleton("a")}).ok());
  TrackerOptions bad;
  bad.accumulated_score_t = 2;
  const auto r = SkeletonTracker::Create({MakeTestSkeleton("a")}, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("accumulated_score_t"), std::string::npos);
}

}  // namespace
}  // namespace mocap::tracker
