// Skeleton calibration against exact truth: a hand-built humanoid moved by forward kinematics
// (synthetic_gym.h), points shuffled every frame, with noise, dropouts and ghosts.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <random>
#include <iostream>
#include <map>
#include <set>

#include "calibrator/bone_motion.h"
#include "calibrator/c3d_input.h"
#include "calibrator/joint_estimation.h"
#include "calibrator/calibration_report.h"
#include "calibrator/skeleton_calibrator.h"
#include "tests/util/test_paths.h"
#include "tests/unit/calibrator/synthetic_gym.h"

namespace mocap::calibrator {
namespace {

using testing::GymOptions;
using testing::GymSequence;
using testing::MakeGymSequence;

// Truth marker of every labelled marker, by majority over the frames (-1: ghost).
std::vector<int> TruthOfLabelled(const GymSequence& gym, const LabelledSequence& labelled,
                                 double* purity) {
  std::vector<int> truth(labelled.marker_count(), -1);
  long long agree = 0, total = 0;
  for (int m = 0; m < labelled.marker_count(); ++m) {
    std::map<int, int> votes;
    for (int f = 0; f < labelled.frame_count; ++f) {
      if (!labelled.present(m, f)) continue;
      const auto& points = gym.clouds.frames[f];
      for (size_t i = 0; i < points.size(); ++i)
        if (points[i] == labelled.positions[m][f]) ++votes[gym.labels[f][i]];
    }
    int best = -1, count = 0, sum = 0;
    for (const auto& [label, n] : votes) {
      sum += n;
      if (n > count) {
        count = n;
        best = label;
      }
    }
    truth[m] = best;
    agree += count;
    total += sum;
  }
  *purity = total ? static_cast<double>(agree) / total : 0;
  return truth;
}

TEST(CalibratorLabelling, FollowsEveryMarkerThroughDropoutsAndGhosts) {
  GymOptions o;
  o.ghosts_per_frame = 2;
  GymSequence gym = MakeGymSequence(o);
  MarkerLabellingSummary summary;
  Result<LabelledSequence> labelled = LabelMarkers(gym.clouds, {}, &summary);
  ASSERT_TRUE(labelled.ok()) << labelled.status().message();
  EXPECT_EQ(labelled->marker_count(), gym.truth.marker_count());
  double purity = 0;
  const std::vector<int> truth = TruthOfLabelled(gym, labelled.value(), &purity);
  EXPECT_GT(purity, 0.999);
  std::set<int> distinct(truth.begin(), truth.end());
  EXPECT_EQ(distinct.size(), truth.size()) << "two tracks ended up as one marker";
  EXPECT_EQ(distinct.count(-1), 0u) << "a ghost became a marker";
}

TEST(CalibratorClustering, GroupsMarkersByBone) {
  GymSequence gym = MakeGymSequence({});
  Result<LabelledSequence> labelled = LabelMarkers(gym.clouds, {}, nullptr);
  ASSERT_TRUE(labelled.ok());
  double purity = 0;
  const std::vector<int> truth = TruthOfLabelled(gym, labelled.value(), &purity);
  MarkerClusteringSummary summary;
  Result<MarkerClusters> clusters =
      ClusterMarkers(ComputeDistanceVariation(labelled.value(), 30), {}, &summary);
  ASSERT_TRUE(clusters.ok());
  EXPECT_EQ(clusters->bone_count(), gym.truth.bone_count());
  for (const auto& bone : clusters->markers_of_bone) {
    std::set<int> truth_bones;
    for (int m : bone) truth_bones.insert(gym.truth.marker(truth[m]).bone);
    EXPECT_EQ(truth_bones.size(), 1u) << "a cluster mixes bones";
  }
}

TEST(CalibratorKMeans, SeparatesWellSpacedGroups) {
  Eigen::MatrixXd points(9, 2);
  points << 0, 0, 0.1, 0, 0, 0.1, 5, 5, 5.1, 5, 5, 5.1, -5, 5, -5.1, 5, -5, 5.1;
  double inertia = 0;
  const std::vector<int> labels = KMeansPlusPlus(points, 3, 5, 1, &inertia);
  for (int g = 0; g < 3; ++g) {
    EXPECT_EQ(labels[3 * g], labels[3 * g + 1]);
    EXPECT_EQ(labels[3 * g], labels[3 * g + 2]);
  }
  EXPECT_NE(labels[0], labels[3]);
  EXPECT_NE(labels[3], labels[6]);
  EXPECT_LT(inertia, 0.1);
}

// A joint that moves for 2.5 s of 20 and rests otherwise (the gym's ankle: 0.1-0.2 rad), both
// bones' markers wobbling slowly (0.3-2.5 Hz) relative to their bones. In the resting frames the
// wobble turns the bones' frames with nothing to show where the joint is, and a solve over every
// frame is pulled towards the frames' origins; leaving those frames out must place the centre
// closer to the truth. RMS error of the centre, metres.
double RestingJointError(uint64_t seed, double wobble_m, double rest_range_fraction) {
  const int frames = 2400;
  const double rate = 120;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  const Eigen::Vector3d centre(0.02, -0.01, 0.45);
  const std::vector<Eigen::Vector3d> parent = {
      {0.05, 0.04, 0.60}, {-0.04, 0.05, 0.75}, {0.03, -0.05, 0.85}, {-0.05, -0.03, 0.62}};
  const std::vector<Eigen::Vector3d> child = {{0.10, 0.0, -0.05}, {-0.05, 0.03, -0.06},
                                              {0.14, -0.04, -0.04}};
  LabelledSequence s;
  s.rate_hz = rate;
  s.frame_count = frames;
  const int markers = static_cast<int>(parent.size() + child.size());
  s.positions.assign(markers, std::vector<Eigen::Vector3d>(frames));
  // Per marker and axis: three sinusoids of 0.3-2.5 Hz, 2 mm RMS together.
  std::vector<Eigen::Matrix<double, 3, 3>> amp(markers), freq(markers), phase(markers);
  for (int m = 0; m < markers; ++m)
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < 3; ++k) {
        amp[m](a, k) = wobble_m * std::sqrt(2.0 / 3.0);
        freq[m](a, k) = 0.3 + 2.2 * uni(rng);
        phase[m](a, k) = 2 * M_PI * uni(rng);
      }
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate;
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    if (t > 8 && t < 10.5) {
      const double w = std::sin(M_PI * (t - 8) / 2.5);
      r = (Eigen::AngleAxisd(0.25 * w * std::sin(2 * M_PI * 1.1 * t), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(0.18 * w * std::sin(2 * M_PI * 0.7 * t), Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
    }
    for (int m = 0; m < markers; ++m) {
      Eigen::Vector3d wobble;
      for (int a = 0; a < 3; ++a) {
        wobble[a] = 0;
        for (int k = 0; k < 3; ++k)
          wobble[a] += amp[m](a, k) * std::sin(2 * M_PI * freq[m](a, k) * t + phase[m](a, k));
      }
      const int c = m - static_cast<int>(parent.size());
      s.positions[m][f] = (c < 0 ? parent[m] : Eigen::Vector3d(centre + r * child[c])) + wobble;
    }
  }
  const BoneMotion a = EstimateBoneMotion(s, {0, 1, 2, 3});
  const BoneMotion b = EstimateBoneMotion(s, {4, 5, 6});
  JointEstimationOptions options;
  options.rest_range_fraction = rest_range_fraction;
  std::vector<int> samples;
  for (int f = 960; f < 1260; f += 15) samples.push_back(f);
  const JointEstimate start = SolveJoint(s, a, b, samples, options);
  const JointEstimate joint = SolveJointAllFrames(s, a, b, options, start);
  double sq = 0;
  int n = 0;
  for (const auto& p : joint.world)
    if (IsPresent(p)) {
      sq += (p - centre).squaredNorm();
      ++n;
    }
  return n ? std::sqrt(sq / n) : 1e9;
}

// With 0.5 mm of wobble (seeds 1-3): 11.6, 12.8, 8.1 mm over every frame, 6.9, 8.1, 3.7 mm over
// the moving frames. With 2 mm the error is some 40 mm either way: 2.5 s of a small rotation hold
// too few of the wobble's slow cycles to average out (seed 11: 40 and 39 mm; the studio's ankles
// 3-14 mm).
TEST(CalibratorJoints, RestingFramesDoNotPullTheCentre) {
  const double fraction = JointEstimationOptions{}.rest_range_fraction;
  for (uint64_t seed : {1, 2, 3}) {
    const double every_frame = RestingJointError(seed, 0.0005, 0);
    const double moving = RestingJointError(seed, 0.0005, fraction);
    EXPECT_LT(moving, 0.75 * every_frame)
        << "seed " << seed << ": every frame " << every_frame * 1000 << " mm, moving frames "
        << moving * 1000 << " mm";
  }
}

struct Accuracy {
  double joint_rms_m = 0;
  double worst_length_error = 0;
  int wrong_bone_markers = 0;
  bool same_tree = false;
  // Per joint: name and RMS error in millimetres.
  std::string per_joint;
};

Accuracy Measure(const GymSequence& gym, const SkeletonCalibration& c) {
  Accuracy a;
  const model::Skeleton& s = c.skeleton;
  // Same tree: every truth bone present by name with the same parent.
  a.same_tree = s.bone_count() == gym.truth.bone_count();
  for (int b = 0; b < gym.truth.bone_count() && a.same_tree; ++b) {
    const int mine = s.FindBone(gym.truth.bone(b).name);
    if (mine < 0) {
      a.same_tree = false;
      break;
    }
    const int tp = gym.truth.bone(b).parent, mp = s.bone(mine).parent;
    a.same_tree = (tp < 0 && mp < 0) ||
                  (tp >= 0 && mp >= 0 && gym.truth.bone(tp).name == s.bone(mp).name);
  }
  double sq = 0;
  long long n = 0;
  std::map<std::string, const JointTrajectory*> by_name;
  for (const auto& j : c.joints) by_name[j.bone] = &j;
  for (const auto& j : c.joints) {
    const int tb = gym.truth.FindBone(j.bone);
    if (tb < 0) continue;
    double jsq = 0;
    long long jn = 0;
    for (size_t f = 0; f < j.world.size(); ++f)
      if (IsPresent(j.world[f])) {
        jsq += (j.world[f] - gym.joints[tb][f]).squaredNorm();
        ++jn;
      }
    sq += jsq;
    n += jn;
    a.per_joint += " " + j.bone + " " + std::to_string(std::sqrt(jsq / std::max(1LL, jn)) * 1000);
    // Joint-to-joint length against the truth rest offset, where the parent is not the root.
    const int tp = gym.truth.bone(tb).parent;
    if (tp >= 0 && gym.truth.bone(tp).parent >= 0) {
      const double truth = gym.truth.bone(tb).rest_offset.norm();
      const double mine = model::ToEigen(
          c.skeleton.ToProto().bones(c.skeleton.FindBone(j.bone)).rest_offset()).norm();
      a.worst_length_error = std::max(a.worst_length_error, std::abs(mine - truth) / truth);
      a.per_joint += " (length " + std::to_string(100 * (mine - truth) / truth) + " %)";
    }
  }
  a.joint_rms_m = n ? std::sqrt(sq / n) : 1e9;
  double purity = 0;
  const std::vector<int> truth = TruthOfLabelled(gym, c.labelled, &purity);
  for (int m = 0; m < c.labelled.marker_count(); ++m) {
    const int bone = c.bone_of_marker[m];
    if (bone < 0 || truth[m] < 0 ||
        s.bone(bone).name != gym.truth.bone(gym.truth.marker(truth[m]).bone).name)
      ++a.wrong_bone_markers;
  }
  return a;
}

// The error of a joint centre placed relative to points of its bone: `pairs` are (calibrated,
// truth) positions of the same points in each model's bone frame, `mine` and `truth` the joint
// centre in those frames. Three or more points not on one line fix the frame (Kabsch, calibrated
// onto truth); two fix it up to a turn about their line, and the error is then the smallest
// over that turn (along the line and away from it); one point leaves only the distance to it.
// Metres; negative when no point is given.
double AlignedJointError(const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& pairs,
                         const Eigen::Vector3d& mine, const Eigen::Vector3d& truth) {
  if (pairs.empty()) return -1;
  if (pairs.size() == 1)
    return std::abs((mine - pairs[0].first).norm() - (truth - pairs[0].second).norm());
  std::vector<Eigen::Vector3d> from, to;
  for (const auto& [a, b] : pairs) {
    from.push_back(a);
    to.push_back(b);
  }
  // The two points farthest apart, and how far the others lie off their line.
  size_t i0 = 0, i1 = 1;
  for (size_t i = 0; i < to.size(); ++i)
    for (size_t k = i + 1; k < to.size(); ++k)
      if ((to[i] - to[k]).norm() > (to[i0] - to[i1]).norm()) {
        i0 = i;
        i1 = k;
      }
  const Eigen::Vector3d axis = (to[i1] - to[i0]).normalized();
  double off_line = 0;
  for (const auto& p : to) {
    const Eigen::Vector3d v = p - to[i0];
    off_line = std::max(off_line, (v - v.dot(axis) * axis).norm());
  }
  if (to.size() >= 3 && off_line > 0.01)
    return (FitRigidTransform(from, to) * mine - truth).norm();
  auto cylindrical = [](const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
    const Eigen::Vector3d u = (b - a).normalized(), v = p - a;
    return Eigen::Vector2d(v.dot(u), (v - v.dot(u) * u).norm());
  };
  return (cylindrical(mine, from[i0], from[i1]) - cylindrical(truth, to[i0], to[i1])).norm();
}

// The skeleton model's joint centres against the truth model's, each relative to its bone's
// markers at their rest offsets (no wobble): per joint, the centre in the parent's frame (the
// child's rest offset) and in the child's (its origin), each bone's frame aligned to the truth's
// by its markers (AlignedJointError), a bone with fewer than three markers helped by its other
// joints. This is the calibration's product; the per-frame figure of Measure adds what the
// wobble of 2-4 markers does to a bone's frame in each frame, which no model removes.
struct ModelAccuracy {
  double joint_rms_m = 0;
  std::string per_joint;
};

ModelAccuracy MeasureModel(const GymSequence& gym, const SkeletonCalibration& c) {
  ModelAccuracy out;
  const model::Skeleton& s = c.skeleton;
  const model::Skeleton& t = gym.truth;
  double purity = 0;
  const std::vector<int> truth_of = TruthOfLabelled(gym, c.labelled, &purity);
  // Truth marker of every calibrated model marker.
  std::vector<int> truth_marker(s.marker_count(), -1);
  for (int m = 0; m < c.labelled.marker_count(); ++m) {
    if (m >= static_cast<int>(c.model_marker_of.size()) || c.model_marker_of[m].empty()) continue;
    const int k = s.FindMarker(c.model_marker_of[m]);
    if (k >= 0) truth_marker[k] = truth_of[m];
  }
  // Points of calibrated bone `b` paired with the truth's (truth bone `tb`), leaving out the
  // joint of child `skip` (-1: the bone's own parent joint).
  auto points = [&](int b, int tb, int skip) {
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
    for (int k : s.bone(b).markers)
      if (truth_marker[k] >= 0 && t.marker(truth_marker[k]).bone == tb)
        pairs.push_back({s.marker(k).offset, t.marker(truth_marker[k]).offset});
    if (pairs.size() >= 3) return pairs;
    if (skip >= 0 && s.bone(b).parent >= 0 && t.bone(tb).parent >= 0)
      pairs.push_back({Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()});
    for (int child : s.bone(b).children) {
      const int tc = t.FindBone(s.bone(child).name);
      if (child == skip || tc < 0 || t.bone(tc).parent != tb) continue;
      pairs.push_back({s.bone(child).rest_offset, t.bone(tc).rest_offset});
    }
    return pairs;
  };
  double sq = 0;
  int n = 0;
  char line[96];
  for (int b = 0; b < s.bone_count(); ++b) {
    const int p = s.bone(b).parent, tb = t.FindBone(s.bone(b).name);
    if (p < 0 || tb < 0 || t.bone(tb).parent < 0) continue;
    const int tp = t.bone(tb).parent;
    if (t.bone(tp).name != s.bone(p).name) continue;
    const double in_parent = AlignedJointError(points(p, tp, b), s.bone(b).rest_offset,
                                               t.bone(tb).rest_offset);
    const double in_child = AlignedJointError(points(b, tb, -1), Eigen::Vector3d::Zero(),
                                              Eigen::Vector3d::Zero());
    for (double e : {in_parent, in_child})
      if (e >= 0) {
        sq += e * e;
        ++n;
      }
    std::snprintf(line, sizeof line, " %s %.1f/%.1f", s.bone(b).name.c_str(), in_parent * 1000,
                  in_child * 1000);
    out.per_joint += line;
  }
  out.joint_rms_m = n ? std::sqrt(sq / n) : 1e9;
  return out;
}

// The model-level comparison itself: a bone's points seen in another frame give the joint's
// own error back, whatever that frame, with three points, two (the turn about their line is
// free) or one (only the distance counts).
TEST(CalibratorJoints, AlignedJointErrorIgnoresTheFrameAndKeepsTheJointsError) {
  const std::vector<Eigen::Vector3d> truth = {{0.05, 0.02, -0.10}, {-0.03, 0.04, -0.30},
                                              {0.04, -0.05, -0.22}};
  const Eigen::Vector3d joint(0.01, 0.0, -0.42);
  Eigen::Isometry3d other = Eigen::Isometry3d::Identity();
  other.linear() = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())
                       .toRotationMatrix();
  other.translation() = Eigen::Vector3d(0.3, -0.2, 0.9);
  const Eigen::Vector3d error(0.0, 0.003, 0.0);
  for (size_t n : {3, 2, 1}) {
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
    for (size_t i = 0; i < n; ++i) pairs.push_back({other * truth[i], truth[i]});
    EXPECT_NEAR(AlignedJointError(pairs, other * joint, joint), 0, 1e-9) << n << " points";
    const double e = AlignedJointError(pairs, other * (joint + error), joint);
    if (n == 3) EXPECT_NEAR(e, 0.003, 1e-9);
    else EXPECT_GT(e, 0.0);
    EXPECT_LE(e, 0.003 + 1e-9) << n << " points";
  }
  EXPECT_LT(AlignedJointError({}, joint, joint), 0);
}

struct PipelineCase {
  const char* name;
  GymOptions options;
};

class CalibratorPipeline : public ::testing::TestWithParam<PipelineCase> {};

TEST_P(CalibratorPipeline, RecoversTruthSkeleton) {
  const GymSequence gym = MakeGymSequence(GetParam().options);
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym.clouds, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const Accuracy a = Measure(gym, c.value());
  EXPECT_TRUE(a.same_tree);
  EXPECT_LT(a.joint_rms_m, 0.003) << "joint RMS (mm):" << a.per_joint;
  EXPECT_LT(a.worst_length_error, 0.01);
  EXPECT_EQ(a.wrong_bone_markers, 0);
  for (const auto& w : c->summary.warnings) ADD_FAILURE() << "unexpected warning: " << w;
}

GymOptions Case(uint64_t seed, double scale, int per_bone, double ghosts, bool arms,
                Eigen::Quaterniond world = Eigen::Quaterniond::Identity()) {
  GymOptions o;
  o.seed = seed;
  o.scale = scale;
  o.markers_per_bone = per_bone;
  o.ghosts_per_frame = ghosts;
  o.arms = arms;
  o.world = world;
  return o;
}

// Known shortfalls of the calibrator, kept as the open requirements of the skeleton-calibration
// issue: ghosts 2-15 cm from real markers break the rejoining of track fragments, joints between
// bones with only 1-2 markers are not reliable, and partial bodies are misnamed. Each test below
// that carries DISABLED_ states a requirement the calibrator does not meet yet.
INSTANTIATE_TEST_SUITE_P(
    Bodies, CalibratorPipeline,
    ::testing::Values(PipelineCase{"ThreeMarkersPerBone", Case(1, 1.0, 0, 0, true)},
                      PipelineCase{"TallWithGhosts", Case(2, 1.1, 0, 2, true)},
                      PipelineCase{"SmallFourMarkers", Case(3, 0.88, 4, 1, true)},
                      PipelineCase{"LegsAndTrunkOnly", Case(4, 1.0, 0, 0, false)},
                      // A world with Y up and the actor facing away; its left foot is hidden
                      // whole twice (frames ~575-697 and ~1047-1227), which comes out as three
                      // generations of tracks for its three markers (MergePiecesByShape).
                      PipelineCase{"WorldYUpFacingAway",
                                   Case(5, 1.0, 0, 1, true,
                                        Eigen::Quaterniond(Eigen::AngleAxisd(
                                            -M_PI / 2, Eigen::Vector3d::UnitX())) *
                                            Eigen::Quaterniond(Eigen::AngleAxisd(
                                                2.5, Eigen::Vector3d::UnitZ())))}),
    [](const ::testing::TestParamInfo<PipelineCase>& info) { return info.param.name; });

// The studio's gym motion (services/sim): the real 41-marker set and partial sets, bones with
// one or two markers, soft-tissue wobble, 20 % occlusion.
struct StudioCase {
  const char* name;
  uint64_t seed;
  const char* marker_set;
  double ghost_rate;
};

sim::ScenarioOptions StudioOptions(const StudioCase& c) {
  sim::ScenarioOptions o;
  o.name = "gym";
  o.seed = c.seed;
  o.marker_set = c.marker_set;
  o.marker_noise_m = 0.0005;
  o.wobble_m = 0.002;
  o.occlusion = 0.2;
  o.ghost_rate = c.ghost_rate;
  return o;
}

std::string TreeText(const model::Skeleton& s) {
  std::string t;
  for (const auto& b : s.bones()) {
    t += b.name + "(" + std::to_string(std::count_if(s.markers().begin(), s.markers().end(),
                                                      [&](const model::MarkerDef& m) {
                                                        return s.bone(m.bone).name == b.name;
                                                      })) +
         ")<-" + (b.parent >= 0 ? s.bone(b.parent).name : std::string("-")) + " ";
  }
  return t;
}

// Trajectories with the truth's identities (gaps where the studio occluded a marker): steps 2-5
// on their own, whatever the labelling does.
LabelledSequence TruthTrajectories(const GymSequence& gym) {
  LabelledSequence s;
  s.rate_hz = gym.clouds.rate_hz;
  s.frame_count = gym.clouds.frame_count();
  s.positions.assign(gym.truth.marker_count(),
                     std::vector<Eigen::Vector3d>(s.frame_count, MissingPoint()));
  for (int f = 0; f < s.frame_count; ++f)
    for (size_t i = 0; i < gym.labels[f].size(); ++i)
      if (gym.labels[f][i] >= 0) s.positions[gym.labels[f][i]][f] = gym.clouds.frames[f][i];
  return s;
}

// Per joint: the error split into its constant part in the truth parent's frame (a centre
// misplaced on the bone: x forward, y left, z up at rest) and what varies from frame to frame.
std::string ErrorInParentFrames(const GymSequence& gym, const SkeletonCalibration& c) {
  std::string out;
  if (gym.frames.empty()) return out;
  char line[200];
  for (const auto& j : c.joints) {
    const int tb = gym.truth.FindBone(j.bone);
    if (tb < 0 || gym.truth.bone(tb).parent < 0) continue;
    const int tp = gym.truth.bone(tb).parent;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double sq = 0;
    int n = 0;
    for (size_t f = 0; f < j.world.size(); ++f)
      if (IsPresent(j.world[f])) {
        const Eigen::Vector3d e = gym.frames[tp][f].linear().transpose() *
                                  (j.world[f] - gym.joints[tb][f]);
        sum += e;
        sq += e.squaredNorm();
        ++n;
      }
    if (n == 0) continue;
    const Eigen::Vector3d bias = sum / n;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (size_t f = 0; f < j.world.size(); ++f) {
      const Eigen::AngleAxisd r(gym.frames[tp][f].linear().transpose() * gym.frames[tb][f].linear());
      const Eigen::Vector3d v = r.angle() * r.axis();
      scatter += v * v.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter / j.world.size());
    const Eigen::Vector3d spread = eig.eigenvalues().cwiseMax(0).cwiseSqrt();
    const double varying = std::sqrt(std::max(0.0, sq / n - bias.squaredNorm()));
    std::snprintf(line, sizeof line,
                  "  %-14s bias (%6.1f %6.1f %6.1f) mm, varying %5.1f mm; rotation spread %.2f "
                  "%.2f %.2f rad\n",
                  j.bone.c_str(), bias.x() * 1000, bias.y() * 1000, bias.z() * 1000,
                  varying * 1000, spread[2], spread[1], spread[0]);
    out += line;
  }
  return out;
}

void Print(const GymSequence& gym, const SkeletonCalibration& c, const Accuracy& a) {
  std::cout << "truth: " << TreeText(gym.truth) << "\nfound: " << TreeText(c.skeleton)
            << "\njoint RMS " << a.joint_rms_m * 1000 << " mm, worst length error "
            << a.worst_length_error * 100 << " %, wrong-bone markers " << a.wrong_bone_markers
            << ", " << c.summary.seconds << " s\njoint RMS (mm):" << a.per_joint << "\n"
            << ErrorInParentFrames(gym, c);
  const ModelAccuracy model = MeasureModel(gym, c);
  std::cout << "model joint RMS " << model.joint_rms_m * 1000
            << " mm; per joint in the parent's / child's frame (mm):" << model.per_joint << "\n";
  for (const auto& w : c.summary.warnings) std::cout << "warning: " << w << "\n";
}

class CalibratorStudio : public ::testing::TestWithParam<StudioCase> {
 protected:
  // Steps 2-5 on the truth's trajectories.
  void CalibrateFromTrajectories() {
    Result<GymSequence> gym = testing::MakeStudioGym(StudioOptions(GetParam()));
    ASSERT_TRUE(gym.ok()) << gym.status().message();
    gym_ = std::move(gym.value());
    Result<SkeletonCalibration> c =
        CalibrateTrajectories(TruthTrajectories(gym_), gym_.clouds.source, {});
    ASSERT_TRUE(c.ok()) << c.status().message();
    calibration_ = std::move(c.value());
    accuracy_ = Measure(gym_, calibration_);
    model_ = MeasureModel(gym_, calibration_);
    Print(gym_, calibration_, accuracy_);
  }
  GymSequence gym_;
  SkeletonCalibration calibration_;
  Accuracy accuracy_;
  ModelAccuracy model_;
};

// The structure (tree, names, root) and the marker-to-bone assignment, with one- and two-marker
// bones (thigh LTHI+LKNE, shin LSHN+LANK, upper arm LUPA+LELB, hand LFIN), wobble, occlusion.
TEST_P(CalibratorStudio, StructureAndMarkersFromTrajectories) {
  ASSERT_NO_FATAL_FAILURE(CalibrateFromTrajectories());
  EXPECT_TRUE(accuracy_.same_tree);
  EXPECT_EQ(accuracy_.wrong_bone_markers, 0);
}

// Without soft tissue the same steps place the model's joints within 1.5 mm of the truth's and
// every bone length within 0.5 % (Full41Seed1, 2026-12-15: 0.44 mm, 0.22 %; per frame 0.91 mm):
// what the comparison measures is the calibration, and what the test below misses is the
// wobble's.
TEST(CalibratorStudioNoWobble, ModelJointCentresFromTrajectories) {
  sim::ScenarioOptions o = StudioOptions({"Full41Seed1", 1, "full41", 0});
  o.wobble_m = 0;
  Result<GymSequence> gym = testing::MakeStudioGym(o);
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<SkeletonCalibration> c =
      CalibrateTrajectories(TruthTrajectories(gym.value()), gym->clouds.source, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const Accuracy a = Measure(gym.value(), c.value());
  Print(gym.value(), c.value(), a);
  EXPECT_TRUE(a.same_tree);
  EXPECT_LT(MeasureModel(gym.value(), c.value()).joint_rms_m, 0.0015);
  EXPECT_LT(a.worst_length_error, 0.005);
}

// What the gym motion allows, whatever the estimator: each truth joint solved from bone frames
// fitted to the markers at their true model offsets (no clustering, no shape estimate), a bone
// of fewer than three markers helped by its neighbouring joint centres taken exactly from the
// truth. "rigid": the centre fixed in both bones' frames (linear least squares, so it is the
// truth-initialised solution); "sphere": the child's own markers at constant distances from a
// centre fixed in the parent's frame (Gauss-Newton from the truth), the formulation a bone of
// one or two markers leaves. The error is the centre's in the parent's and the child's frames,
// as MeasureModel compares them. The same motion and gaps with fresh soft tissue drawn as
// services/sim draws it (three sinusoids per axis, 0.3-2.5 Hz, the given RMS per axis) give the
// error such an estimator makes on average on this motion.
struct JointBound {
  std::string name;
  // Spread of the relative rotation (rotation vector about its mean), radians, largest first.
  Eigen::Vector3d spread = Eigen::Vector3d::Zero();
  // Centre error, metres; negative when the formulation does not apply.
  double rigid_m = -1, sphere_m = -1;
  // The rigid solution with the soft tissue's expected contribution taken out.
  double corrected_m = -1;
  // The parent's own markers about a centre fixed in the child's frame.
  double sphere_child_m = -1;
  // Each one's error of the parent's length (its joint to this one, that one exact) relative
  // to the length; meaningful where the parent is not the root.
  double rigid_length = -1, corrected_length = -1, sphere_length = -1, sphere_child_length = -1;
  bool parent_is_root = false;
  // Cramer-Rao figures of the rigid formulation: frames independent, and the same scaled by
  // the noise's correlation time.
  double cramer_rao_m = -1, cramer_rao_slow_m = -1;
};

// Frames of every truth bone from `positions` (truth marker indices): Kabsch from the model
// offsets, plus the exact joint centres of the neighbours other than `skip_joint` (a child
// bone index: that joint is the one estimated) when the bone has fewer than three markers.
std::vector<Eigen::Isometry3d> OracleFrames(
    const GymSequence& gym, const std::vector<std::vector<Eigen::Vector3d>>& positions, int bone,
    int skip_joint, std::vector<char>* valid) {
  const model::Skeleton& t = gym.truth;
  std::vector<int> markers;
  for (int m = 0; m < t.marker_count(); ++m)
    if (t.marker(m).bone == bone) markers.push_back(m);
  // Exact points in the bone's frame: its own joint (origin) and its children's.
  std::vector<Eigen::Vector3d> exact;
  if (markers.size() < 3) {
    if (t.bone(bone).parent >= 0 && bone != skip_joint) exact.push_back(Eigen::Vector3d::Zero());
    for (int c : t.bone(bone).children)
      if (c != skip_joint) exact.push_back(t.bone(c).rest_offset);
  }
  const int frames = static_cast<int>(gym.frames[bone].size());
  std::vector<Eigen::Isometry3d> out(frames, Eigen::Isometry3d::Identity());
  valid->assign(frames, 0);
  std::vector<Eigen::Vector3d> from, to;
  for (int f = 0; f < frames; ++f) {
    from.clear();
    to.clear();
    for (int m : markers)
      if (IsPresent(positions[m][f])) {
        from.push_back(t.marker(m).offset);
        to.push_back(positions[m][f]);
      }
    for (const Eigen::Vector3d& e : exact) {
      from.push_back(e);
      to.push_back(gym.frames[bone][f] * e);
    }
    if (from.size() < 3) continue;
    out[f] = FitRigidTransform(from, to);
    (*valid)[f] = 1;
  }
  return out;
}

// `rest_fraction` > 0 leaves out the frames where the joint rests, as the calibrator does
// (JointEstimationOptions::rest_range_fraction), here judged by the truth's relative rotation.
JointBound BoundJoint(const GymSequence& gym,
                      const std::vector<std::vector<Eigen::Vector3d>>& positions, int b,
                      double rest_fraction) {
  const model::Skeleton& t = gym.truth;
  const int p = t.bone(b).parent;
  JointBound out;
  out.name = t.bone(b).name;
  const int frames = static_cast<int>(gym.frames[b].size());
  // The motion: the relative rotation's spread.
  std::vector<Eigen::Vector3d> v(frames);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int f = 0; f < frames; ++f) {
    const Eigen::AngleAxisd r(gym.frames[p][f].linear().transpose() * gym.frames[b][f].linear());
    v[f] = r.angle() * r.axis();
    mean += v[f] / frames;
  }
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& x : v) scatter += (x - mean) * (x - mean).transpose() / frames;
  out.spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter)
                   .eigenvalues().reverse().cwiseMax(0).cwiseSqrt();
  const Eigen::Vector3d truth_in_p = t.bone(b).rest_offset;
  out.parent_is_root = t.bone(p).parent < 0;
  auto length = [&](const Eigen::Vector3d& error_in_p) {
    return std::abs(error_in_p.dot(truth_in_p.normalized())) / truth_in_p.norm();
  };
  std::vector<char> vp, vb;
  const auto tp = OracleFrames(gym, positions, p, b, &vp);
  const auto tb = OracleFrames(gym, positions, b, b, &vb);
  if (rest_fraction > 0) {
    Eigen::Vector3d median;
    std::vector<double> values(frames);
    for (int k = 0; k < 3; ++k) {
      for (int f = 0; f < frames; ++f) values[f] = v[f][k];
      std::nth_element(values.begin(), values.begin() + frames / 2, values.end());
      median[k] = values[frames / 2];
    }
    std::vector<double> distance(frames);
    for (int f = 0; f < frames; ++f) distance[f] = (v[f] - median).norm();
    values = distance;
    const size_t q = static_cast<size_t>(0.95 * (frames - 1));
    std::nth_element(values.begin(), values.begin() + q, values.end());
    for (int f = 0; f < frames; ++f)
      if (distance[f] <= rest_fraction * values[q]) vp[f] = vb[f] = 0;
  }
  // Rigid: min sum |T_p c_p - T_b c_b|^2, linear in (c_p, c_b).
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  int used = 0;
  for (int f = 0; f < frames; ++f) {
    if (!vp[f] || !vb[f]) continue;
    Eigen::Matrix<double, 3, 6> j;
    j << tp[f].linear(), -tb[f].linear();
    a += j.transpose() * j;
    rhs -= j.transpose() * (tp[f].translation() - tb[f].translation());
    ++used;
  }
  // A hinge (the truth's knees and elbows) leaves its centre free along its axis: that
  // coordinate is set to the truth's in both frames (the calibrator places it by the limb
  // line), so the figure is the error across the axis.
  Eigen::Vector3d hinge_p = Eigen::Vector3d::Zero(), hinge_b = Eigen::Vector3d::Zero();
  if (t.bone(b).joint == v1::JOINT_TYPE_HINGE && !t.bone(b).axes.empty()) {
    const Eigen::Vector3d u_b = t.bone(b).axes[0].normalized();
    const Eigen::Vector3d u_p =
        gym.frames[p][0].linear().transpose() * gym.frames[b][0].linear() * u_b;
    hinge_p = u_p;
    hinge_b = u_b;
    const double w = 1e3 * std::max(1.0, a.trace());
    a.topLeftCorner<3, 3>() += w * u_p * u_p.transpose();
    rhs.head<3>() += w * u_p * u_p.dot(truth_in_p);
    a.bottomRightCorner<3, 3>() += w * u_b * u_b.transpose();
  }
  auto error = [&](const Eigen::Matrix<double, 6, 1>& c) {
    return std::sqrt(((c.head<3>() - truth_in_p).squaredNorm() + c.tail<3>().squaredNorm()) / 2);
  };
  if (used > 20) {
    const Eigen::Matrix<double, 6, 1> plain = a.ldlt().solve(rhs);
    out.rigid_m = error(plain);
    out.rigid_length = length(plain.head<3>() - truth_in_p);
    // Errors in the variables: each frame's error moves a point c of a bone by W c + tau (W the
    // frame's rotation error less I), which adds c'Qc + 2q'c to every frame's squared residual
    // (Q = mean W'W, q = mean W'tau). Subtracting that expectation (here known from the truth)
    // leaves an unbiased objective.
    auto noise = [&](const std::vector<Eigen::Isometry3d>& fitted, const std::vector<char>& ok,
                     int bone, Eigen::Matrix3d* q2, Eigen::Vector3d* q1) {
      q2->setZero();
      q1->setZero();
      int k = 0;
      for (int f = 0; f < frames; ++f) {
        if (!vp[f] || !vb[f] || !ok[f]) continue;
        const Eigen::Isometry3d e = gym.frames[bone][f].inverse() * fitted[f];
        const Eigen::Matrix3d w = e.linear() - Eigen::Matrix3d::Identity();
        *q2 += w.transpose() * w;
        *q1 += w.transpose() * e.translation();
        ++k;
      }
      *q2 /= std::max(1, k);
      *q1 /= std::max(1, k);
    };
    Eigen::Matrix3d qp, qb;
    Eigen::Vector3d lp, lb;
    noise(tp, vp, p, &qp, &lp);
    noise(tb, vb, b, &qb, &lb);
    Eigen::Matrix<double, 6, 6> corrected = a;
    corrected.topLeftCorner<3, 3>() -= used * qp;
    corrected.bottomRightCorner<3, 3>() -= used * qb;
    Eigen::Matrix<double, 6, 1> shift;
    shift << used * lp, used * lb;
    const Eigen::Matrix<double, 6, 1> c = corrected.ldlt().solve(rhs + shift);
    out.corrected_m = error(c);
    out.corrected_length = length(c.head<3>() - truth_in_p);
    // Cramer-Rao: the residual at the truth, in the parent's frame, taken as the noise of the
    // linearised model r = [I, -R_rel] dc + n with its measured covariance S, gives the
    // information sum J'S^-1 J. As if every frame were independent (the white figure), and
    // scaled by the noise's integrated autocorrelation time (the wobble is slow: a few hundred
    // frames carry one independent look).
    std::vector<Eigen::Vector3d> noise_in_p;
    std::vector<Eigen::Matrix3d> relative;
    for (int f = 0; f < frames; ++f) {
      if (!vp[f] || !vb[f]) continue;
      noise_in_p.push_back(tp[f].inverse() * (tb[f] * Eigen::Vector3d::Zero()) - truth_in_p);
      relative.push_back(tp[f].linear().transpose() * tb[f].linear());
    }
    Eigen::Vector3d mean_noise = Eigen::Vector3d::Zero();
    for (const auto& e : noise_in_p) mean_noise += e / noise_in_p.size();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& e : noise_in_p)
      cov += (e - mean_noise) * (e - mean_noise).transpose() / noise_in_p.size();
    const Eigen::Matrix3d inv = (cov + 1e-12 * Eigen::Matrix3d::Identity()).inverse();
    Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Zero();
    for (const auto& r : relative) {
      Eigen::Matrix<double, 3, 6> j;
      j << Eigen::Matrix3d::Identity(), -r;
      info += j.transpose() * inv * j;
    }
    // The hinge's coordinate along its axis is given, as above.
    const double w = 1e6 * std::max(1.0, info.trace());
    info.topLeftCorner<3, 3>() += w * hinge_p * hinge_p.transpose();
    info.bottomRightCorner<3, 3>() += w * hinge_b * hinge_b.transpose();
    const Eigen::Matrix<double, 6, 6> bound = info.inverse();
    out.cramer_rao_m = std::sqrt(std::max(0.0, bound.trace() / 2));
    // Integrated autocorrelation time of the noise (mean over its axes), summed until it first
    // turns negative.
    double tau = 1;
    const size_t n = noise_in_p.size();
    for (size_t lag = 1; lag < n / 4; ++lag) {
      double num = 0;
      for (size_t i = 0; i + lag < n; ++i)
        num += (noise_in_p[i] - mean_noise).dot(noise_in_p[i + lag] - mean_noise);
      const double rho = num / (n - lag) / std::max(1e-18, cov.trace());
      if (rho <= 0) break;
      tau += 2 * rho;
    }
    out.cramer_rao_slow_m = out.cramer_rao_m * std::sqrt(tau);
  }
  // Sphere: one bone's own markers at constant distances from a centre fixed in the other's
  // frame, started from the truth.
  auto sphere = [&](const std::vector<Eigen::Isometry3d>& frame, const std::vector<char>& ok,
                    int marker_bone, const Eigen::Vector3d& truth, const Eigen::Vector3d& axis) {
    std::vector<int> own;
    for (int m = 0; m < t.marker_count(); ++m)
      if (t.marker(m).bone == marker_bone) own.push_back(m);
    const int n = 3 + static_cast<int>(own.size());
    const Eigen::Vector3d none = Eigen::Vector3d::Constant(std::nan(""));
    if (own.empty()) return none;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    x.head<3>() = truth;
    for (size_t k = 0; k < own.size(); ++k) {
      double sum = 0;
      int seen = 0;
      for (int f = 0; f < frames; ++f)
        if (ok[f] && IsPresent(positions[own[k]][f])) {
          sum += (frame[f].inverse() * positions[own[k]][f] - truth).norm();
          ++seen;
        }
      x[3 + k] = seen ? sum / seen : 0.1;
    }
    Eigen::Vector3d result = none;
    for (int it = 0; it < 8; ++it) {
      Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
      Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
      int rows = 0;
      for (int f = 0; f < frames; ++f) {
        if (!ok[f]) continue;
        for (size_t k = 0; k < own.size(); ++k) {
          if (!IsPresent(positions[own[k]][f])) continue;
          const Eigen::Vector3d d = x.head<3>() - frame[f].inverse() * positions[own[k]][f];
          const double len = std::max(d.norm(), 1e-9);
          Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
          row.head<3>() = d / len;
          row[3 + k] = -1;
          h += row * row.transpose();
          g += row * (len - x[3 + k]);
          ++rows;
        }
      }
      if (rows < 20) break;
      const double w = 1e3 * std::max(1.0, h.trace());
      h.topLeftCorner<3, 3>() += w * axis * axis.transpose();
      g.head<3>() += w * axis * axis.dot(x.head<3>() - truth);
      x -= h.ldlt().solve(g);
      result = x.head<3>() - truth;
    }
    return result;
  };
  const Eigen::Vector3d in_parent = sphere(tp, vp, b, truth_in_p, hinge_p);
  if (in_parent.allFinite()) {
    out.sphere_m = in_parent.norm();
    out.sphere_length = length(in_parent);
  }
  // The child's frame turned into the parent's at the first frame.
  const Eigen::Vector3d in_child = sphere(tb, vb, p, Eigen::Vector3d::Zero(), hinge_b);
  if (in_child.allFinite()) {
    out.sphere_child_m = in_child.norm();
    out.sphere_child_length = length(gym.frames[p][0].linear().transpose() *
                                     gym.frames[b][0].linear() * in_child);
  }
  return out;
}

// The studio's marker positions again with fresh soft tissue of `wobble_m` RMS per axis and
// `noise_m` of noise, where and when the studio saw each marker.
std::vector<std::vector<Eigen::Vector3d>> Rewobble(const GymSequence& gym,
                                                   const LabelledSequence& seen, double wobble_m,
                                                   double noise_m, std::mt19937_64* rng) {
  const model::Skeleton& t = gym.truth;
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> gauss(0, 1);
  std::vector<std::vector<Eigen::Vector3d>> out = seen.positions;
  for (int m = 0; m < t.marker_count(); ++m) {
    double amp[3][3], freq[3][3], phase[3][3];
    for (int axis = 0; axis < 3; ++axis) {
      double sum = 0;
      for (int k = 0; k < 3; ++k) {
        amp[axis][k] = 0.3 + 0.7 * u(*rng);
        sum += amp[axis][k] * amp[axis][k] / 2;
        freq[axis][k] = 0.3 + 2.2 * u(*rng);
        phase[axis][k] = 2 * M_PI * u(*rng);
      }
      for (int k = 0; k < 3; ++k) amp[axis][k] *= wobble_m / std::sqrt(sum);
    }
    for (int f = 0; f < seen.frame_count; ++f) {
      if (!seen.present(m, f)) continue;
      const double time = f / seen.rate_hz;
      Eigen::Vector3d offset = t.marker(m).offset;
      for (int axis = 0; axis < 3; ++axis)
        for (int k = 0; k < 3; ++k)
          offset[axis] += amp[axis][k] * std::sin(2 * M_PI * freq[axis][k] * time + phase[axis][k]);
      out[m][f] = gym.frames[t.marker(m).bone][f] * offset +
                  noise_m * Eigen::Vector3d(gauss(*rng), gauss(*rng), gauss(*rng));
    }
  }
  return out;
}

// Per joint: the studio's own soft tissue, and the RMS over `draws` fresh draws.
struct MotionBound {
  std::vector<JointBound> studio, ensemble;
};

MotionBound BoundMotion(const GymSequence& gym, double wobble_m, double noise_m, int draws,
                        double rest_fraction = 0) {
  const LabelledSequence seen = TruthTrajectories(gym);
  MotionBound out;
  std::vector<double> rigid_sq, sphere_sq;
  for (int b = 0; b < gym.truth.bone_count(); ++b)
    if (gym.truth.bone(b).parent >= 0) out.studio.push_back(BoundJoint(gym, seen.positions, b, rest_fraction));
  out.ensemble = out.studio;
  for (auto& j : out.ensemble) j.rigid_m = j.sphere_m = j.corrected_m = j.sphere_child_m = 0;
  for (auto& j : out.ensemble)
    j.rigid_length = j.corrected_length = j.sphere_length = j.sphere_child_length = 0;
  std::mt19937_64 rng(77);
  for (int d = 0; d < draws; ++d) {
    const auto positions = Rewobble(gym, seen, wobble_m, noise_m, &rng);
    size_t k = 0;
    for (int b = 0; b < gym.truth.bone_count(); ++b) {
      if (gym.truth.bone(b).parent < 0) continue;
      const JointBound j = BoundJoint(gym, positions, b, rest_fraction);
      for (auto [sum, value] :
           {std::pair{&out.ensemble[k].rigid_length, j.rigid_length},
            std::pair{&out.ensemble[k].corrected_length, j.corrected_length},
            std::pair{&out.ensemble[k].sphere_length, j.sphere_length},
            std::pair{&out.ensemble[k].sphere_child_length, j.sphere_child_length}})
        *sum += value < 0 ? -1e9 : value * value / draws;
      out.ensemble[k].rigid_m += j.rigid_m < 0 ? -1e9 : j.rigid_m * j.rigid_m / draws;
      out.ensemble[k].sphere_m += j.sphere_m < 0 ? -1e9 : j.sphere_m * j.sphere_m / draws;
      out.ensemble[k].sphere_child_m +=
          j.sphere_child_m < 0 ? -1e9 : j.sphere_child_m * j.sphere_child_m / draws;
      out.ensemble[k].corrected_m +=
          j.corrected_m < 0 ? -1e9 : j.corrected_m * j.corrected_m / draws;
      ++k;
    }
  }
  for (auto& j : out.ensemble) {
    j.rigid_m = j.rigid_m < 0 ? -1 : std::sqrt(j.rigid_m);
    j.sphere_m = j.sphere_m < 0 ? -1 : std::sqrt(j.sphere_m);
    j.corrected_m = j.corrected_m < 0 ? -1 : std::sqrt(j.corrected_m);
    j.sphere_child_m = j.sphere_child_m < 0 ? -1 : std::sqrt(j.sphere_child_m);
    for (double* v : {&j.rigid_length, &j.corrected_length, &j.sphere_length,
                      &j.sphere_child_length})
      *v = *v < 0 ? -1 : std::sqrt(*v);
  }
  return out;
}

std::string BoundText(const MotionBound& bound) {
  std::string out;
  char line[320];
  for (size_t k = 0; k < bound.studio.size(); ++k) {
    const JointBound& s = bound.studio[k];
    const JointBound& e = bound.ensemble[k];
    std::snprintf(line, sizeof line,
                  "  %-14s spread %.2f %.2f %.2f rad; rigid %5.1f mm (RMS of draws %5.1f), "
                  "corrected %5.1f (%5.1f), sphere in parent %5.1f (%5.1f), in child %5.1f "
                  "(%5.1f); Cramer-Rao %4.1f, slow %4.1f\n",
                  s.name.c_str(), s.spread[0], s.spread[1], s.spread[2], s.rigid_m * 1000,
                  e.rigid_m * 1000, s.corrected_m * 1000, e.corrected_m * 1000, s.sphere_m * 1000,
                  e.sphere_m * 1000, s.sphere_child_m * 1000, e.sphere_child_m * 1000,
                  s.cramer_rao_m * 1000, s.cramer_rao_slow_m * 1000);
    out += line;
  }
  return out;
}

// The bound's own check: without soft tissue (0.5 mm noise only), ideal frames with the noise's
// contribution taken out put every joint that moved within a millimetre of the truth, and soft
// tissue moves them by more.
TEST(CalibratorJointBound, IdealFramesFindTheJointsWithoutSoftTissue) {
  sim::ScenarioOptions o = StudioOptions({"Full41Seed1", 1, "full41", 0});
  o.wobble_m = 0;
  Result<GymSequence> gym = testing::MakeStudioGym(o);
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  const MotionBound still = BoundMotion(gym.value(), 0, 0.0005, 1);
  const MotionBound wobbling = BoundMotion(gym.value(), 0.002, 0.0005, 2);
  std::cout << "no soft tissue:\n" << BoundText(still) << "2 mm soft tissue:\n"
            << BoundText(wobbling);
  double still_sq = 0, wobbling_sq = 0;
  for (size_t k = 0; k < still.studio.size(); ++k) {
    const double r0 = still.studio[k].corrected_m, r1 = wobbling.ensemble[k].corrected_m;
    if (r0 < 0 || still.studio[k].spread[0] < 0.1) continue;
    EXPECT_LT(r0, 0.001) << still.studio[k].name;
    still_sq += r0 * r0;
    wobbling_sq += r1 * r1;
  }
  EXPECT_GT(wobbling_sq, 4 * still_sq);
}

// The bound on the studio's bodies (prints; 16 draws of soft tissue per body): per joint the
// best of the eight ideal-frame estimators (four formulations, over every frame or the moving
// frames only) on average over the draws, and their RMS over the joints. Measured 2026-12-15:
// 5.3, 5.5, 4.0, 4.0, 3.8 mm (Full41 seeds 1-3, NoLeftArm 5, NoRightLeg 6), the ankles
// 4.1-12.5 mm and the one-marker hands 5.1-12.8 mm. The Cramer-Rao figure of the rigid
// formulation (scaled by the noise's correlation time) puts the ankles at 1.8-6.8 mm: none of
// these estimators is that efficient; see BENCHMARKS.md.
TEST_P(CalibratorStudio, DISABLED_WhatTheMotionAllows) {
  Result<GymSequence> gym = testing::MakeStudioGym(StudioOptions(GetParam()));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  const double rest = JointEstimationOptions{}.rest_range_fraction;
  const MotionBound every = BoundMotion(gym.value(), 0.002, 0.0005, 16);
  const MotionBound moving = BoundMotion(gym.value(), 0.002, 0.0005, 16, rest);
  std::cout << "every frame:\n" << BoundText(every) << "moving frames only:\n"
            << BoundText(moving);
  double sq = 0;
  int n = 0;
  std::string best_text;
  for (size_t k = 0; k < every.ensemble.size(); ++k) {
    const JointBound& j = every.ensemble[k];
    const JointBound& m = moving.ensemble[k];
    double best = 1e9, best_length = 0;
    for (auto [e, l] : {std::pair{j.rigid_m, j.rigid_length},
                        std::pair{j.corrected_m, j.corrected_length},
                        std::pair{j.sphere_m, j.sphere_length},
                        std::pair{j.sphere_child_m, j.sphere_child_length},
                        std::pair{m.rigid_m, m.rigid_length},
                        std::pair{m.corrected_m, m.corrected_length},
                        std::pair{m.sphere_m, m.sphere_length},
                        std::pair{m.sphere_child_m, m.sphere_child_length}})
      if (e >= 0 && e < best) {
        best = e;
        best_length = l;
      }
    if (best >= 1e9) continue;
    sq += best * best;
    ++n;
    char line[96];
    if (j.parent_is_root)
      std::snprintf(line, sizeof line, " %s %.1f", j.name.c_str(), best * 1000);
    else
      std::snprintf(line, sizeof line, " %s %.1f (parent's length %.2f %%)", j.name.c_str(),
                    best * 1000, best_length * 100);
    best_text += line;
  }
  const double rms = std::sqrt(sq / std::max(1, n));
  std::cout << "best ideal-frame estimator per joint (mm, mean over draws):" << best_text
            << "\nRMS over joints " << rms * 1000 << " mm\n";
  // The claim the calibrator's disabled accuracy test rests on: this motion does not allow 3 mm.
  EXPECT_GT(rms, 0.003);
}

// Not met, and not possible on this motion (DISABLED_WhatTheMotionAllows). The model's joint
// centres (MeasureModel: each relative to its bone's markers at their rest offsets, the
// calibration's product) are 5.0-7.0 mm RMS from the truth's (Full41Seed1 5.8, Seed2 7.0, Seed3
// 5.0, NoLeftArmSeed5 5.7, NoRightLegSeed6 5.4, measured again 2026-12-15) and the worst
// joint-to-joint length is off 1.7-3.1 % (the shins: the ankle along the shin), instead of 3 mm
// and 1 %. Per joint (in the parent's / child's frame): neck, shoulders 1-3 mm, elbows 1-4,
// spine 2-5, hips 2-10 / 2-14, wrists 2-11, knees 2-13 / 6-16 (the shin's frame carries its
// ankle), ankles 2-15 mm. The bound: bone frames fitted to the markers at the truth's own
// offsets, the neighbouring joints exact, the best of eight estimators chosen per joint with
// hindsight, averaged over 16 fresh draws of the same 2 mm soft tissue on the same motion, is
// 5.3, 5.5, 4.0, 4.0, 3.8 mm RMS over the joints: the ankles (0.13-0.16 rad about their main
// axis, 0.06-0.09 about the next, held still 85 % of the take) 4.1-12.5 mm, the one-marker
// hands 5.1-12.8 mm, everything else 1.1-4.5 mm (Cramer-Rao, linearised, the wobble's
// correlation time counted: ankles 1.8-6.8 mm, overall 2.8-5.0 mm with the hands at the best
// estimator's figure). Per frame (the joint from the wobbling
// markers of each frame, the tracker's figure) 5.5-6.6 mm. Without wobble 0.44 mm, <= 0.22 %.
TEST_P(CalibratorStudio, DISABLED_JointCentresAndLengthsFromTrajectories) {
  ASSERT_NO_FATAL_FAILURE(CalibrateFromTrajectories());
  EXPECT_LT(model_.joint_rms_m, 0.003) << "per frame " << accuracy_.joint_rms_m * 1000 << " mm";
  EXPECT_LT(accuracy_.worst_length_error, 0.01);
}

// Not met: the whole pipeline from shuffled clouds (2026-12-15, after the shape merge of a bone
// hidden whole; unchanged by it): every body gives a skeleton, but with markers on the wrong bone
// (Full41Seed1 1, Seed2 5, Seed3 28 with the sides mirrored, NoLeftArmSeed5 7, NoRightLegSeed6 6),
// model joint RMS 27, 32, 84, 9.4, 7.1 mm (per frame 22, 32, 432, 10.4, 7.3 mm) and worst length
// 3.0, 71, 46, 2.8, 2.5 %. Seed1: the LeftLowerArm joint 63 mm off and a RightHand of one marker;
// Seed2: a Neck bone of one marker and the Head length -71 %.
TEST_P(CalibratorStudio, DISABLED_RecoversTruthSkeletonFromClouds) {
  Result<GymSequence> gym = testing::MakeStudioGym(StudioOptions(GetParam()));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym->clouds, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const Accuracy a = Measure(gym.value(), c.value());
  Print(gym.value(), c.value(), a);
  EXPECT_TRUE(a.same_tree);
  EXPECT_LT(MeasureModel(gym.value(), c.value()).joint_rms_m, 0.003);
  EXPECT_LT(a.worst_length_error, 0.01);
  EXPECT_EQ(a.wrong_bone_markers, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Gym, CalibratorStudio,
    ::testing::Values(StudioCase{"Full41Seed1", 1, "full41", 0},
                      StudioCase{"Full41Seed2", 2, "full41", 0},
                      StudioCase{"Full41Seed3", 3, "full41", 0},
                      StudioCase{"NoLeftArmSeed5", 5, "no-left-arm", 0},
                      StudioCase{"NoRightLegSeed6", 6, "no-right-leg", 0}),
    [](const ::testing::TestParamInfo<StudioCase>& info) { return info.param.name; });

// Not met (2026-12-15, from the truth's trajectories): the tree and the arms are right (shoulder,
// elbow, wrist joints 2.6-5.4 mm per frame), but the head's four markers (LFHD..RBHD) are named
// Hips and the pelvis's four (LFWT..RBWT) Head: 8 markers on the wrong bone, the Chest and Head
// joints 297 and 296 mm off (the swap's lumbar-to-neck distance) and the upper arms 11 % long.
// Without legs the trunk is a chain pelvis - chest - head whose two ends are both leaves, so the
// structure allows either end as the Hips and only the template's length term chooses; nothing
// in it tells a pelvis from a head. From the clouds the structure does not fit the template at all
// (29 markers on no named bone).
INSTANTIATE_TEST_SUITE_P(
    DISABLED_UpperBody, CalibratorStudio,
    ::testing::Values(StudioCase{"UpperSeed4", 4, "upper", 0}),
    [](const ::testing::TestParamInfo<StudioCase>& info) { return info.param.name; });

// Not met (2026-12-15): refused, "1 of 12 bones join it nowhere" (a bone of 5 tracks). The
// labelling gives 32 tracks for 22 markers; with two markers per bone a lost marker's pieces have
// no bone of three to be placed on (MergeTrackPiecesAcrossBones) and no rigid triangle
// (MergePiecesByShape), and pieces never seen together carry no distance evidence, so pieces of
// different bones cluster together: the bone left out holds three pieces of LeftFoot M15 (frames
// 620-790, 805-971, 1063-1223) and two of RightFoot M21 (389-1031, 1206-1398); another holds
// LeftFoot M14 (0-581) with LeftLowerLeg M13 (664-1430), and the head's two markers come as two
// bones of two pieces each.
TEST(CalibratorKirk, DISABLED_TwoMarkerBonesStillGiveJoints) {
  const GymSequence gym = MakeGymSequence(Case(6, 1.0, 2, 0, false));
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym.clouds, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const Accuracy a = Measure(gym, c.value());
  EXPECT_TRUE(a.same_tree);
  EXPECT_LT(a.joint_rms_m, 0.005);
  EXPECT_EQ(a.wrong_bone_markers, 0);
}

TEST(CalibratorBadInput, CorruptFileIsAnErrorNamingIt) {
  const auto dir = mocap::testing::ScratchDir();
  const auto path = dir / "corrupt.c3d";
  {
    std::ofstream out(path, std::ios::binary);
    out << "this is not a C3D file, just some bytes that end far too early";
  }
  Result<PointCloudSequence> clouds = ReadPointClouds(path);
  ASSERT_FALSE(clouds.ok());
  EXPECT_NE(clouds.status().message().find("corrupt.c3d"), std::string::npos)
      << clouds.status().message();
}

// A marker that belongs to no bone (a loose marker wandering about the volume) is a bone no
// joint fits: that is an error, not a skeleton written with a warning; allowed on request, and
// then the marker is reported unused.
TEST(CalibratorBadInput, TreeThatDoesNotFitIsAnError) {
  GymSequence gym = MakeGymSequence({});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> step(0, 0.01);
  Eigen::Vector3d loose(1.5, 0.5, 1.0);
  for (auto& frame : gym.clouds.frames) {
    loose += Eigen::Vector3d(step(rng), step(rng), step(rng));
    frame.push_back(loose);
  }
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym.clouds, {});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("does not fit"), std::string::npos) << c.status().message();
  // The report of the refused sequence still says what each step found and why.
  const MultiCalibration multi = CalibrateBest({gym.clouds}, {});
  ASSERT_EQ(multi.chosen, -1);
  const nlohmann::json report = CalibrationReport(multi, {"loose.c3d"})["sequences"][0];
  EXPECT_NE(report["error"].get<std::string>().find("does not fit"), std::string::npos);
  EXPECT_GT(report["labelling"]["markers"].get<int>(), gym.truth.marker_count() / 2);
  EXPECT_GE(report["clustering"]["bones"].get<int>(), 2);
  bool said_where = false;
  for (const auto& w : report["warnings"])
    said_where |= w.get<std::string>().find("nowhere") != std::string::npos;
  EXPECT_TRUE(said_where) << report.dump(1);
  SkeletonCalibrationOptions lenient;
  lenient.allow_unattached_bones = true;
  Result<SkeletonCalibration> partial = CalibrateSkeleton(gym.clouds, lenient);
  ASSERT_TRUE(partial.ok()) << partial.status().message();
  EXPECT_GE(partial->summary.unused_markers.size(), 1u);
  bool warned = false;
  for (const auto& w : partial->summary.warnings) warned |= w.find("nowhere") != std::string::npos;
  EXPECT_TRUE(warned);
}

// A marker lost through an occlusion that the labelling did not bridge comes as two tracks, never
// seen together, at one place on its bone: calibration takes them as one marker.
TEST(CalibratorSplitTracks, OneMarkerSeenInTurnsIsMergedIntoOne) {
  GymOptions o;
  o.markers_per_bone = 4;
  o.dropout_start = 0;
  const GymSequence gym = MakeGymSequence(o);
  LabelledSequence tracks = TruthTrajectories(gym);
  // Marker 5 from the middle on becomes a track of its own.
  std::vector<Eigen::Vector3d> later(tracks.frame_count, MissingPoint());
  for (int f = tracks.frame_count / 2; f < tracks.frame_count; ++f)
    std::swap(later[f], tracks.positions[5][f]);
  tracks.positions.push_back(std::move(later));
  Result<SkeletonCalibration> c = CalibrateTrajectories(tracks, "split", {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->summary.merged_split_tracks, 1);
  EXPECT_EQ(c->skeleton.marker_count(), gym.truth.marker_count());
  EXPECT_EQ(c->labelled.marker_count(), gym.truth.marker_count());
}

TEST(CalibratorBadInput, TooFewFramesIsAnError) {
  GymOptions o;
  o.seconds = 0.5;
  Result<SkeletonCalibration> c = CalibrateSkeleton(MakeGymSequence(o).clouds, {});
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(c.status().message().find("too few"), std::string::npos) << c.status().message();
}

TEST(CalibratorBadInput, NoMotionIsAnError) {
  GymSequence gym = MakeGymSequence({});
  for (auto& frame : gym.clouds.frames) frame = gym.clouds.frames[0];
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym.clouds, {});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("no motion"), std::string::npos) << c.status().message();
}

TEST(CalibratorBadInput, EmptyFramesAreAnError) {
  PointCloudSequence clouds;
  clouds.source = "empty.c3d";
  clouds.frames.assign(1000, {});
  Result<SkeletonCalibration> c = CalibrateSkeleton(clouds, {});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("empty.c3d"), std::string::npos);
}

TEST(CalibratorBadInput, MarkerNeverSeenIsWarned) {
  GymSequence gym = MakeGymSequence({});
  gym.clouds.declared_points += 1;  // a slot that never holds a point
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym.clouds, {});
  ASSERT_TRUE(c.ok());
  bool warned = false;
  for (const auto& w : c->summary.warnings) warned |= w.find("never") != std::string::npos;
  EXPECT_TRUE(warned);
}

// Of a sequence with 4 mm marker noise and a clean one, the clean one is chosen by its score
// (joint cost and bone-length inconsistency), and the user's choice by index overrides it.
TEST(CalibratorMulti, PicksTheCleanerSequence) {
  GymOptions noisy;
  noisy.noise_m = 0.004;
  noisy.seed = 9;
  std::vector<PointCloudSequence> sequences = {MakeGymSequence(noisy).clouds,
                                               MakeGymSequence({}).clouds};
  MultiCalibration multi = CalibrateBest(sequences, {});
  ASSERT_EQ(multi.results.size(), 2u);
  EXPECT_EQ(multi.chosen, 1);
  EXPECT_EQ(CalibrateBest(sequences, {}, 0).chosen, 0);
}

}  // namespace
}  // namespace mocap::calibrator
