// Per-bone and per-marker tolerances from measured non-rigidity, against exact truth: the
// calibrator's spread measure on markers moved by a known amount about their bone, the tolerances
// the tracker takes from it, and the tracker following a marker re-placed on its bone (offset
// adaptation), bounded so that it cannot be dragged further than allowed.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <random>

#include "calibrator/marker_spread.h"
#include "services/model/kinematics.h"
#include "skeleton_tracker/actor_model.h"
#include "skeleton_tracker/skeleton_tracker.h"
#include "tests/unit/tracker/test_skeleton.h"
#include "tests/util/allocation_counter.h"


namespace mocap::tracker {
namespace {

using testing::MakeTestSkeleton;
using testing::TestMarkers;
using testing::TestPose;

// A labelled sequence of the test skeleton's motion, one track per model marker, with isotropic
// Gaussian noise of `jitter_m` per axis added to marker `jittered` only.
calibrator::LabelledSequence Motion(const model::Skeleton& s, int frames, int jittered,
                                    double jitter_m, std::vector<std::string>* names) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, jitter_m);
  calibrator::LabelledSequence seq;
  seq.frame_count = frames;
  seq.positions.assign(s.marker_count(), std::vector<Eigen::Vector3d>(frames));
  for (int k = 0; k < frames; ++k) {
    const std::vector<Eigen::Vector3d> world = TestMarkers(s, TestPose(s, k / 120.0));
    for (int m = 0; m < s.marker_count(); ++m) seq.positions[m][k] = world[m];
    seq.positions[jittered][k] += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  names->clear();
  for (int m = 0; m < s.marker_count(); ++m) names->push_back(s.marker(m).name);
  return seq;
}

TEST(TrackerMarkerSpread, MeasuresTheMarkerThatMovesOnItsBoneAndNoOther) {
  model::Skeleton s = MakeTestSkeleton();
  const int chest = s.FindBone("Chest");
  const int jittered = s.bone(chest).markers[1];
  const double jitter = 0.005;
  std::vector<std::string> names;
  const calibrator::LabelledSequence seq = Motion(s, 600, jittered, jitter, &names);
  const calibrator::MarkerSpreadSummary summary =
      calibrator::MeasureMarkerSpread(seq, names, {}, {}, &s);
  EXPECT_EQ(summary.least_rigid_bone, "Chest");
  // The jittered marker's distance from the fit: the 3-D noise (sqrt(3) x 5 mm) less what the
  // fit of four points absorbs of it.
  const double moved = std::sqrt(3.0) * jitter;
  EXPECT_GT(s.marker(jittered).spread_m, 0.5 * moved);
  EXPECT_LT(s.marker(jittered).spread_m, moved);
  EXPECT_GT(s.bone(chest).fit_rms_m, 0.25 * moved);
  EXPECT_LT(s.bone(chest).fit_rms_m, s.marker(jittered).spread_m);
  for (int b = 0; b < s.bone_count(); ++b) {
    if (b == chest) continue;
    // Bones with three markers or more are fitted exactly; the two-marker hands are not fitted
    // without joint centres and stay unknown.
    EXPECT_LT(s.bone(b).fit_rms_m, 1e-9) << s.bone(b).name;
    const int expected = s.bone(b).markers.size() < 3 ? 0 : 600;
    EXPECT_EQ(summary.frames_fitted[b], expected) << s.bone(b).name;
  }
  EXPECT_EQ(summary.bones_measured, 13);
}

TEST(TrackerMarkerSpread, TwoMarkerBonesAreFittedWithTheirJointCentres) {
  model::Skeleton s = MakeTestSkeleton();
  const int hand = s.FindBone("LeftHand");
  std::vector<std::string> names;
  const calibrator::LabelledSequence seq = Motion(s, 200, s.bone(hand).markers[0], 0.004, &names);
  // The wrist's trajectory: the hand's frame origin.
  calibrator::JointTrajectory wrist{"LeftHand", "LeftLowerArm", {}, 0};
  for (int k = 0; k < seq.frame_count; ++k) {
    const std::vector<double> params = TestPose(s, k / 120.0);
    std::vector<Eigen::Isometry3d> bones(s.bone_count());
    model::ForwardKinematics(s, params.data(), bones.data());
    wrist.world.push_back(bones[hand].translation());
  }
  const calibrator::MarkerSpreadSummary summary =
      calibrator::MeasureMarkerSpread(seq, names, {wrist}, {}, &s);
  EXPECT_EQ(summary.frames_fitted[hand], 200);
  EXPECT_EQ(summary.least_rigid_bone, "LeftHand");
  EXPECT_GT(s.marker(s.bone(hand).markers[0]).spread_m, 0.001);
}

TEST(TrackerMarkerSpread, ToleranceIsTheLargerOfTheDefaultAndTheMeasuredSpread) {
  model::Skeleton s = MakeTestSkeleton();
  const int chest = s.FindBone("Chest"), head = s.FindBone("Head");
  const int loose = s.bone(chest).markers[0], tight = s.bone(head).markers[0];
  s.set_bone_fit_rms(chest, 0.010);
  s.set_marker_spread(loose, 0.008);
  s.set_marker_spread(tight, 0.001);
  const TrackerOptions options;
  Result<ActorModel> model = ActorModel::Build(s, options);
  ASSERT_TRUE(model.ok()) << model.status().message();
  EXPECT_DOUBLE_EQ(model->bone_sigma[chest], options.spread_sigma * 0.010);
  EXPECT_DOUBLE_EQ(model->tables.bone(chest).sigma_m, options.spread_sigma * 0.010);
  EXPECT_DOUBLE_EQ(model->bone_sigma[head], options.sigma_m);
  EXPECT_DOUBLE_EQ(model->bone_alignment_rms[chest], options.spread_alignment * 0.010);
  EXPECT_DOUBLE_EQ(model->bone_alignment_rms[head], options.max_alignment_rms_m);
  // Across the neck: the chest's RMS counts for the head's joint, and for none away from it.
  EXPECT_DOUBLE_EQ(model->joint_range_tolerance[head],
                   std::max(options.range_tolerance_m, options.spread_range * 0.010));
  EXPECT_DOUBLE_EQ(model->joint_range_tolerance[s.FindBone("LeftLowerArm")],
                   options.range_tolerance_m);
  EXPECT_DOUBLE_EQ(model->label_radius[loose], options.spread_label * 0.008);
  EXPECT_DOUBLE_EQ(model->reject_radius[loose], options.spread_reject * 0.008);
  EXPECT_DOUBLE_EQ(model->unambiguous_radius[loose], options.spread_unambiguous * 0.008);
  EXPECT_DOUBLE_EQ(model->unambiguous_radius[tight], options.spread_unambiguous * 0.001);
  EXPECT_DOUBLE_EQ(model->label_radius[tight], options.label_radius_m);
  EXPECT_DOUBLE_EQ(model->widest_label_radius, options.spread_label * 0.008);
  // A skeleton without spreads (the simulator's, older files) keeps every default.
  Result<ActorModel> plain = ActorModel::Build(MakeTestSkeleton(), options);
  ASSERT_TRUE(plain.ok());
  for (int b = 0; b < s.bone_count(); ++b) {
    EXPECT_DOUBLE_EQ(plain->bone_sigma[b], options.sigma_m);
    EXPECT_DOUBLE_EQ(plain->joint_range_tolerance[b], options.range_tolerance_m);
  }
  EXPECT_DOUBLE_EQ(plain->max_tracking_rms, options.max_tracking_rms_m);
  for (int m = 0; m < s.marker_count(); ++m) EXPECT_EQ(plain->unambiguous_radius[m], 0);
}

// The subject of the day: one marker sits `moved` from where the calibration put it on the
// bone. Tracks 8 s of the motion from the calibrated skeleton; returns the tracker.
struct Replaced {
  model::Skeleton calibrated, truth;
  int marker = -1;
  Eigen::Vector3d moved;
};

Replaced ReplacedMarker(const Eigen::Vector3d& moved) {
  Replaced r;
  r.calibrated = MakeTestSkeleton();
  // Calibrated: every marker measured, and found rigid (1 mm keeps every default tolerance).
  for (int m = 0; m < r.calibrated.marker_count(); ++m) r.calibrated.set_marker_spread(m, 0.001);
  r.truth = r.calibrated;
  r.marker = r.calibrated.bone(r.calibrated.FindBone("LeftUpperArm")).markers[1];
  r.moved = moved;
  r.truth.set_marker_offset(r.marker, r.calibrated.marker(r.marker).offset + moved);
  return r;
}

double TrackAndCount(const Replaced& r, const TrackerOptions& options, int frames,
                     SkeletonTracker* tracker) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 0.0005);
  TrackedFrame out;
  int64_t correct = 0, present = 0;
  for (int k = 0; k < frames; ++k) {
    std::vector<Eigen::Vector3d> points = TestMarkers(r.truth, TestPose(r.truth, k / 120.0));
    for (auto& p : points) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    EXPECT_TRUE(tracker->Track(points, &out).ok());
    if (k < frames - 120) continue;
    for (size_t i = 0; i < points.size(); ++i) {
      ++present;
      correct += out.point_actor[i] == 0 && out.point_marker[i] == static_cast<int>(i);
    }
  }
  (void)options;
  return double(correct) / present;
}

TEST(TrackerOffsetAdaptation, FollowsAMarkerReplacedOnItsBone) {
  const Replaced r = ReplacedMarker({0.012, 0.0, -0.008});
  const TrackerOptions options;
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create({r.calibrated}, options);
  ASSERT_TRUE(tracker.ok());
  const double correct = TrackAndCount(r, options, 960, tracker.value().get());
  const model::Skeleton& followed = tracker.value()->skeleton(0);
  // What the markers say is their layout on the bone up to the bone's frame (the fit shares a
  // marker's residual with its neighbours, and the offsets converge to a layout that the markers
  // fit without residual): the distances from the re-placed marker to its bone's other markers,
  // 14 mm and more off at the start, are those of the truth.
  const int arm = r.calibrated.marker(r.marker).bone;
  for (int m : r.calibrated.bone(arm).markers) {
    if (m == r.marker) continue;
    auto distance = [&](const model::Skeleton& s) {
      return (s.marker(m).offset - s.marker(r.marker).offset).norm();
    };
    EXPECT_GT(std::abs(distance(r.calibrated) - distance(r.truth)), 0.002) << "a test that can fail";
    EXPECT_LT(std::abs(distance(followed) - distance(r.truth)), 0.002) << followed.marker(m).name;
  }
  // Markers of other bones stay where the calibration put them.
  for (int m = 0; m < followed.marker_count(); ++m) {
    if (followed.marker(m).bone == arm) continue;
    EXPECT_LT((followed.marker(m).offset - r.calibrated.marker(m).offset).norm(), 0.003)
        << followed.marker(m).name;
  }
  EXPECT_GE(correct, 0.999);
}

TEST(TrackerOffsetAdaptation, NeverMovesAnOffsetFurtherThanTheBound) {
  const Replaced r = ReplacedMarker({0.012, 0.0, -0.008});
  TrackerOptions options;
  options.max_offset_drift_m = 0.004;
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create({r.calibrated}, options);
  ASSERT_TRUE(tracker.ok());
  TrackAndCount(r, options, 960, tracker.value().get());
  const model::Skeleton& followed = tracker.value()->skeleton(0);
  for (int m = 0; m < followed.marker_count(); ++m)
    EXPECT_LE((followed.marker(m).offset - r.calibrated.marker(m).offset).norm(), 0.004 + 1e-12)
        << followed.marker(m).name;
  // The bound was reached by the re-placed marker: the adaptation ran.
  EXPECT_GT((followed.marker(r.marker).offset - r.calibrated.marker(r.marker).offset).norm(),
            0.0039);
}

TEST(TrackerOffsetAdaptation, OffWhenTheRateIsZeroOrTheSpreadUnknown) {
  Replaced r = ReplacedMarker({0.012, 0.0, -0.008});
  TrackerOptions options;
  options.offset_adaptation_rate = 0;
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create({r.calibrated}, options);
  ASSERT_TRUE(tracker.ok());
  TrackAndCount(r, options, 240, tracker.value().get());
  for (int m = 0; m < r.calibrated.marker_count(); ++m)
    EXPECT_EQ(tracker.value()->skeleton(0).marker(m).offset, r.calibrated.marker(m).offset);
  // The simulator's truth skeletons carry no spreads: nothing to adapt.
  for (int m = 0; m < r.calibrated.marker_count(); ++m) r.calibrated.set_marker_spread(m, 0);
  tracker = SkeletonTracker::Create({r.calibrated}, TrackerOptions{});
  ASSERT_TRUE(tracker.ok());
  TrackAndCount(r, TrackerOptions{}, 240, tracker.value().get());
  for (int m = 0; m < r.calibrated.marker_count(); ++m)
    EXPECT_EQ(tracker.value()->skeleton(0).marker(m).offset, r.calibrated.marker(m).offset);
}

// Calibrated skeletons (every marker with a measured spread): offsets adapt, bone tables are
// rebuilt in place, markers take unambiguous points; once the buffers have met the frames, none
// of it allocates. Two actors, 0.5 mm noise, ghosts near the bodies, one marker re-placed.
TEST(TrackerOffsetAdaptation, TrackingWithMeasuredSpreadsAllocatesNothing) {
  const Replaced r = ReplacedMarker({0.012, 0.0, -0.008});
  model::Skeleton second = MakeTestSkeleton("short", 0.9, 4);
  for (int m = 0; m < second.marker_count(); ++m) second.set_marker_spread(m, 0.003);
  model::Skeleton first = r.calibrated;
  for (int m = 0; m < first.marker_count(); ++m) first.set_marker_spread(m, 0.003);
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create({first, second});
  ASSERT_TRUE(tracker.ok()) << tracker.status().message();
  std::mt19937_64 rng(14);
  std::normal_distribution<double> noise(0, 0.0005);
  std::uniform_real_distribution<double> ghost(-0.05, 0.05);
  std::vector<std::vector<Eigen::Vector3d>> frames;
  for (int k = 0; k < 480; ++k) {
    std::vector<Eigen::Vector3d> points = TestMarkers(r.truth, TestPose(r.truth, k / 120.0));
    const std::vector<Eigen::Vector3d> other =
        TestMarkers(second, TestPose(second, k / 120.0, Eigen::Vector3d(0, 1.5, 1.0)));
    points.insert(points.end(), other.begin(), other.end());
    for (auto& p : points) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    for (int g = 0; g < 8; ++g)
      points.push_back(points[rng() % points.size()] + Eigen::Vector3d(ghost(rng), ghost(rng), ghost(rng)));
    std::shuffle(points.begin(), points.end(), rng);
    frames.push_back(std::move(points));
  }
  TrackedFrame out;
  for (const auto& f : frames) ASSERT_TRUE(tracker.value()->Track(f, &out).ok());
  tracker.value()->Reset();
  const int64_t before = mocap::testing::allocations.load();
  int tracked = 0;
  for (const auto& f : frames) {
    const Status s = tracker.value()->Track(f, &out);
    tracked += s.ok() && out.actors[0].tracking && out.actors[1].tracking;
  }
  EXPECT_EQ(mocap::testing::allocations.load() - before, 0);
  EXPECT_GT(tracked, 470);
  EXPECT_GT((tracker.value()->skeleton(0).marker(r.marker).offset - r.calibrated.marker(r.marker).offset).norm(),
            0.003) << "the offset adapted";
}

// A hand with one marker is posed by that marker alone: unlabelled, the fit puts it where the
// prediction guesses. A ghost that follows the hand 15 mm further out from the wrist (within
// the label radius of that guess) while the marker is hidden is off the sphere about the wrist
// that the marker lies on, and stays unlabelled; the marker, seen again, is labelled.
TEST(TrackerLoneMarker, AGhostOffItsJointSphereIsNotTakenForIt) {
  v1::SkeletonModel proto = MakeTestSkeleton().ToProto();
  int kept = -1;
  for (int i = proto.markers_size() - 1; i >= 0; --i)
    if (proto.markers(i).bone() == "LeftHand") {
      if (kept < 0) {
        kept = i;
        continue;
      }
      proto.mutable_markers()->DeleteSubrange(i, 1);
      --kept;
    }
  Result<model::Skeleton> made = model::Skeleton::FromProto(proto);
  ASSERT_TRUE(made.ok()) << made.status().message();
  const model::Skeleton s = std::move(made).value();
  const int hand = s.FindBone("LeftHand");
  ASSERT_EQ(s.bone(hand).markers.size(), 1u);
  const int lone = s.bone(hand).markers[0];
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create({s}, TrackerOptions{});
  ASSERT_TRUE(tracker.ok());
  TrackedFrame out;
  int ghost_labelled = 0, hidden_frames = 0, seen = 0, seen_right = 0;
  for (int k = 0; k < 600; ++k) {
    const std::vector<double> pose = TestPose(s, k / 120.0);
    std::vector<Eigen::Vector3d> points = TestMarkers(s, pose);
    std::vector<Eigen::Isometry3d> bones(s.bone_count());
    model::ForwardKinematics(s, pose.data(), bones.data());
    const Eigen::Vector3d wrist = bones[hand].translation();
    const Eigen::Vector3d outward = (points[lone] - wrist).normalized();
    // Hidden for 30 frames of every 60 after the first second, a ghost in its place.
    const bool hidden = k >= 120 && k % 60 < 30;
    const int ghost = static_cast<int>(points.size());
    points.push_back(points[lone] + 0.015 * outward);
    if (hidden) points[lone] = Eigen::Vector3d::Constant(std::nan(""));
    ASSERT_TRUE(tracker.value()->Track(points, &out).ok());
    if (k < 120) continue;
    ghost_labelled += out.point_actor[ghost] >= 0;
    hidden_frames += hidden;
    if (!hidden) {
      ++seen;
      seen_right += out.point_actor[lone] == 0 && out.point_marker[lone] == lone;
    }
  }
  EXPECT_GT(hidden_frames, 200) << "a test that can fail";
  EXPECT_EQ(ghost_labelled, 0);
  EXPECT_GE(double(seen_right) / seen, 0.99);
}

}  // namespace
}  // namespace mocap::tracker
