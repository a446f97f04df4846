// Bones that join the skeleton nowhere: what the calibrator does with them, against exact truth.
#include <gtest/gtest.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <random>
#include <string>

#include "calibrator/skeleton_calibrator.h"
#include "tests/unit/calibrator/studio_cases.h"
#include "tests/unit/calibrator/synthetic_gym.h"

namespace mocap::calibrator {
namespace {

using testing::GymOptions;
using testing::GymSequence;

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}


// A track that holds another marker's samples for a while: in the studio's upper-body gym the
// labelling followed the right elbow's track onto the left elbow for the last 25 frames, after
// the left arm's own tracks had ended and while the right upper arm's other marker was hidden.
// The samples that span the joint's motion are just those frames, the right upper arm (RELB and
// RUPA) joined nowhere, and its forearm and hand had no parent: "3 of 9 bones join it nowhere".
// The same done to the truth's own trajectories: the samples far from the shoulder are left
// out, and the truth's tree comes back with every marker on its bone.
TEST(CalibratorUnattachedBones, TrackHoldingAnotherMarkersSamplesIsCleanedAndTheArmJoins) {
  Result<GymSequence> gym =
      testing::MakeStudioGym(testing::StudioOptions({"UpperSeed4", 4, "upper", 0}));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  LabelledSequence tracks = testing::TruthTrajectories(gym.value());
  const model::Skeleton& truth = gym->truth;
  const int relb = truth.FindMarker("RELB"), rupa = truth.FindMarker("RUPA"),
            lelb = truth.FindMarker("LELB");
  ASSERT_GE(relb, 0);
  ASSERT_GE(rupa, 0);
  ASSERT_GE(lelb, 0);
  int swapped = 0;
  std::vector<int> swapped_frames;
  for (int f = tracks.frame_count - 30; f < tracks.frame_count; ++f) {
    if (!tracks.present(lelb, f)) continue;
    tracks.positions[relb][f] = tracks.positions[lelb][f];
    tracks.positions[lelb][f] = MissingPoint();
    tracks.positions[rupa][f] = MissingPoint();
    swapped_frames.push_back(f);
    ++swapped;
  }
  ASSERT_GE(swapped, 20);
  Result<SkeletonCalibration> c = CalibrateTrajectories(tracks, "swapped elbow", {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->skeleton.bone_count(), truth.bone_count());
  for (int b = 0; b < truth.bone_count(); ++b) {
    const int mine = c->skeleton.FindBone(truth.bone(b).name);
    ASSERT_GE(mine, 0) << truth.bone(b).name << " is missing";
    const int tp = truth.bone(b).parent, mp = c->skeleton.bone(mine).parent;
    EXPECT_EQ(tp < 0 ? "" : truth.bone(tp).name, mp < 0 ? "" : c->skeleton.bone(mp).name)
        << "the parent of " << truth.bone(b).name;
  }
  for (int m = 0; m < truth.marker_count(); ++m) {
    const int bone = c->bone_of_marker[m];
    ASSERT_GE(bone, 0) << truth.marker(m).name << " is on no bone";
    EXPECT_EQ(c->skeleton.bone(bone).name, truth.bone(truth.marker(m).bone).name)
        << truth.marker(m).name;
  }
  // The swapped samples are gone from the elbow's track, and hardly any other.
  EXPECT_GE(c->summary.samples_off_their_joint, swapped);
  EXPECT_LE(c->summary.samples_off_their_joint, swapped + 10);
  for (int f : swapped_frames) EXPECT_FALSE(c->labelled.present(relb, f)) << "frame " << f;
}

// Two things that belong to no bone (a rigid prop of three markers tumbling about the volume and
// a loose marker wandering): the refusal names both, with each one's evidence, not only the last.
TEST(CalibratorUnattachedBones, RefusalNamesEveryBoneLeftOut) {
  GymSequence gym = testing::MakeGymSequence(GymOptions{});
  std::mt19937_64 rng(5);
  std::normal_distribution<double> step(0, 0.01);
  Eigen::Vector3d loose(1.5, 0.5, 1.0), prop(-1.5, 0.4, 1.2);
  Eigen::Quaterniond turn = Eigen::Quaterniond::Identity();
  const std::vector<Eigen::Vector3d> shape = {{0.1, 0, 0}, {0, 0.12, 0}, {0, 0, 0.09}};
  for (auto& frame : gym.clouds.frames) {
    loose += Eigen::Vector3d(step(rng), step(rng), step(rng));
    prop += Eigen::Vector3d(step(rng), step(rng), step(rng));
    turn = (turn * Eigen::Quaterniond(Eigen::AngleAxisd(
                       0.03, Eigen::Vector3d(step(rng), step(rng), step(rng)).normalized())))
               .normalized();
    frame.push_back(loose);
    for (const auto& p : shape) frame.push_back(prop + turn * p);
  }
  SkeletonCalibrationSummary refused;
  Result<SkeletonCalibration> c =
      CalibrateSkeleton(gym.clouds, {}, nullptr, nullptr, &refused);
  ASSERT_FALSE(c.ok());
  const std::string message = c.status().message();
  EXPECT_NE(message.find("does not fit"), std::string::npos) << message;
  // Every bone left out is in the message with its evidence: the prop's markers and the loose
  // one's.
  int left_out = 0;
  for (const auto& w : refused.warnings) {
    if (w.find("joins the skeleton nowhere") == std::string::npos) continue;
    ++left_out;
    EXPECT_NE(message.find(w), std::string::npos) << "not in the refusal: " << w << "\n" << message;
  }
  EXPECT_GE(left_out, 2) << message;
  EXPECT_EQ(Count(message, "joins the skeleton nowhere"), left_out) << message;
  EXPECT_NE(message.find(std::to_string(left_out) + " of"), std::string::npos) << message;
}

// Per labelled track: the truth markers of its samples (label -> frames), ghosts as -1.
std::vector<std::map<int, int>> TruthOfSamples(const GymSequence& gym,
                                               const LabelledSequence& labelled) {
  std::vector<std::map<int, int>> out(labelled.marker_count());
  for (int m = 0; m < labelled.marker_count(); ++m)
    for (int f = 0; f < labelled.frame_count; ++f) {
      if (!labelled.present(m, f)) continue;
      const auto& points = gym.clouds.frames[f];
      for (size_t i = 0; i < points.size(); ++i)
        if (points[i] == labelled.positions[m][f]) ++out[m][gym.labels[f][i]];
    }
  return out;
}

std::string TrackText(const GymSequence& gym, const LabelledSequence& s,
                      const std::vector<std::map<int, int>>& truth, int m) {
  std::string t = "track " + std::to_string(m) + ":";
  for (const auto& [label, n] : truth[m])
    t += " " + (label < 0 ? std::string("ghost") : gym.truth.marker(label).name + "(" +
                gym.truth.bone(gym.truth.marker(label).bone).name + ")") +
         " x" + std::to_string(n);
  int first = -1, last = -1;
  for (int f = 0; f < s.frame_count; ++f)
    if (s.present(m, f)) {
      if (first < 0) first = f;
      last = f;
    }
  t += " frames " + std::to_string(first) + "-" + std::to_string(last);
  if (truth[m].size() > 1) {
    // Where the samples of the minority markers are.
    int major = -1, most = 0;
    for (const auto& [label, n] : truth[m])
      if (n > most) {
        most = n;
        major = label;
      }
    int from = -1, prev = -2;
    std::string spans;
    for (int f = 0; f < s.frame_count; ++f) {
      if (!s.present(m, f)) continue;
      int label = -2;
      const auto& points = gym.clouds.frames[f];
      for (size_t i = 0; i < points.size(); ++i)
        if (points[i] == s.positions[m][f]) label = gym.labels[f][i];
      if (label == major) continue;
      if (f != prev + 1) {
        if (from >= 0) spans += " " + std::to_string(from) + "-" + std::to_string(prev);
        from = f;
      }
      prev = f;
    }
    if (from >= 0) spans += " " + std::to_string(from) + "-" + std::to_string(prev);
    t += "; minority at" + spans;
  }
  return t;
}

// Not a requirement: prints, for each studio body from the clouds, every track's truth and the
// bones the skeleton left out.
class UnattachedTrace : public ::testing::TestWithParam<testing::StudioCase> {};
TEST_P(UnattachedTrace, DISABLED_TracksOfTheBonesLeftOut) {
  Result<GymSequence> gym = testing::MakeStudioGym(testing::StudioOptions(GetParam()));
  ASSERT_TRUE(gym.ok());
  SkeletonCalibrationOptions o;
  o.allow_unattached_bones = true;
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym->clouds, o);
  ASSERT_TRUE(c.ok()) << c.status().message();
  const auto truth = TruthOfSamples(gym.value(), c->labelled);
  for (int m = 0; m < c->labelled.marker_count(); ++m)
    std::cout << (c->bone_of_marker[m] < 0 ? "UNUSED " : "")
              << (c->bone_of_marker[m] >= 0 ? c->skeleton.bone(c->bone_of_marker[m]).name : "")
              << " " << TrackText(gym.value(), c->labelled, truth, m) << "\n";
  for (const auto& w : c->summary.warnings) std::cout << "warning: " << w << "\n";
}
INSTANTIATE_TEST_SUITE_P(
    Studio, UnattachedTrace,
    ::testing::Values(testing::kGymStudioCases[0], testing::kGymStudioCases[1],
                      testing::kGymStudioCases[2], testing::kGymStudioCases[3],
                      testing::kGymStudioCases[4],
                      testing::StudioCase{"UpperSeed4", 4, "upper", 0}),
    [](const ::testing::TestParamInfo<testing::StudioCase>& info) { return info.param.name; });

}  // namespace
}  // namespace mocap::calibrator
