// What the studio's gym motion allows for joint centres under soft tissue, whatever the
// estimator: the bound the calibrator's accuracy test (calibrator_test.cc,
// DISABLED_JointCentresAndLengthsFromTrajectories) is read against. See BENCHMARKS.md.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/joint_estimation.h"
#include "tests/unit/calibrator/studio_cases.h"
#include "tests/unit/calibrator/synthetic_gym.h"

namespace mocap::calibrator {
namespace {

using testing::GymSequence;
using testing::StudioCase;
using testing::StudioOptions;
using testing::TruthTrajectories;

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
    if (gym.truth.bone(b).parent >= 0)
      out.studio.push_back(BoundJoint(gym, seen.positions, b, rest_fraction));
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

class StudioJointBound : public ::testing::TestWithParam<StudioCase> {};

// The bound on the studio's bodies (prints; 16 draws of soft tissue per body): per joint the
// best of the eight ideal-frame estimators (four formulations, over every frame or the moving
// frames only) on average over the draws, and their RMS over the joints. Measured 2026-12-15:
// 5.3, 5.5, 4.0, 4.0, 3.8 mm (Full41 seeds 1-3, NoLeftArm 5, NoRightLeg 6), the ankles
// 4.1-12.5 mm and the one-marker hands 5.1-12.8 mm. The Cramer-Rao figure of the rigid
// formulation (scaled by the noise's correlation time) puts the ankles at 1.8-6.8 mm: none of
// these estimators is that efficient; see BENCHMARKS.md.
TEST_P(StudioJointBound, DISABLED_WhatTheMotionAllows) {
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

INSTANTIATE_TEST_SUITE_P(
    Gym, StudioJointBound, ::testing::ValuesIn(testing::kGymStudioCases),
    [](const ::testing::TestParamInfo<StudioCase>& info) { return info.param.name; });

}  // namespace
}  // namespace mocap::calibrator
