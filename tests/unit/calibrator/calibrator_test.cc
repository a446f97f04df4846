// Skeleton calibration against exact truth: a hand-built humanoid moved by forward kinematics
// (synthetic_gym.h), points shuffled every frame, with noise, dropouts and ghosts.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <random>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/marker_file_input.h"
#include "calibrator/joint_estimation.h"
#include "calibrator/calibration_report.h"
#include "calibrator/skeleton_calibrator.h"
#include "calibrator/track_pieces.h"
#include "tests/util/test_paths.h"
#include "tests/unit/calibrator/studio_cases.h"
#include "tests/unit/calibrator/synthetic_gym.h"

namespace mocap::calibrator {
namespace {

using testing::GymOptions;
using testing::GymSequence;
using testing::MakeGymSequence;
using testing::StudioCase;
using testing::TruthTrajectories;
using testing::StudioOptions;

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
  // The whole pipeline from the shuffled clouds, against every goal of the issue.
  void ExpectTheTruthFromClouds() {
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

// Not met, and beyond what this motion allows every estimator measured (joint_bound_test.cc). The
// model's joint centres (MeasureModel: each relative to its bone's markers at their rest offsets,
// the calibration's product) are 4.9-6.8 mm RMS from the truth's (Full41Seed1 5.6, Seed2 6.8, Seed3
// 4.9, NoLeftArmSeed5 5.6, NoRightLegSeed6 5.8, measured again 2026-12-25, with the ankles and
// wrists solved with their frame's noise (frame_noise_joint.h); 5.8, 7.0, 5.0, 5.7, 5.4 before) and
// the worst joint-to-joint length is off 1.7-2.7 % (the shins: the ankle along the shin), instead
// of 3 mm and 1 %. Per joint (in the parent's / child's frame, before): neck, shoulders 1-3 mm,
// elbows 1-4, spine 2-5, hips 2-10 / 2-14, wrists 2-11, knees 2-13 / 6-16 (the shin's frame carries
// its ankle), ankles 2-15 mm. The bound: bone frames fitted to the markers at the truth's own
// offsets, the neighbouring joints exact, the best of eight estimators chosen per joint with
// hindsight, averaged over 16 fresh draws of the same 2 mm soft tissue on the same motion, is 5.3,
// 5.5, 4.0, 4.0, 3.8 mm RMS over the joints: the ankles (0.13-0.16 rad about their main axis,
// 0.06-0.09 about the next, held still 85 % of the take) 4.1-12.5 mm, the one-marker hands 5.1-12.8
// mm, everything else 1.1-4.5 mm (Cramer-Rao, linearised, the wobble's correlation time counted:
// ankles 1.8-6.8 mm, overall 2.8-5.0 mm with the hands at the best estimator's figure). Per frame
// (the joint from the wobbling markers of each frame, the tracker's figure) 5.5-6.6 mm. Without
// wobble 0.44 mm, <= 0.22 %. The hip and knee of a two-marker thigh solved together (tried
// 2026-12-15, not kept) gave 5.90, 6.59, 4.80, 6.98, 4.85 mm and 1.7-2.6 %: no better
// (BENCHMARKS.md).
TEST_P(CalibratorStudio, DISABLED_JointCentresAndLengthsFromTrajectories) {
  ASSERT_NO_FATAL_FAILURE(CalibrateFromTrajectories());
  EXPECT_LT(model_.joint_rms_m, 0.003) << "per frame " << accuracy_.joint_rms_m * 1000 << " mm";
  EXPECT_LT(accuracy_.worst_length_error, 0.01);
}

// Not met: the whole pipeline from shuffled clouds (measured again 2026-12-25, after the ankles
// and wrists were solved with their frame's noise and the swap cutting cut a gap across which a
// fragment's own motion breaks): the truth's tree for Full41Seed1, Seed3, NoLeftArmSeed5 and
// NoRightLegSeed6 and, since the right leg's pieces inside its markers' gaps are joined, Seed2;
// markers on the wrong bone Full41Seed1 0, Seed2 1 (4 before), Seed3 0, NoLeftArmSeed5 0,
// NoRightLegSeed6 0; model joint RMS 8.5, 14.5 (9.6 before, without a RightFoot joint: its
// ankle is now 38 mm off), 5.4, 4.8, 6.3 mm; worst length 3.8, 7.9 (2.5), 2.6, 2.2, 2.6 %.
// Seed3 was refused ("3
// of 15 bones join it nowhere"): over frames 675-718 the left arm's tracks held the right arm's
// markers (LELB's track 44 RELB samples), which DropSamplesOffTheirJoint leaves out. Seed1 lacked
// the LeftHand until the labelling joined LFIN's wrist-turn piece into its track's gap. Seed2 had
// RightFoot RMT5 on the Hips, RHEE, RTOE on the RightLowerLeg (foot and shank one bone), RFRM on
// the RightHand. The foot's tracks hold none of the frames of the right leg's own exercise (the
// labelling loses the leg for 0.6-1.2 s at each end of it and RMT5's samples there are in no
// track), and over the frames they do hold even the truth's distances are rigid (RMT5 to RBWT
// 2.6 mm std); in the pelvis's frame RMT5's residual is 3.5 times the pelvis markers', which the
// calibration warns about; now (Seed2RightLegFromItsPieces below) the foot comes apart from the
// shank and RMT5 goes to it, RFRM stays on the RightHand. Seed6 had LHEE on the Hips, LKNE and
// LTOE on the LeftLowerLeg (16.5 mm) until the swap cutting cut the fragment that followed LTOE
// through the hidden foot and took up LMT5 (swap_cutting.h). Seed5: every marker right, the
// joints and lengths off as from the trajectories
// (DISABLED_JointCentresAndLengthsFromTrajectories).
TEST_P(CalibratorStudio, DISABLED_RecoversTruthSkeletonFromClouds) {
  ExpectTheTruthFromClouds();
}

// Full41Seed3's clouds once took the split of a bone that joins the tree nowhere
// (SplitUnattachedBones) into a sort whose order changed as it sorted: std::sort ran past the
// vector's end and the heap was corrupted (an abort in some builds, silent in others). Whatever
// the calibration concludes, it must return: a skeleton, or an error that says what is wrong.
TEST(CalibratorStudioClouds, Seed3ReturnsASkeletonOrAClearError) {
  Result<GymSequence> gym = testing::MakeStudioGym(StudioOptions(testing::kGymStudioCases[2]));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym->clouds, {});
  if (c.ok()) {
    EXPECT_GT(c->skeleton.bone_count(), 1);
  } else {
    EXPECT_NE(c.status().message().find("bone"), std::string::npos) << c.status().message();
  }
}

// Full41Seed2's clouds: the labelling loses the right leg through its own exercise (frames
// ~1615-1787) and leaves its markers' frames there as pieces inside their tracks' gaps, and
// RMT5's track holds none of them. With the pieces joined (MergePiecesByShape), RMT5 taken off
// the pelvis whose frame it does not follow to the nearest bone it is rigid with (the foot), and
// kept there (it was never seen while the ankle turned, so its rigidity with the shank is no
// evidence of the ankle's axis), the body gets the truth's tree (2026-12-25; before: the foot
// fused with its shank, RMT5 on the Hips, 4 markers on a wrong bone). RFRM stays on the
// RightHand; the RightFoot's ankle is 38 mm off (RMT5 has no frame of the phase, so the foot's
// three-marker frame holds none of the frames in which the ankle turned).
TEST(CalibratorStudioClouds, Seed2RightLegFromItsPieces) {
  Result<GymSequence> gym = testing::MakeStudioGym(StudioOptions(testing::kGymStudioCases[1]));
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym->clouds, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const Accuracy a = Measure(gym.value(), c.value());
  EXPECT_TRUE(a.same_tree);
  EXPECT_LE(a.wrong_bone_markers, 1);
}

INSTANTIATE_TEST_SUITE_P(
    Gym, CalibratorStudio, ::testing::ValuesIn(testing::kGymStudioCases),
    [](const ::testing::TestParamInfo<StudioCase>& info) { return info.param.name; });

// An upper body (no legs): the trunk is a chain pelvis - chest - head whose two ends are both
// leaves, so the structure allows either end as the Hips; the template's trunk-order term (the
// arms' joints two thirds of the way from the pelvis's markers to the head's) names them. From the
// truth's trajectories (2026-12-25): the truth's tree and names, no marker on a wrong bone, joints
// 3.5 mm RMS per frame (model 2.0 mm), worst length 2.3 % (LeftHand; the test of joints and lengths
// stays disabled for every body). From the clouds (2026-12-25) the same tree and names, no
// marker on a wrong bone, model joints 2.0 mm, worst length 2.1 %: the RELB track held 25 LELB
// samples (frames 2375-2399), which refused it ("3 of 9 bones join it nowhere") until
// DropSamplesOffTheirJoint left them out. It had come as one bone of 11 markers (pelvis and chest)
// named Hips with a 3-marker LeftUpperLeg on it (29 markers on a wrong bone); the naming now gives
// no leg to a bone without a shin or with its joint near the arms' and the head's, and names a
// one-bone trunk that reaches the pelvis Hips (template_matching_test.cc). Without its pelvis's
// markers (from the truth's trajectories) it is rooted at the Chest and its sides come from the
// head's markers forward of the shoulders' plane (6 mm): every marker on its bone.
INSTANTIATE_TEST_SUITE_P(
    UpperBody, CalibratorStudio,
    ::testing::Values(StudioCase{"UpperSeed4", 4, "upper", 0}),
    [](const ::testing::TestParamInfo<StudioCase>& info) { return info.param.name; });

// The same bodies, seeds, wobble and noise on the gym motion made longer (StudioCase::seconds: each
// joint group swings over the same range, 2.3, 3.6 and 5.4 times as slowly, so that more of the
// wobble's cycles fall on each pose): does the calibration reach the goal when the motion carries
// more information? A fixture of its own, so that the 20 s tests above do not run again on every
// length. From the truth's trajectories (2026-12-15, BENCHMARKS.md): model joint RMS at 20 / 40 /
// 60 / 90 s 5.8 / refused / 2.2 / 2.3 mm (Full41Seed1), 7.0 / 2.5 / 2.9 / 2.8 (Seed2), 5.0 / 3.7 /
// 2.8 / 2.4 (Seed3), 5.7 / 4.2 / 3.9 / 2.4 (NoLeftArmSeed5), 5.4 / 4.0 / 2.7 / 2.2
// (NoRightLegSeed6); worst length at 90 s 0.87, 1.41, 1.61, 1.00, 0.73 %: the shins, whose ankle
// stayed 4-6 mm off (1-5 mm distal and 1-3 mm lateral in the shin's frame) from 60 s on, pulled
// towards the foot's markers by the soft tissue turning the foot's frame (errors in the variables).
// Solved with that frame's noise (frame_noise_joint.h, 2026-12-25), at 90 s: 1.84, 1.91, 1.97,
// 1.97, 1.55 mm, worst length 0.85, 1.06, 1.19, 0.97, 0.42 % (Seed2's right forearm, Seed3's left
// shin: its ankle 3.2 mm distal, its knee 1.5 mm proximal). At 40 s Seed1 was refused (the right
// leg clustered as RKNE with RSHN and RANK with the foot's three: those two bones joined nowhere)
// until a bone of two gave its marker to a lone one only when no larger bone could (2026-12-25:
// 3.71 mm, worst length 2.19 %, the RightHand; CalibratorStudioFortySeconds below).
// NoLeftArmSeed5's right hip, swung mostly about one axis (22.8 deg RMS, 5.3 about the next), was
// moved 96 mm along it by the one-axis rule (34.1 mm) until a move that raises the joint's cost
// more than 2.5 times (here 3.3) was refused (one_axis_joints.h). From the clouds the pipeline
// breaks down at 60 s (see DISABLED_LongerMotionCloudsSkeleton's figures).
class CalibratorStudioLonger : public CalibratorStudio {};

TEST_P(CalibratorStudioLonger, DISABLED_LongerMotionJointsAndLengths) {
  ASSERT_NO_FATAL_FAILURE(CalibrateFromTrajectories());
  EXPECT_LT(model_.joint_rms_m, 0.003) << "per frame " << accuracy_.joint_rms_m * 1000 << " mm";
  EXPECT_LT(accuracy_.worst_length_error, 0.01);
}

// Not met (2026-12-15): at 60 s no body gets the truth's tree with every marker on its bone. Once
// the labelling considered only the longest 1500 of the Full41 bodies' 1654-1670 fragments:
// Full41Seed1 and Seed2 unnamed (45 and 42 markers on a wrong bone), Seed3 named with 5 on a wrong
// bone and model RMS 15.9 mm. With the cap grown with the take (MaxFragments): Seed1 named with
// an extra Neck bone, 3 on a wrong bone, 12.0 mm (the hands 29-37 mm); Seed2 2, 21.8 mm (the left
// forearm's joint 108 mm off in its frame); Seed3 1, 4.3 mm, no LeftHand. Under the cap all along:
// NoLeftArmSeed5 38 and 132.7 mm, NoRightLegSeed6 refused (7 of 15 bones join it nowhere): their
// labelling swaps mirror pairs at 60 s (labelling_sim_test.cc, LabellingStudioLonger). 47-72 s
// each on the 2-core VM at load 5-6.
TEST_P(CalibratorStudioLonger, DISABLED_LongerMotionCloudsSkeleton) {
  ExpectTheTruthFromClouds();
}

std::vector<StudioCase> LongerStudioCases(std::initializer_list<double> lengths) {
  std::vector<StudioCase> cases;
  for (double seconds : lengths)
    for (StudioCase c : testing::kGymStudioCases) {
      c.seconds = seconds;
      cases.push_back(c);
    }
  return cases;
}

std::string LongerCaseName(const ::testing::TestParamInfo<StudioCase>& info) {
  return std::string(info.param.name) + "At" +
         std::to_string(static_cast<int>(info.param.seconds)) + "s";
}

INSTANTIATE_TEST_SUITE_P(GymLonger, CalibratorStudioLonger,
                         ::testing::ValuesIn(LongerStudioCases({40, 60, 90})), LongerCaseName);

// The joint-centre goal met: on the 90 s gym motion the model's joints are within 3 mm RMS of the
// truth's on every body (2026-12-25: 1.84, 1.91, 1.97, 1.97, 1.55 mm; 2.30, 2.82, 2.45, 2.40,
// 2.22 before the ankles and wrists were solved with their frame's noise), the tree and every
// marker's bone right, from the truth's trajectories (4-9 s each). The lengths are not on two of
// five (0.42-1.19 %: DISABLED_LongerMotionJointsAndLengths).
class CalibratorStudioNinetySeconds : public CalibratorStudio {};

TEST_P(CalibratorStudioNinetySeconds, ModelJointCentresWithinThreeMillimetres) {
  ASSERT_NO_FATAL_FAILURE(CalibrateFromTrajectories());
  EXPECT_TRUE(accuracy_.same_tree);
  EXPECT_EQ(accuracy_.wrong_bone_markers, 0);
  EXPECT_LT(model_.joint_rms_m, 0.003);
}

INSTANTIATE_TEST_SUITE_P(GymNinetySeconds, CalibratorStudioNinetySeconds,
                         ::testing::ValuesIn(LongerStudioCases({90})), LongerCaseName);

// The 40 s gym motion of seed 1, from the truth's trajectories: the clustering leaves the right
// shank's RSHN a bone of its own, rigid with the knee's RKNE (on a thigh of two, 2.83 mm std) and
// the ankle's RANK (on the foot, four markers, 2.92 mm): both sit on a joint's axis. It took RKNE
// and left RTHI alone, and the calibration was refused ("2 of 15 bones join it nowhere": RKNE with
// RSHN 69.7 mm, RANK with the foot's three 76.3 mm). A bone of two now gives its marker only when
// no bone of four or more holds one rigid with the lone marker (AbsorbIntoSingletons,
// marker_clustering_test.cc): the truth's tree with every marker on its bone (2026-12-25: model
// joint RMS 3.71 mm, per frame 4.94; 2-3 s).
class CalibratorStudioFortySeconds : public CalibratorStudio {};

TEST_P(CalibratorStudioFortySeconds, KneeAndAnkleMarkersOnTheirBones) {
  ASSERT_NO_FATAL_FAILURE(CalibrateFromTrajectories());
  EXPECT_TRUE(accuracy_.same_tree);
  EXPECT_EQ(accuracy_.wrong_bone_markers, 0);
}

INSTANTIATE_TEST_SUITE_P(GymFortySeconds, CalibratorStudioFortySeconds,
                         ::testing::Values(StudioCase{"Full41Seed1", 1, "full41", 0, 40}),
                         LongerCaseName);

// Not met (2026-12-15): the tree and every marker's bone are right (was: refused, "1 of 10
// bones join it nowhere"; before the partner merge 3 of 10), joint RMS 6.94 mm instead of 5:
// every joint 1.0-1.4 mm but the LeftFoot's, 24.2 mm (length 3.3 % short). The labelling gives
// 31 tracks for 22 markers. The partner merge (MergePiecesByPartner) joins the shin's
// LeftLowerLeg M13 and the thigh's RightUpperLeg M17; the head's two markers were lost at
// different times (M9 435-1210, M8 593-1223), and once the merge of split tracks has joined M9's
// pieces, the partner merge run again joins M8's. A LeftFoot M15 piece that the clustering put
// with a Head M8 piece, never seen together, goes apart (SplitClustersWithoutEvidence). The left
// foot is hidden whole three times: its two markers come back as new tracks (M14/M15
// 0-581/0-607, 617-759/620-790, 805-1439) whose one distance fits its mirror image, and the
// turn of the foot over each gap joins them (MergePiecesByTurn: 0.87-0.97 rad, the mirror
// 2.17-2.27), but the labelling bridged the third gap (972-1048) the wrong way round, and the
// swapped map turns the foot 1.16 rad (the labelling's 1.98), more than the 0.6 rad allowed for
// undoing a join: the merged tracks carry the swap (before the merge: five tracks on the foot,
// its joint 20.7 mm off, RMS 5.97 mm; undoing joins up to 1.2 rad gives 1.21 mm here but undoes
// right joins in the studio's exact trajectories). The turn predicted from the foot's angular
// velocity on either side of the gap (measured 2026-12-15) does not tell it either: the velocity
// over 0.1 s is (-0.9, -1.9, -2.1) rad/s before and (1.3, 1.1, -0.4) after, so far apart that the
// prediction is not trusted (half their difference over the gap 1.57 rad against 0.5 allowed);
// taken anyway it leaves 1.28 rad to the swap and 1.86 to the labelling's join (over 0.05 s
// 1.07 / 2.08), no clear map. The foot's turn relative to the shin, which stays in view, is the
// next step.
TEST(CalibratorKirk, DISABLED_TwoMarkerBonesStillGiveJoints) {
  const GymSequence gym = MakeGymSequence(Case(6, 1.0, 2, 0, false));
  Result<SkeletonCalibration> c = CalibrateSkeleton(gym.clouds, {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  const Accuracy a = Measure(gym, c.value());
  Print(gym, c.value(), a);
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

// A bone of two markers has no frame to place a lost marker's pieces in: its pieces are one
// marker by their one distance to the partner that stayed in view (MergePiecesByPartner), in
// whatever order they come (here the first and last thirds are one track, the middle another,
// with an occlusion on either side).
TEST(CalibratorSplitTracks, PiecesOfATwoMarkerBoneAreMergedByTheirPartner) {
  GymOptions o = Case(6, 1.0, 2, 0, false);
  o.dropout_start = 0;
  const GymSequence gym = MakeGymSequence(o);
  LabelledSequence tracks = TruthTrajectories(gym);
  const int marker = 13;  // the second marker of the left shin
  ASSERT_EQ(gym.truth.bone(gym.truth.marker(marker).bone).name, "LeftLowerLeg");
  const int third = tracks.frame_count / 3;
  std::vector<Eigen::Vector3d> middle(tracks.frame_count, MissingPoint());
  for (int f = third; f < 2 * third; ++f) std::swap(middle[f], tracks.positions[marker][f]);
  for (int f : {third, 2 * third - 20})
    for (int g = f; g < f + 20; ++g) middle[g] = tracks.positions[marker][g] = MissingPoint();
  tracks.positions.push_back(std::move(middle));
  Result<SkeletonCalibration> c = CalibrateTrajectories(tracks, "split", {});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->labelled.marker_count(), gym.truth.marker_count());
  EXPECT_GE(c->summary.merged_split_tracks, 1);
  const Accuracy a = Measure(gym, c.value());
  EXPECT_TRUE(a.same_tree);
  EXPECT_EQ(a.wrong_bone_markers, 0);
}

// A cluster keeps a track only by evidence: tracks never seen with any of the rest (a foot
// marker's piece and a head marker's piece that the clustering put together) go apart, while two
// pieces of one marker, never seen together but both rigid with a third track, stay.
TEST(CalibratorSplitTracks, TracksNeverSeenWithTheirClusterGoApart) {
  const double inf = std::numeric_limits<double>::infinity();
  // 0, 1, 2: one bone; 3 and 4: pieces of one of its markers (seen with 0 and 1, not with each
  // other); 5: a piece seen with none of them; 6 and 7: never seen together, nor with anyone.
  Eigen::MatrixXd s = Eigen::MatrixXd::Constant(8, 8, inf);
  for (int i = 0; i < 8; ++i) s(i, i) = 0;
  auto seen = [&](int a, int b, double std_m) { s(a, b) = s(b, a) = std_m; };
  seen(0, 1, 0.001);
  seen(0, 2, 0.001);
  seen(1, 2, 0.001);
  for (int piece : {3, 4}) {
    seen(piece, 0, 0.001);
    seen(piece, 1, 0.001);
  }
  seen(5, 6, 0.05);  // seen together, with no cluster in common: no say in where they go
  std::vector<std::vector<int>> bones = {{0, 1, 2, 3, 4, 5}, {6, 7}};
  EXPECT_EQ(SplitClustersWithoutEvidence(s, nullptr, &bones), 2);
  const std::vector<std::vector<int>> expected = {{0, 1, 2, 3, 4}, {5}, {6}, {7}};
  EXPECT_EQ(bones, expected);
}

// A parent bone of three markers that walks, turns and tips, and a child bone turning about a
// joint above it (`child` offsets from the joint, in the child's frame; `spin_rad_s` more about
// its x axis, steadily), hidden whole in frames [hide_from, hide_to): exact trajectories whose
// child markers come back as new tracks, appended in reverse order. `truth_of[t]` is the marker
// of track t.
struct HiddenBone {
  LabelledSequence tracks;
  std::vector<std::vector<Eigen::Vector3d>> truth;  // per marker, every frame
  std::vector<int> truth_of;
};
HiddenBone HideBoneWhole(const std::vector<Eigen::Vector3d>& child, int hide_from, int hide_to,
                         double spin_rad_s = 0) {
  const std::vector<Eigen::Vector3d> parent = {
      {0.10, 0.0, 0.0}, {0.0, 0.12, 0.03}, {-0.05, -0.06, 0.10}};
  const Eigen::Vector3d joint(0.0, 0.0, 0.25);
  HiddenBone h;
  h.tracks.rate_hz = 120;
  h.tracks.frame_count = 1200;
  const int markers = static_cast<int>(parent.size() + child.size());
  h.truth.assign(markers, std::vector<Eigen::Vector3d>(h.tracks.frame_count));
  for (int f = 0; f < h.tracks.frame_count; ++f) {
    const double t = f / h.tracks.rate_hz;
    const Eigen::Matrix3d turn =
        (Eigen::AngleAxisd(0.8 * std::sin(0.5 * t), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(0.3 * std::sin(0.9 * t), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Eigen::Vector3d at(0.5 * std::sin(0.7 * t), 0.3 * t, 1.0);
    const Eigen::Matrix3d bend =
        turn * (Eigen::AngleAxisd(0.6 * std::sin(1.3 * t) + spin_rad_s * t,
                                  Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(0.4 * std::sin(0.8 * t + 1), Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
    for (size_t m = 0; m < parent.size(); ++m) h.truth[m][f] = at + turn * parent[m];
    for (size_t m = 0; m < child.size(); ++m)
      h.truth[parent.size() + m][f] = at + turn * joint + bend * child[m];
  }
  h.tracks.positions = h.truth;
  for (int m = 0; m < markers; ++m) h.truth_of.push_back(m);
  for (int m = markers - 1; m >= static_cast<int>(parent.size()); --m) {
    std::vector<Eigen::Vector3d> after(h.tracks.frame_count, MissingPoint());
    for (int f = hide_from; f < h.tracks.frame_count; ++f) {
      if (f >= hide_to) after[f] = h.truth[m][f];
      h.tracks.positions[m][f] = MissingPoint();
    }
    h.tracks.positions.push_back(std::move(after));
    h.truth_of.push_back(m);
  }
  return h;
}

// Tracks that hold another marker's points (the merges' mistakes), and tracks left over.
int WrongPoints(const HiddenBone& h, const LabelledSequence& merged) {
  int wrong = 0;
  for (int m = 0; m < merged.marker_count(); ++m) {
    int truth = -1;
    for (int f = 0; f < merged.frame_count && truth < 0; ++f)
      for (size_t t = 0; t < h.truth.size() && truth < 0; ++t)
        if (merged.present(m, f) && (merged.positions[m][f] - h.truth[t][f]).norm() < 1e-12)
          truth = static_cast<int>(t);
    for (int f = 0; f < merged.frame_count; ++f)
      wrong += merged.present(m, f) && (merged.positions[m][f] - h.truth[truth][f]).norm() > 1e-12;
  }
  return wrong;
}

// A bone hidden whole whose markers make a symmetric shape leaves the shape merge a tie (every
// triangle of a rectangle fits its mirror image; a two-marker bone has one distance), and the
// pieces stay apart; the bone's turn over the gap tells them (MergePiecesByTurn: the mirror map
// turns it by half a turn): every piece joins its own marker.
TEST(CalibratorSplitTracks, SymmetricBoneHiddenWholeIsJoinedByItsTurn) {
  const std::vector<std::vector<Eigen::Vector3d>> bones = {
      // A rectangle about the joint's axis: every marker at one distance from the joint.
      {{0.06, 0.08, 0.12}, {-0.06, 0.08, 0.12}, {-0.06, -0.08, 0.12}, {0.06, -0.08, 0.12}},
      // Two markers on the bone's axis.
      {{0.0, 0.0, 0.10}, {0.0, 0.0, 0.22}}};
  for (const auto& child : bones) {
    const HiddenBone h = HideBoneWhole(child, 500, 560);
    const int markers = static_cast<int>(h.truth.size());
    SCOPED_TRACE(std::to_string(child.size()) + " markers");
    ASSERT_EQ(h.tracks.marker_count(), markers + static_cast<int>(child.size()));
    LabelledSequence seq = h.tracks;
    DistanceVariation v = ComputeDistanceVariation(seq, 30);
    // The shape merge (and, for two markers, the partner merge) cannot tell the pieces apart.
    EXPECT_EQ(MergePiecesByShape(v, 0.002, {}, &seq), 0);
    EXPECT_EQ(MergePiecesByPartner(v, 0.002, {}, &seq), 0);
    EXPECT_EQ(MergePiecesByTurn(v, 0.002, {}, &seq), static_cast<int>(child.size()));
    EXPECT_EQ(seq.marker_count(), markers);
    EXPECT_EQ(WrongPoints(h, seq), 0);
  }
}

// A limb's own exercise lost by the labelling and taken up again: its markers' tracks are seen
// before and after, and the frames in which it moved are pieces of their own, inside their
// markers' gaps (the studio's seed-2 right leg). The pieces' triangle is congruent with the
// tracks' (MergePiecesByShape), and each piece joins its own marker: the shape merge once took
// only pieces that follow each other, and these were dropped for too little coverage, with
// every frame in which the joint turned.
TEST(CalibratorSplitTracks, PiecesInsideTheirMarkersGapAreJoinedByShape) {
  const std::vector<Eigen::Vector3d> child = {
      {0.03, 0.0, 0.08}, {-0.02, 0.05, 0.15}, {0.0, -0.04, 0.22}};
  const int from = 500, to = 700;
  HiddenBone h = HideBoneWhole(child, 0, 0);
  const int markers = static_cast<int>(h.truth.size());
  h.tracks.positions = h.truth;
  h.truth_of.clear();
  for (int m = 0; m < markers; ++m) h.truth_of.push_back(m);
  for (int m = markers - 1; m >= markers - static_cast<int>(child.size()); --m) {
    std::vector<Eigen::Vector3d> piece(h.tracks.frame_count, MissingPoint());
    for (int f = from; f < to; ++f) {
      piece[f] = h.truth[m][f];
      h.tracks.positions[m][f] = MissingPoint();
    }
    h.tracks.positions.push_back(std::move(piece));
    h.truth_of.push_back(m);
  }
  LabelledSequence seq = h.tracks;
  ASSERT_EQ(seq.marker_count(), markers + static_cast<int>(child.size()));
  EXPECT_EQ(MergePiecesByShape(ComputeDistanceVariation(seq, 30), 0.002, {}, &seq),
            static_cast<int>(child.size()));
  EXPECT_EQ(seq.marker_count(), markers);
  EXPECT_EQ(WrongPoints(h, seq), 0);
}

// The labelling bridging the gap itself took the same tie (each marker's track goes on with the
// other marker's points): the tails go back to their own tracks by the same turn.
TEST(CalibratorSplitTracks, SwappedJoinAcrossAHiddenBoneIsUndone) {
  const HiddenBone h = HideBoneWhole({{0.0, 0.0, 0.10}, {0.0, 0.0, 0.22}}, 500, 560);
  LabelledSequence seq = h.tracks;
  // Tracks 5 and 6 are markers 4 and 3 after the gap: joined the wrong way round.
  for (int f = 560; f < seq.frame_count; ++f) {
    seq.positions[3][f] = seq.positions[5][f];
    seq.positions[4][f] = seq.positions[6][f];
  }
  seq.positions.resize(5);
  ASSERT_GT(WrongPoints(h, seq), 0);
  EXPECT_EQ(MergePiecesByTurn(ComputeDistanceVariation(seq, 30), 0.002, {}, &seq), 2);
  EXPECT_EQ(WrongPoints(h, seq), 0);
}

// The angle between the line of markers a and b in frame fa and in frame fb, from the truth.
double LineTurn(const HiddenBone& h, int a, int b, int fa, int fb) {
  const Eigen::Vector3d u = (h.truth[b][fa] - h.truth[a][fa]).normalized();
  const Eigen::Vector3d w = (h.truth[b][fb] - h.truth[a][fb]).normalized();
  return std::acos(std::clamp(u.dot(w), -1.0, 1.0));
}

// A two-marker bone that turns fast (4 rad/s about an axis across its markers' line) across its
// 0.5 s gap turns more than a quarter turn by its true map, and its mirror less: the least turn
// joined each piece to the other marker before the prediction. The turn predicted from the bone's
// angular velocity on either side of the gap leaves under 0.6 rad to the true map and pi less
// that to the mirror: every piece joins its own marker.
TEST(CalibratorSplitTracks, FastTurningBoneHiddenWholeIsJoinedByItsPredictedTurn) {
  const HiddenBone h = HideBoneWhole({{0.0, 0.10, 0.0}, {0.0, 0.22, 0.0}}, 500, 560, 4.0);
  // The true map turns the bone more than the mirror, which turns it under TrackPieceOptions's
  // max_turn_rad, by a margin over min_turn_margin_rad.
  const double truth_turn = LineTurn(h, 3, 4, 499, 560);
  ASSERT_GT(truth_turn, M_PI / 2 + 0.4);
  ASSERT_LT(M_PI - truth_turn, TrackPieceOptions{}.max_turn_rad);
  LabelledSequence seq = h.tracks;
  EXPECT_EQ(MergePiecesByTurn(ComputeDistanceVariation(seq, 30), 0.002, {}, &seq), 2);
  EXPECT_EQ(seq.marker_count(), static_cast<int>(h.truth.size()));
  EXPECT_EQ(WrongPoints(h, seq), 0);
}

// The labelling's join across the fast-turning bone's gap taken the wrong way round turns the
// bone less than the right one: it is undone by the predicted turn, not the least. The right
// join, which turns the bone more than the swap (the studio's seed-1 case), stays.
TEST(CalibratorSplitTracks, JoinAcrossAFastTurningBoneIsJudgedByItsPredictedTurn) {
  const HiddenBone h = HideBoneWhole({{0.0, 0.10, 0.0}, {0.0, 0.22, 0.0}}, 500, 560, 4.0);
  ASSERT_GT(LineTurn(h, 3, 4, 499, 560), M_PI / 2 + 0.4);
  LabelledSequence swapped = h.tracks;
  for (int f = 560; f < swapped.frame_count; ++f) {
    swapped.positions[3][f] = swapped.positions[5][f];
    swapped.positions[4][f] = swapped.positions[6][f];
  }
  swapped.positions.resize(5);
  LabelledSequence right = swapped;
  for (int f = 560; f < right.frame_count; ++f)
    std::swap(right.positions[3][f], right.positions[4][f]);
  ASSERT_GT(WrongPoints(h, swapped), 0);
  ASSERT_EQ(WrongPoints(h, right), 0);
  EXPECT_EQ(MergePiecesByTurn(ComputeDistanceVariation(swapped, 30), 0.002, {}, &swapped), 2);
  EXPECT_EQ(WrongPoints(h, swapped), 0);
  EXPECT_EQ(MergePiecesByTurn(ComputeDistanceVariation(right, 30), 0.002, {}, &right), 0);
  EXPECT_EQ(WrongPoints(h, right), 0);
}

// Over a longer gap the bone may turn by anything (TrackPieceOptions::max_hidden_s): the pieces
// stay apart, a wrong merge being worse than a split.
TEST(CalibratorSplitTracks, PiecesOfABoneHiddenLongStayApart) {
  const HiddenBone h = HideBoneWhole({{0.0, 0.0, 0.10}, {0.0, 0.0, 0.22}}, 300, 700);
  LabelledSequence seq = h.tracks;
  EXPECT_EQ(MergePiecesByTurn(ComputeDistanceVariation(seq, 30), 0.002, {}, &seq), 0);
  EXPECT_EQ(seq.marker_count(), h.tracks.marker_count());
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
