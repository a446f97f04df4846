// Skeleton calibration on Plug-in Gait recordings (Vicon Nexus and BTK, PROVENANCE.md of the data
// directory): BTK's functional left-hip trial against the functional hip centres the same
// subject's walk carries and against Plug-in Gait's regression hip, pyCGM's walk against its
// model's joint centres, and CMU 01_01's hips set beside the functional trial's.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "calibrator/marker_file_input.h"
#include "calibrator/skeleton_calibrator.h"
#include "services/formats/c3d.h"
#include "tests/unit/calibrator/real_recordings.h"
#include "tests/util/test_paths.h"

namespace mocap::calibrator {
namespace {

// Plug-in Gait recordings (Vicon Nexus, PROVENANCE.md): the model's computed points (joint
// centres such as LFEP, a functional hip centre LeftHipCenter, segment axes) are stored among the
// markers. They are split off by label here, so that the calibration sees only the markers, and
// kept as the reference the calibrated joint centres are measured against.
struct MarkersAndReference {
  LabelledFile markers;
  std::map<std::string, std::vector<Eigen::Vector3d>> reference;
};

MarkersAndReference SplitComputedPoints(const LabelledFile& file,
                                        const std::set<std::string>& computed) {
  MarkersAndReference out;
  out.markers.sequence.rate_hz = file.sequence.rate_hz;
  out.markers.sequence.frame_count = file.sequence.frame_count;
  for (size_t m = 0; m < file.labels.size(); ++m) {
    const std::vector<Eigen::Vector3d>& trajectory = file.sequence.positions[m];
    bool seen = false;
    for (const auto& p : trajectory) seen |= IsPresent(p);
    if (computed.count(file.labels[m])) {
      out.reference[file.labels[m]] = trajectory;
      continue;
    }
    if (!seen) continue;
    out.markers.labels.push_back(file.labels[m]);
    out.markers.sequence.positions.push_back(trajectory);
  }
  return out;
}

// The markers' clouds, the points of every frame in a pseudo-random order.
PointCloudSequence ShuffledCloudsOf(const LabelledFile& file, const std::string& source,
                                    uint64_t seed) {
  PointCloudSequence clouds;
  clouds.source = source;
  clouds.rate_hz = file.sequence.rate_hz;
  clouds.declared_points = file.sequence.marker_count();
  clouds.frames.resize(file.sequence.frame_count);
  std::mt19937_64 rng(seed);
  for (int f = 0; f < file.sequence.frame_count; ++f) {
    for (int m = 0; m < file.sequence.marker_count(); ++m)
      if (file.sequence.present(m, f)) clouds.frames[f].push_back(file.sequence.positions[m][f]);
    std::shuffle(clouds.frames[f].begin(), clouds.frames[f].end(), rng);
  }
  return clouds;
}

// Per track of a calibration from clouds: the file's label of the marker whose samples it holds
// in most of its frames (the labels only score, the calibration never sees them).
std::vector<std::string> LabelsOfTracks(const SkeletonCalibration& c, const LabelledFile& file) {
  std::vector<std::string> labels;
  for (int t = 0; t < c.labelled.marker_count(); ++t) {
    std::map<int, int> votes;
    for (int f = 0; f < c.labelled.frame_count; f += 10) {
      if (!c.labelled.present(t, f)) continue;
      for (int m = 0; m < file.sequence.marker_count(); ++m)
        if (file.sequence.present(m, f) &&
            (file.sequence.positions[m][f] - c.labelled.positions[t][f]).norm() < 1e-9)
          ++votes[m];
    }
    int best = -1;
    for (const auto& [m, n] : votes)
      if (best < 0 || n > votes[best]) best = m;
    labels.push_back(best >= 0 ? file.labels[best] : "?");
  }
  return labels;
}

// The trajectory of a point from `labels`, or nothing.
const std::vector<Eigen::Vector3d>* Trajectory(const LabelledFile& file, const std::string& label) {
  for (size_t m = 0; m < file.labels.size(); ++m)
    if (file.labels[m] == label) return &file.sequence.positions[m];
  return nullptr;
}

// A calibrated joint centre against a reference one, per frame: the RMS distance, and the mean
// and spread of the difference (ours minus the reference) in the pelvis's anatomical frame
// (Plug-in Gait's: origin between the ASIS, y to the left ASIS, x forward away from the PSIS, z
// up).
struct CentreAgreement {
  int frames = 0;
  double rms_m = 0;
  Eigen::Vector3d bias_m = Eigen::Vector3d::Zero();  // forward, left, up
  Eigen::Vector3d spread_m = Eigen::Vector3d::Zero();
};

// The pelvis's four markers: front left and right, back left and right (Plug-in Gait's ASIS and
// PSIS; CMU's waist markers LFWT, RFWT, LBWT, RBWT stand in for them).
using PelvisMarkers = std::array<const char*, 4>;
constexpr PelvisMarkers kPlugInGaitPelvis = {"LASI", "RASI", "LPSI", "RPSI"};
constexpr PelvisMarkers kCmuWaist = {"LFWT", "RFWT", "LBWT", "RBWT"};

CentreAgreement AgreementInPelvisFrame(const LabelledFile& file,
                                       const std::vector<Eigen::Vector3d>& ours,
                                       const std::vector<Eigen::Vector3d>& reference,
                                       const PelvisMarkers& pelvis = kPlugInGaitPelvis) {
  const auto* lasi = Trajectory(file, pelvis[0]);
  const auto* rasi = Trajectory(file, pelvis[1]);
  const auto* lpsi = Trajectory(file, pelvis[2]);
  const auto* rpsi = Trajectory(file, pelvis[3]);
  CentreAgreement a;
  if (!lasi || !rasi || !lpsi || !rpsi) return a;
  std::vector<Eigen::Vector3d> local;
  double sum2 = 0;
  for (int f = 0; f < file.sequence.frame_count; ++f) {
    if (f >= static_cast<int>(ours.size()) || !IsPresent(ours[f]) || !IsPresent(reference[f]) ||
        !IsPresent((*lasi)[f]) || !IsPresent((*rasi)[f]) || !IsPresent((*lpsi)[f]) ||
        !IsPresent((*rpsi)[f]))
      continue;
    const Eigen::Vector3d origin = ((*lasi)[f] + (*rasi)[f]) / 2;
    const Eigen::Vector3d y = ((*lasi)[f] - (*rasi)[f]).normalized();
    Eigen::Vector3d x = origin - ((*lpsi)[f] + (*rpsi)[f]) / 2;
    x = (x - x.dot(y) * y).normalized();
    Eigen::Matrix3d axes;
    axes << x, y, x.cross(y);
    const Eigen::Vector3d d = ours[f] - reference[f];
    local.push_back(axes.transpose() * d);
    sum2 += d.squaredNorm();
  }
  a.frames = static_cast<int>(local.size());
  if (local.empty()) return a;
  a.rms_m = std::sqrt(sum2 / a.frames);
  for (const auto& d : local) a.bias_m += d / a.frames;
  for (const auto& d : local) a.spread_m += (d - a.bias_m).cwiseAbs2() / a.frames;
  a.spread_m = a.spread_m.cwiseSqrt();
  return a;
}

void PrintAgreement(const std::string& what, const CentreAgreement& a) {
  std::cout << what << ": " << a.frames << " frames, RMS " << a.rms_m * 1000
            << " mm, bias forward / left / up " << (a.bias_m * 1000).transpose()
            << " mm, spread " << (a.spread_m * 1000).transpose() << " mm\n";
}

// The points Plug-in Gait and BTK's functional trials compute (PROVENANCE.md): what the file's
// POINT:ANGLES, FORCES, MOMENTS, POWERS and MODELED_MARKERS list, the model's segment points (origin,
// anterior, lateral and proximal of each segment: PELO, LFEA, ..., its hip centre LFEP, knee LFEO
// and ankle LTIO among them), its display marker "#" and the functional hip centres.
std::set<std::string> PlugInGaitComputedPoints(const std::filesystem::path& path) {
  std::set<std::string> computed = {"#"};
  for (const char* side : {"Left", "Right"})
    for (const char* method : {"", "Gamage", "Score", "NM"})
      computed.insert(std::string(side) + "HipCenter" + method);
  for (const char* segment : {"PEL", "HED", "TRX", "LFE", "RFE", "LTI", "RTI", "LFO", "RFO",
                              "LTO", "RTO", "LCL", "RCL", "LHU", "RHU", "LRA", "RRA", "LHN", "RHN"})
    for (const char* point : {"O", "A", "L", "P"}) computed.insert(std::string(segment) + point);
  formats::C3dReadOptions options;
  options.read_analog = false;
  if (Result<formats::C3dFile> file = formats::ReadC3d(path, options); file.ok())
    for (const char* group : {"ANGLES", "FORCES", "MOMENTS", "POWERS", "MODELED_MARKERS"})
      if (const formats::C3dParameter* p = file->FindParameter("POINT", group))
        for (const std::string& label : p->Strings()) computed.insert(label);
  return computed;
}

// A point's mean place in the pelvis's anatomical frame (AgreementInPelvisFrame's) and its spread
// there; `frames` receives how many frames showed it.
Eigen::Vector3d MeanInPelvisFrame(const LabelledFile& file, const std::vector<Eigen::Vector3d>& point,
                                  Eigen::Vector3d* spread = nullptr, int* frames = nullptr,
                                  const PelvisMarkers& pelvis = kPlugInGaitPelvis) {
  const std::vector<Eigen::Vector3d> origin(point.size(), Eigen::Vector3d::Zero());
  // The agreement with a point fixed at the world's origin is the point itself, but in the
  // pelvis's axes about the world's origin: shift by the pelvis's origin per frame instead.
  std::vector<Eigen::Vector3d> pelvis_origin(point.size(), MissingPoint());
  const auto* lasi = Trajectory(file, pelvis[0]);
  const auto* rasi = Trajectory(file, pelvis[1]);
  for (size_t f = 0; f < point.size() && lasi && rasi; ++f)
    if (IsPresent((*lasi)[f]) && IsPresent((*rasi)[f]))
      pelvis_origin[f] = ((*lasi)[f] + (*rasi)[f]) / 2;
  const CentreAgreement a = AgreementInPelvisFrame(file, point, pelvis_origin, pelvis);
  if (spread) *spread = a.spread_m;
  if (frames) *frames = a.frames;
  return a.bias_m;
}

// The joint of the calibration between the bones holding the markers `a` and `b` (by the
// labels of the calibration's markers), or nullptr.
const JointTrajectory* JointBetween(const SkeletonCalibration& c,
                                    const std::vector<std::string>& labels, const std::string& a,
                                    const std::string& b) {
  std::string bone_a, bone_b;
  for (size_t m = 0; m < labels.size() && m < c.bone_of_marker.size(); ++m) {
    if (c.bone_of_marker[m] < 0) continue;
    if (labels[m] == a) bone_a = c.skeleton.bone(c.bone_of_marker[m]).name;
    if (labels[m] == b) bone_b = c.skeleton.bone(c.bone_of_marker[m]).name;
  }
  for (const auto& j : c.joints)
    if ((j.bone == bone_a && j.parent == bone_b) || (j.bone == bone_b && j.parent == bone_a))
      return &j;
  return nullptr;
}

void PrintInPelvis(const std::string& what, const LabelledFile& file,
                   const std::vector<Eigen::Vector3d>& point) {
  Eigen::Vector3d spread;
  int frames = 0;
  const Eigen::Vector3d mean = MeanInPelvisFrame(file, point, &spread, &frames);
  std::cout << what << " in the pelvis frame (forward, left, up): " << (mean * 1000).transpose()
            << " mm, spread " << (spread * 1000).transpose() << " mm, " << frames << " frames\n";
}

MarkersAndReference ReadPlugInGait(const std::filesystem::path& path) {
  const std::set<std::string> computed = PlugInGaitComputedPoints(path);
  Result<LabelledFile> file = LabelledFromFile(path);
  EXPECT_TRUE(file.ok()) << file.status().message();
  if (!file.ok()) return {};
  return SplitComputedPoints(file.value(), computed);
}

// Mean distance between two joint trajectories over the frames that show both, metres.
double MeanDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double sum = 0;
  int n = 0;
  for (size_t f = 0; f < a.size() && f < b.size(); ++f)
    if (IsPresent(a[f]) && IsPresent(b[f])) {
      sum += (a[f] - b[f]).norm();
      ++n;
    }
  return n ? sum / n : 0;
}

// The functional left-hip trial (BTKData: 1577 frames at 120 Hz, the left leg swung through its
// range of motion, the rest of the body still; Plug-in Gait markers plus five-marker thigh and
// shank clusters), calibrated from its markers' points shuffled in every frame (seed 7), once per
// run, with the default options. Lower body only: the upper body's points, SACR and the medial
// knee and ankle markers hold no samples (the file stores them at the world's origin).
struct FunctionalHipCalibration {
  MarkersAndReference trial;
  SkeletonCalibration calibration;
  std::vector<std::string> labels;  // per calibrated track, to score only
};

const FunctionalHipCalibration* FunctionalLHip(const std::filesystem::path& path) {
  static std::optional<FunctionalHipCalibration> calibrated;
  static bool tried = false;
  if (!tried) {
    tried = true;
    FunctionalHipCalibration out;
    out.trial = ReadPlugInGait(path);
    Result<SkeletonCalibration> c =
        CalibrateSkeleton(ShuffledCloudsOf(out.trial.markers, "FunctionalLHip.c3d", 7), {});
    if (!c.ok()) {
      ADD_FAILURE() << c.status().message();
      return nullptr;
    }
    out.calibration = std::move(c.value());
    PrintSummary(out.calibration);
    out.labels = LabelsOfTracks(out.calibration, out.trial.markers);
    std::cout << TreeWithLabels(out.calibration, out.labels);
    calibrated = std::move(out);
  }
  return calibrated ? &*calibrated : nullptr;
}

// The left hip centre the calibration fits on the functional trial, in the pelvis's anatomical
// frame (AgreementInPelvisFrame's: forward, left, up from between the ASIS), with its spread.
Eigen::Vector3d OurLeftHipInThePelvis(const FunctionalHipCalibration& f, Eigen::Vector3d* spread) {
  const JointTrajectory* hip = JointBetween(f.calibration, f.labels, "LASI", "LF01");
  EXPECT_NE(hip, nullptr) << "no joint between the pelvis and the left thigh cluster";
  if (!hip) return Eigen::Vector3d::Constant(1e3);
  int frames = 0;
  const Eigen::Vector3d mean = MeanInPelvisFrame(f.trial.markers, hip->world, spread, &frames);
  EXPECT_GT(frames, 1500);
  return mean;
}

// Our functional hip against three published functional methods: the trial's walk
// (FunctionalWalk.c3d, the same subject and markers) carries the left hip centre by SCoRE, by
// Gamage and Lasenby's sphere fit and by a third method (LeftHipCenterScore, -Gamage, -NM), each
// a point fixed in the pelvis's anatomical frame (spread 0.8-4 mm there over the walk), which
// makes them comparable across the two trials. Measured (2026-12-15), forward / left / up in that
// frame: ours -65.4, 98.5, -83.7 mm (spread 1.7, 1.6, 1.5 mm over the 1577 frames); SCoRE -64.1,
// 92.0, -74.2 (11.7 mm from ours); Gamage -67.1, 100.7, -79.5 (5.0 mm); NM -71.0, 98.8, -75.1
// (10.3 mm); their mean 7.8 mm from ours, ours 7.4 mm lower. The same from the file's labels.
// Plug-in Gait's own hip centre in those files (LFEP, the same point in the static and the walk:
// a regression from the pelvis's markers, not a fit) is -45.5, 85.7, -94.3: 25.9 mm from ours and
// 15-20 mm below and 19-25 mm in front of all three functional centres.
TEST(CalibratorRealPlugInGait, FunctionalLHipFitsTheHipOfTheFunctionalMethods) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/btk_functional/FunctionalLHip.c3d");
  MOCAP_REQUIRE_REAL_DATA(walk_path, "plugin_gait/btk_functional/FunctionalWalk.c3d");
  const FunctionalHipCalibration* f = FunctionalLHip(path);
  ASSERT_NE(f, nullptr);
  EXPECT_TRUE(f->calibration.summary.unused_markers.empty());
  EXPECT_EQ(f->calibration.skeleton.marker_count(), 36);
  // The four pelvis markers one bone, the thigh cluster another.
  ASSERT_NO_FATAL_FAILURE(ExpectMarkersOnBones(
      f->calibration, f->labels,
      [&] {
        std::map<std::string, std::string> bone_of;
        auto bone = [&](const std::string& label) {
          for (size_t m = 0; m < f->labels.size(); ++m)
            if (f->labels[m] == label && f->calibration.bone_of_marker[m] >= 0)
              return f->calibration.skeleton.bone(f->calibration.bone_of_marker[m]).name;
          return std::string("none");
        };
        for (const char* m : {"RASI", "LPSI", "RPSI"}) bone_of[m] = bone("LASI");
        for (const char* m : {"LF02", "LF03", "LF04", "LF05"}) bone_of[m] = bone("LF01");
        EXPECT_NE(bone("LASI"), bone("LF01"));
        return bone_of;
      }()));
  Eigen::Vector3d spread;
  const Eigen::Vector3d ours = OurLeftHipInThePelvis(*f, &spread);
  PrintInPelvis("ours (functional trial)", f->trial.markers,
                JointBetween(f->calibration, f->labels, "LASI", "LF01")->world);
  EXPECT_LT(spread.maxCoeff(), 0.003);
  const MarkersAndReference walk = ReadPlugInGait(walk_path);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const char* method : {"LeftHipCenterScore", "LeftHipCenterGamage", "LeftHipCenterNM"}) {
    const Eigen::Vector3d theirs = MeanInPelvisFrame(walk.markers, walk.reference.at(method));
    std::cout << method << ": " << (theirs * 1000).transpose() << " mm, "
              << (ours - theirs).norm() * 1000 << " mm from ours\n";
    EXPECT_LT((ours - theirs).norm(), 0.015) << method;
    mean += theirs / 3;
  }
  std::cout << "their mean: " << (ours - mean).norm() * 1000 << " mm from ours, ours - theirs "
            << ((ours - mean) * 1000).transpose() << " mm\n";
  EXPECT_LT((ours - mean).norm(), 0.010);
  // Plug-in Gait's regression hip is elsewhere, below the functional ones.
  const Eigen::Vector3d regression = MeanInPelvisFrame(walk.markers, walk.reference.at("LFEP"));
  std::cout << "LFEP: " << (regression * 1000).transpose() << " mm, " << (ours - regression).norm() * 1000
            << " mm from ours; the functional methods' mean is " << ((mean - regression) * 1000).transpose()
            << " mm from it\n";
  EXPECT_GT(mean.z() - regression.z(), 0.010);
}

// Not met, and not to be: our functional hip is not Plug-in Gait's (LFEP, its regression from the
// pelvis's markers): 25.9 mm apart, ours 19.9 mm behind, 12.8 mm lateral and 10.6 mm higher in
// the pelvis's frame, as the three functional methods are (above).
TEST(CalibratorRealPlugInGait, DISABLED_FunctionalLHipFitsPlugInGaitsRegressionHip) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/btk_functional/FunctionalLHip.c3d");
  MOCAP_REQUIRE_REAL_DATA(static_path, "plugin_gait/btk_functional/FunctionalStatic.c3d");
  const FunctionalHipCalibration* f = FunctionalLHip(path);
  ASSERT_NE(f, nullptr);
  Eigen::Vector3d spread;
  const Eigen::Vector3d ours = OurLeftHipInThePelvis(*f, &spread);
  const MarkersAndReference still = ReadPlugInGait(static_path);
  const Eigen::Vector3d regression = MeanInPelvisFrame(still.markers, still.reference.at("LFEP"));
  std::cout << "ours - LFEP " << ((ours - regression) * 1000).transpose() << " mm\n";
  EXPECT_LT((ours - regression).norm(), 0.010);
}

// Not met: pyCGM's Movement_trial (323 frames, 2.7 s of walking, Plug-in Gait's joint centres in
// the file) from its labels (39 markers and 42 unlabelled pieces; the model's points left out).
// 2.7 s of gait is no range-of-motion trial: the pelvis joins the trunk's bone, the tree has 21
// bones and the structure is not named. Measured (2026-12-15), ours minus Plug-in Gait's, RMS
// over the frames (forward, left, up bias in the pelvis's frame): hips 34.8 mm (9.8, 23.1, 23.9)
// and 55.3 mm (49.3, -21.1, -13.1), knees 83.6 and 80.2 mm (58 and 46 lateral), ankles 41.6
// and 31.3 mm, shoulders (against the humerus's proximal point LHUP / RHUP) 89.7 and 119.3 mm, 81
// and 116 mm low. Hip-knee distances 442 and 382 mm (Plug-in Gait's 423 and 433, Test.vsk's
// UpperLegLength 427.7), knee-ankle 424 and 417 (Plug-in Gait's 351 and 338, LowerLegLength 437.3).
TEST(CalibratorRealPlugInGait, DISABLED_MovementTrialJointCentresMatchPlugInGait) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/pycgm_Test/Movement_trial.c3d");
  const MarkersAndReference movement = ReadPlugInGait(path);
  SkeletonCalibrationOptions options;
  options.allow_unattached_bones = true;
  Result<SkeletonCalibration> c =
      CalibrateTrajectories(movement.markers.sequence, "Movement_trial.c3d", options);
  ASSERT_TRUE(c.ok()) << c.status().message();
  PrintSummary(c.value());
  std::cout << TreeWithLabels(c.value(), movement.markers.labels);
  std::map<std::string, const JointTrajectory*> ours;
  for (const auto& [a, b, r] :
       {std::tuple{"LASI", "LTHI", "LFEP"}, std::tuple{"RASI", "RTHI", "RFEP"},
        std::tuple{"LTHI", "LTIB", "LFEO"}, std::tuple{"RTHI", "RTIB", "RFEO"},
        std::tuple{"LTIB", "LTOE", "LTIO"}, std::tuple{"RTIB", "RTOE", "RTIO"},
        std::tuple{"T10", "LUPA", "LHUP"}, std::tuple{"T10", "RUPA", "RHUP"}}) {
    const JointTrajectory* j = JointBetween(c.value(), movement.markers.labels, a, b);
    EXPECT_NE(j, nullptr) << a << "-" << b;
    if (!j) continue;
    ours[r] = j;
    const CentreAgreement agreement =
        AgreementInPelvisFrame(movement.markers, j->world, movement.reference.at(r));
    PrintAgreement(std::string("ours - ") + r, agreement);
    EXPECT_LT(agreement.rms_m, 0.015) << r;
  }
  for (const auto& [upper, lower, vsk] :
       {std::tuple{"LFEP", "LFEO", 0.4277}, std::tuple{"RFEP", "RFEO", 0.4277},
        std::tuple{"LFEO", "LTIO", 0.4373}, std::tuple{"RFEO", "RTIO", 0.4373}}) {
    if (!ours.count(upper) || !ours.count(lower)) continue;
    std::cout << upper << "-" << lower << ": ours "
              << MeanDistance(ours[upper]->world, ours[lower]->world) * 1000 << " mm, Plug-in Gait's "
              << MeanDistance(movement.reference.at(upper), movement.reference.at(lower)) * 1000
              << " mm, Test.vsk " << vsk * 1000 << " mm\n";
  }
}

// The functional trial's left hip solved alone (joint_estimation.h: SolveJoint on the samples,
// then every frame), in the pelvis's frame of its four markers, from `thigh` (labels) and over the
// frames `keep` allows: how much the centre owes to the thigh's markers and to the motion.
Eigen::Vector3d HipSolvedAlone(const LabelledFile& file, const std::vector<std::string>& thigh,
                               const std::vector<char>& keep, double* cost_m,
                               const PelvisMarkers& pelvis_markers = kPlugInGaitPelvis) {
  LabelledSequence sequence = file.sequence;
  for (int f = 0; f < sequence.frame_count; ++f)
    if (!keep[f])
      for (auto& trajectory : sequence.positions) trajectory[f] = MissingPoint();
  auto indices = [&](const std::vector<std::string>& labels) {
    std::vector<int> out;
    for (const auto& label : labels)
      for (size_t m = 0; m < file.labels.size(); ++m)
        if (file.labels[m] == label) out.push_back(static_cast<int>(m));
    return out;
  };
  const BoneMotion pelvis = EstimateBoneMotion(
      sequence, indices({pelvis_markers.begin(), pelvis_markers.end()}));
  const BoneMotion femur = EstimateBoneMotion(sequence, indices(thigh));
  const JointEstimationOptions options;
  const JointEstimate initial =
      SolveJoint(sequence, pelvis, femur, SampleFrames(sequence, options.sample_frames, options.seed),
                 options);
  const JointEstimate all = SolveJointAllFrames(sequence, pelvis, femur, options, initial);
  *cost_m = all.cost_m;
  return MeanInPelvisFrame(file, all.world, nullptr, nullptr, pelvis_markers);
}

// The frames in which the thigh turned, relative to the pelvis, about one axis only: the rotation
// from the median pose projected off the main axis of the rotation vectors is below `off_axis_rad`
// (the forward jumps of CMU 01_01 swing the hips so, spreads 20 / 4 / 2 degrees).
std::vector<char> OneAxisFrames(const LabelledFile& file, const std::vector<std::string>& thigh,
                                double off_axis_rad, Eigen::Vector3d* spreads) {
  auto motion = [&](const std::vector<std::string>& labels) {
    std::vector<int> idx;
    for (const auto& label : labels)
      for (size_t m = 0; m < file.labels.size(); ++m)
        if (file.labels[m] == label) idx.push_back(static_cast<int>(m));
    return EstimateBoneMotion(file.sequence, idx);
  };
  const BoneMotion pelvis = motion({"LASI", "RASI", "LPSI", "RPSI"});
  const BoneMotion femur = motion(thigh);
  std::vector<Eigen::Matrix3d> relative(file.sequence.frame_count, Eigen::Matrix3d::Zero());
  std::vector<int> frames;
  for (int f = 0; f < file.sequence.frame_count; ++f)
    if (pelvis.valid[f] && femur.valid[f]) {
      relative[f] = pelvis.world_from_local[f].linear().transpose() * femur.world_from_local[f].linear();
      frames.push_back(f);
    }
  std::vector<char> keep(file.sequence.frame_count, 0);
  if (frames.empty()) return keep;
  const Eigen::Matrix3d reference = relative[frames[frames.size() / 2]];
  std::vector<Eigen::Vector3d> vectors;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int f : frames) {
    const Eigen::AngleAxisd aa(reference.transpose() * relative[f]);
    vectors.push_back(aa.angle() * aa.axis());
    mean += vectors.back() / frames.size();
  }
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& v : vectors) covariance += (v - mean) * (v - mean).transpose() / frames.size();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  const Eigen::Vector3d axis = eigen.eigenvectors().col(2);
  std::vector<Eigen::Vector3d> kept;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Eigen::Vector3d d = vectors[i] - mean;
    if ((d - d.dot(axis) * axis).norm() < off_axis_rad) {
      keep[frames[i]] = 1;
      kept.push_back(d);
    }
  }
  Eigen::Matrix3d kc = Eigen::Matrix3d::Zero();
  for (const auto& d : kept) kc += d * d.transpose() / std::max<size_t>(1, kept.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ke(kc);
  *spreads = ke.eigenvalues().reverse().cwiseMax(0).cwiseSqrt();
  return keep;
}

// The frames split at the median of the pelvis markers' per-frame rigid-fit RMS: `rigid` those
// where they keep their shape best, `loose` the others. Returns the median, metres.
double SplitByPelvisShape(const LabelledFile& file, const PelvisMarkers& markers,
                          std::vector<char>* rigid, std::vector<char>* loose) {
  std::vector<int> waist;
  for (const char* label : markers)
    for (size_t m = 0; m < file.labels.size(); ++m)
      if (file.labels[m] == label) waist.push_back(static_cast<int>(m));
  EXPECT_EQ(waist.size(), 4u);
  const BoneMotion pelvis = EstimateBoneMotion(file.sequence, waist);
  std::vector<double> residual(file.sequence.frame_count, -1);
  std::vector<double> sorted;
  for (int f = 0; f < file.sequence.frame_count; ++f) {
    if (!pelvis.valid[f]) continue;
    double sum = 0;
    int n = 0;
    for (size_t k = 0; k < waist.size(); ++k)
      if (file.sequence.present(waist[k], f)) {
        sum += (pelvis.world_from_local[f] * pelvis.shape[k] - file.sequence.positions[waist[k]][f])
                   .squaredNorm();
        ++n;
      }
    residual[f] = std::sqrt(sum / std::max(1, n));
    sorted.push_back(residual[f]);
  }
  rigid->assign(file.sequence.frame_count, 0);
  loose->assign(file.sequence.frame_count, 0);
  if (sorted.empty()) return 0;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (int f = 0; f < file.sequence.frame_count; ++f) {
    (*rigid)[f] = residual[f] >= 0 && residual[f] <= median;
    (*loose)[f] = residual[f] > median;
  }
  return median;
}

// What CMU 01_01 changes, tried on the functional trial: its thighs have two markers (LTHI and
// the knee's) where this one has six, and its forward jumps swing the hips about one axis only
// (spreads 20 / 4 / 2 degrees). Neither raises the hip. Measured (2026-12-15), the left hip in
// the pelvis's frame (forward, left, up, mm) solved alone in the frame of the four pelvis markers:
// every frame, six thigh markers -65.4, 98.5, -83.7 (the calibration's own figure); two markers
// -68.7, 106.6, -90.0. The 328 frames turned within 5 degrees of the main axis (spreads 18.6 /
// 2.9 / 1.4 degrees, like 01_01's hips): six markers -61.6, 91.7, -84.6; two -69.5, 103.6,
// -87.1. Within 3 degrees (166 frames, 21.3 / 1.6 / 1.1): six -61.9, 93.0, -83.8; two -68.7,
// 120.7, -92.9 (22 mm lateral: a centre the data leave free along the axis). The height moves by
// +1 to -9 mm and the six-marker centre by at most 7.9 mm: 01_01's hips, 35 and 19 mm higher than
// 01.asf's and 31 and 26 mm in the waist markers' frame, owe that to neither. Nor does this
// pelvis's shape matter (the frames split at the median of its four markers' rigid-fit RMS,
// 1.4 mm): the rigid half moves the six-marker hip by -3.2, -1.5, -2.7 mm, the loose half by 0.6,
// 1.4, 0.8 (two markers: -5.3, 7.0, -6.1 and -2.7, 8.2, -6.8), where 01_01's waist moves its
// hips 19 and 53 mm (Cmu0101HipsAreLowerWhereTheWaistKeepsItsShape).
TEST(CalibratorRealPlugInGait, FunctionalLHipNeitherTwoThighMarkersNorOneAxisRaiseTheHip) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/btk_functional/FunctionalLHip.c3d");
  const MarkersAndReference trial = ReadPlugInGait(path);
  const LabelledFile& file = trial.markers;
  const std::vector<std::string> cluster = {"LTHI", "LF01", "LF02", "LF03", "LF04", "LF05"};
  const std::vector<std::string> pair = {"LTHI", "LKNE"};
  const std::vector<char> every(file.sequence.frame_count, 1);
  double cost = 0;
  const Eigen::Vector3d full = HipSolvedAlone(file, cluster, every, &cost);
  std::vector<char> rigid, loose;
  const double median = SplitByPelvisShape(file, kPlugInGaitPelvis, &rigid, &loose);
  for (const auto& [name, keep] : {std::pair{"rigid", &rigid}, std::pair{"loose", &loose}})
    for (const auto* thigh : {&cluster, &pair}) {
      const Eigen::Vector3d hip = HipSolvedAlone(file, *thigh, *keep, &cost);
      std::cout << "pelvis fit " << name << " half (median " << median * 1000 << " mm), "
                << thigh->size() << " markers: minus every frame's "
                << ((hip - full) * 1000).transpose() << " mm\n";
      // Unlike 01_01's (19 and 53 mm lower in its rigid half), this pelvis's shape changes
      // nothing that matters.
      EXPECT_LT(std::abs(hip.z() - full.z()), 0.008) << name << ", " << thigh->size();
      if (thigh == &cluster) {
        EXPECT_LT((hip - full).norm(), 0.006) << name;
      }
    }
  for (double off_deg : {1e3, 5.0, 3.0}) {
    Eigen::Vector3d spreads = Eigen::Vector3d::Zero();
    const std::vector<char> keep =
        off_deg > 100 ? every : OneAxisFrames(file, cluster, off_deg * M_PI / 180, &spreads);
    const int kept = static_cast<int>(std::count(keep.begin(), keep.end(), 1));
    std::cout << "frames " << kept;
    if (off_deg < 100)
      std::cout << " (off the main axis < " << off_deg << " deg; spreads "
                << (spreads * 180 / M_PI).transpose() << " deg)";
    std::cout << "\n";
    if (off_deg < 100) {
      EXPECT_GE(kept, 120);
      EXPECT_LT(spreads.y(), 0.3 * spreads.x()) << "not a one-axis motion";
    }
    for (const auto* thigh : {&cluster, &pair}) {
      const Eigen::Vector3d hip = HipSolvedAlone(file, *thigh, keep, &cost);
      std::cout << "  thigh of " << thigh->size() << " markers: hip " << (hip * 1000).transpose()
                << " mm (forward, left, up), " << (hip - full).norm() * 1000
                << " mm from every frame's, cost " << cost * 1000 << " mm\n";
      EXPECT_LT(hip.z() - full.z(), 0.005) << thigh->size() << " markers, " << off_deg;
      if (thigh == &cluster) {
        EXPECT_LT((hip - full).norm(), 0.010) << off_deg;
      }
    }
  }
}

// Mean distance between two markers (by label), metres.
double MeanMarkerDistance(const LabelledFile& file, const char* a, const char* b) {
  const auto* pa = Trajectory(file, a);
  const auto* pb = Trajectory(file, b);
  return pa && pb ? MeanDistance(*pa, *pb) : 0;
}

// 01_01's hips in its waist markers' frame against the functional trial's, both in units of the
// distance between the two front pelvis markers (a subject's size; CMU's front waist markers sit
// near the ASIS). Not met, and not a verdict: measured (2026-12-15, from shuffled clouds), the
// front waist markers 238 mm apart (the functional trial's ASIS 257), 01_01's hips in the waist
// frame (forward, lateral, up) -93, 77, -92 and -88, 112, -100 mm; minus the functional trial's
// scaled to 01_01's size -33, -14, -15 and -27, +21, -23 mm. Relative to its waist markers 01_01's
// hips are lower and further back than the functional trial's are relative to its ASIS, not
// higher; CMU's waist markers are not placed on the ASIS and PSIS, so this bounds nothing better
// than a few centimetres. The left-right asymmetry (77 against 112 mm from the waist's midline)
// is 01_01's own.
TEST(CalibratorRealPlugInGait, DISABLED_Cmu0101HipsWhereTheFunctionalTrialsAre) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject01/01_01.c3d");
  MOCAP_REQUIRE_REAL_DATA(functional_path, "plugin_gait/btk_functional/FunctionalLHip.c3d");
  Result<LabelledFile> file = LabelledFromFile(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  const SkeletonCalibration* c = Cmu0101FromClouds(path);
  ASSERT_NE(c, nullptr);
  const std::vector<std::string> labels = LabelsOfTracks(*c, file.value());
  const double width = MeanMarkerDistance(file.value(), "LFWT", "RFWT");
  const FunctionalHipCalibration* f = FunctionalLHip(functional_path);
  ASSERT_NE(f, nullptr);
  Eigen::Vector3d spread;
  const Eigen::Vector3d functional =
      OurLeftHipInThePelvis(*f, &spread) / MeanMarkerDistance(f->trial.markers, "LASI", "RASI");
  std::cout << "front pelvis markers " << width * 1000 << " mm apart (functional trial "
            << MeanMarkerDistance(f->trial.markers, "LASI", "RASI") * 1000 << ")\n";
  std::cout << "functional trial's left hip / width: " << functional.transpose() << "\n";
  for (const auto& [thigh, sign] : {std::pair{"LTHI", 1.0}, std::pair{"RTHI", -1.0}}) {
    const JointTrajectory* hip = JointBetween(*c, labels, "LFWT", thigh);
    ASSERT_NE(hip, nullptr) << thigh;
    const Eigen::Vector3d mine =
        MeanInPelvisFrame(file.value(), hip->world, &spread, nullptr, kCmuWaist);
    const Eigen::Vector3d scaled(mine.x() / width, sign * mine.y() / width, mine.z() / width);
    std::cout << thigh << " hip in the waist frame " << (mine * 1000).transpose() << " mm (spread "
              << (spread * 1000).transpose() << "), / width " << scaled.transpose()
              << ", minus the functional trial's " << ((scaled - functional) * width * 1000).transpose()
              << " mm at 01_01's size\n";
    EXPECT_LT((scaled - functional).norm() * width, 0.015) << thigh;
  }
}

// 01_01's hips solved alone in its four waist markers' frame (the pelvis piece the calibration
// uses), over the frames where those markers keep their shape best and over those where they keep
// it worst (the per-frame RMS of their rigid fit, split at its median, 2.0 mm): whether the waist
// markers' own motion through the jumps moves the hips. Measured (2026-12-15, forward / left / up
// in the waist frame, mm): every frame left -93.2, 76.8, -92.5 and right -88.0, -111.9, -100.3 (the
// calibration's own); the loose half -95.6, 89.1, -88.4 and -88.3, -112.7, -101.3 (height +4.0 and
// -0.9: the loose frames decide the fit); the rigid half -91.0, 116.4, -111.5 and -69.4, -110.8,
// -153.7: 19 and 53 mm lower. The frames in which the waist keeps its shape put the hips lower, by
// as much as 01_01's excess over 01.asf (35 and 19 mm) or more; that half also holds more of the
// still frames, which fix a centre less well (the left one moved 40 mm along its axis), though the
// solve leaves out the frames near the joint's rest pose in either half (rest_range_fraction).
// Every frame weighted by how well the waist keeps its shape in it (1 / (1 + (fit / typical)^2),
// typical the median fit) puts them 1-5 mm higher, not lower, and with every frame kept in each
// solve (rest_range_fraction 0) the split is the same, -18 and -50 mm (BENCHMARKS.md): the halves
// differ by what each alone determines, not by the waist's shape in their frames.
TEST(CalibratorRealLabelled, Cmu0101HipsAreLowerWhereTheWaistKeepsItsShape) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject01/01_01.c3d");
  Result<LabelledFile> file = LabelledFromFile(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  std::vector<char> every(file->sequence.frame_count, 1), rigid, loose;
  const double median = SplitByPelvisShape(file.value(), kCmuWaist, &rigid, &loose);
  std::cout << "waist fit per frame: median " << median * 1000 << " mm\n";
  Eigen::Vector3d first[2];
  for (const auto& [name, keep] : {std::pair{"every frame", &every}, std::pair{"rigid half", &rigid},
                                   std::pair{"loose half", &loose}}) {
    int side = 0;
    for (const auto& thigh : {std::vector<std::string>{"LTHI", "LKNE"},
                              std::vector<std::string>{"RTHI", "RKNE"}}) {
      double cost = 0;
      const Eigen::Vector3d hip = HipSolvedAlone(file.value(), thigh, *keep, &cost, kCmuWaist);
      if (std::string(name) == "every frame") first[side] = hip;
      std::cout << name << ", " << thigh[0] << ": hip " << (hip * 1000).transpose()
                << " mm (forward, left, up), minus every frame's "
                << ((hip - first[side]) * 1000).transpose() << ", cost " << cost * 1000 << " mm\n";
      if (std::string(name) == "loose half") {
        EXPECT_LT(std::abs(hip.z() - first[side].z()), 0.008) << thigh[0];
      }
      if (std::string(name) == "rigid half") {
        EXPECT_LT(hip.z() - first[side].z(), -0.010) << thigh[0];
      }
      ++side;
    }
  }
}

}  // namespace
}  // namespace mocap::calibrator
