// Where a hinge whose child has no joint of its own sits along its axis (joint_estimation.h,
// PlaceHingeCentres and JointEstimationOptions::place_leaf_hinges), on exact ground truth. The
// data fix only the axis; with every marker of the parent on the lateral side (an upper arm's
// LUPA and LELB, as on CMU 01_01) the fit's prior leaves the centre out towards them. A forearm's
// markers' centroid lies on the limb's long axis, and the line from the shoulder to it crosses
// the axis at the elbow; a foot's does not (its heel lies behind the ankle's axis, its MT5
// marker beside the shank's line), and the ankle is left where the fit put it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/joint_estimation.h"

namespace mocap::calibrator {
namespace {

// A trunk of four markers that turns and travels, a parent limb bone of two lateral markers
// swinging through a ball joint about three axes, and a child of three markers bending about the
// parent's x axis (lateral) through the hinge 0.3 m below the ball joint, by `bend_rad` plus
// `swing_rad` sin(...).
struct LimbScene {
  LabelledSequence sequence;
  std::vector<Eigen::Vector3d> hinge;  // truth per frame
  std::vector<Eigen::Vector3d> axis;   // the hinge axis in the world per frame
  std::vector<BoneMotion> bones;
  int child = 2;
};

LimbScene MakeLimbScene(const std::vector<Eigen::Vector3d>& child_markers, double bend_rad,
                        double swing_rad) {
  LimbScene s;
  const int frames = 720;
  s.sequence.frame_count = frames;
  const std::vector<Eigen::Vector3d> trunk = {{0, 0.1, 0.3}, {0.15, 0.1, 0.2}, {0, -0.1, 0.35},
                                              {-0.1, 0.05, 0}};
  const std::vector<Eigen::Vector3d> parent = {{0.05, 0, -0.15}, {0.045, 0, -0.3}};
  const Eigen::Vector3d ball(0.2, 0, 0.4), hinge(0, 0, -0.3);
  s.sequence.positions.assign(trunk.size() + parent.size() + child_markers.size(),
                              std::vector<Eigen::Vector3d>(frames));
  s.hinge.resize(frames);
  s.axis.resize(frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    const Eigen::Isometry3d world_trunk =
        Eigen::Translation3d(0.3 * std::sin(0.4 * t), 0.2 * t, 1.0) *
        Eigen::AngleAxisd(0.3 * std::sin(0.7 * t), Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d world_parent =
        world_trunk * Eigen::Translation3d(ball) *
        Eigen::AngleAxisd(0.8 * std::sin(1.3 * t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.5 * std::sin(0.9 * t + 1), Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(0.6 * std::sin(0.5 * t + 2), Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d world_child =
        world_parent * Eigen::Translation3d(hinge) *
        Eigen::AngleAxisd(bend_rad + swing_rad * std::sin(1.7 * t), Eigen::Vector3d::UnitX());
    size_t m = 0;
    for (const auto& p : trunk) s.sequence.positions[m++][f] = world_trunk * p;
    for (const auto& p : parent) s.sequence.positions[m++][f] = world_parent * p;
    for (const auto& p : child_markers) s.sequence.positions[m++][f] = world_child * p;
    s.hinge[f] = world_parent * hinge;
    s.axis[f] = world_parent.linear() * Eigen::Vector3d::UnitX();
  }
  std::vector<int> child;
  for (size_t k = 0; k < child_markers.size(); ++k) child.push_back(6 + static_cast<int>(k));
  for (const std::vector<int>& markers : std::vector<std::vector<int>>{{0, 1, 2, 3}, {4, 5}, child})
    s.bones.push_back(EstimateBoneMotion(s.sequence, markers));
  return s;
}

// A forearm: one marker on it, two either side of the wrist (their centroid on its long axis).
LimbScene Arm() {
  return MakeLimbScene({{0, 0.03, -0.12}, {0.03, 0, -0.25}, {-0.03, 0, -0.25}}, 1.1, 0.9);
}

// A foot at right angles to its shank, as the studio's: the heel behind and below the ankle, the
// toe forward, MT5 forward and 40 mm lateral (the centroid 13 mm lateral of the ankle).
LimbScene Foot() {
  return MakeLimbScene({{0, -0.06, -0.05}, {0, 0.15, -0.04}, {0.04, 0.11, -0.035}}, 0, 0.4);
}

// RMS of the hinge's error along its axis, metres (+inf when the hinge was not found).
double ErrorAlongTheAxis(const LimbScene& s, const JointEstimationOptions& options, bool* hinge) {
  const GrownStructure grown = GrowStructure(s.sequence, s.bones, options, 0.025);
  for (const JointEstimate& j : grown.joints) {
    if (j.bone_b != s.child) continue;
    *hinge = j.hinge;
    double sum = 0;
    int n = 0;
    for (size_t f = 0; f < j.world.size(); ++f)
      if (IsPresent(j.world[f])) sum += std::pow((j.world[f] - s.hinge[f]).dot(s.axis[f]), 2), ++n;
    return n > 0 ? std::sqrt(sum / n) : INFINITY;
  }
  return INFINITY;
}

TEST(CalibratorHingePlacement, AnElbowWithoutAHandComesToTheLimbLine) {
  const LimbScene scene = Arm();
  JointEstimationOptions options;
  bool hinge = false;
  const double placed = ErrorAlongTheAxis(scene, options, &hinge);
  EXPECT_TRUE(hinge);
  EXPECT_LT(placed, 0.003);
  options.place_leaf_hinges = false;
  const double left = ErrorAlongTheAxis(scene, options, &hinge);
  EXPECT_FALSE(hinge);
  std::cout << "elbow along its axis: " << left * 1000 << " mm where the fit puts it, "
            << placed * 1000 << " mm placed by the limb line\n";
  // The fit alone leaves it out towards the lateral markers.
  EXPECT_GT(left, 0.01);
}

// A foot's markers' centroid is no point of the shank's line (13 mm lateral of the ankle here):
// the studio's right ankle came 11.8 mm off when every leaf hinge was placed by it. The foot's
// heel lies behind the ankle's axis, so the ankle stays exactly where the fit put it.
TEST(CalibratorHingePlacement, AnAnkleIsNotPlacedByItsFootsMarkers) {
  const LimbScene scene = Foot();
  JointEstimationOptions options;
  bool hinge = true;
  const double kept = ErrorAlongTheAxis(scene, options, &hinge);
  EXPECT_FALSE(hinge);
  options.place_leaf_hinges = false;
  bool unplaced = true;
  const double fit = ErrorAlongTheAxis(scene, options, &unplaced);
  std::cout << "ankle along its axis: " << fit * 1000 << " mm where the fit puts it, " << kept * 1000
            << " mm with the rule\n";
  EXPECT_FALSE(unplaced);
  EXPECT_EQ(kept, fit);
}

}  // namespace
}  // namespace mocap::calibrator
