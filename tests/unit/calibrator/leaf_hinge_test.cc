// Where a hinge whose child has no joint of its own (a forearm without a hand, as on CMU 01_01)
// sits along its axis (joint_estimation.h, JointEstimationOptions::place_leaf_hinges), on exact
// ground truth. The data fix only the axis; with every upper-arm marker on the lateral side, as
// the epicondyle marker is, the fit's prior leaves the centre out towards them. The line from
// the shoulder to the forearm markers' centroid crosses the axis at the elbow.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/joint_estimation.h"

namespace mocap::calibrator {
namespace {

// A trunk of four markers that turns and travels, an upper arm of two lateral markers swinging
// through a ball shoulder about three axes, a forearm of three markers (one dorsal, two either
// side of the wrist: their centroid on the forearm's long axis) bending about the upper arm's x
// axis (lateral) through the elbow 0.3 m below the shoulder.
struct ArmScene {
  LabelledSequence sequence;
  std::vector<Eigen::Vector3d> elbow;  // truth per frame
  std::vector<Eigen::Vector3d> axis;   // the hinge axis in the world per frame
  std::vector<BoneMotion> bones;
  int forearm = 2;
};

ArmScene MakeArmScene() {
  ArmScene s;
  const int frames = 720;
  s.sequence.frame_count = frames;
  const std::vector<Eigen::Vector3d> trunk = {{0, 0.1, 0.3}, {0.15, 0.1, 0.2}, {0, -0.1, 0.35},
                                              {-0.1, 0.05, 0}};
  const std::vector<Eigen::Vector3d> arm = {{0.05, 0, -0.15}, {0.045, 0, -0.3}};
  const std::vector<Eigen::Vector3d> fore = {{0, 0.03, -0.12}, {0.03, 0, -0.25},
                                             {-0.03, 0, -0.25}};
  const Eigen::Vector3d shoulder(0.2, 0, 0.4), elbow(0, 0, -0.3);
  s.sequence.positions.assign(trunk.size() + arm.size() + fore.size(),
                              std::vector<Eigen::Vector3d>(frames));
  s.elbow.resize(frames);
  s.axis.resize(frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    const Eigen::Isometry3d world_trunk =
        Eigen::Translation3d(0.3 * std::sin(0.4 * t), 0.2 * t, 1.0) *
        Eigen::AngleAxisd(0.3 * std::sin(0.7 * t), Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d world_arm =
        world_trunk * Eigen::Translation3d(shoulder) *
        Eigen::AngleAxisd(0.8 * std::sin(1.3 * t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.5 * std::sin(0.9 * t + 1), Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(0.6 * std::sin(0.5 * t + 2), Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d world_fore =
        world_arm * Eigen::Translation3d(elbow) *
        Eigen::AngleAxisd(1.1 + 0.9 * std::sin(1.7 * t), Eigen::Vector3d::UnitX());
    size_t m = 0;
    for (const auto& p : trunk) s.sequence.positions[m++][f] = world_trunk * p;
    for (const auto& p : arm) s.sequence.positions[m++][f] = world_arm * p;
    for (const auto& p : fore) s.sequence.positions[m++][f] = world_fore * p;
    s.elbow[f] = world_arm * elbow;
    s.axis[f] = world_arm.linear() * Eigen::Vector3d::UnitX();
  }
  for (const std::vector<int>& markers :
       std::vector<std::vector<int>>{{0, 1, 2, 3}, {4, 5}, {6, 7, 8}})
    s.bones.push_back(EstimateBoneMotion(s.sequence, markers));
  return s;
}

// RMS of the elbow's error along its axis, metres (+inf when the elbow was not found).
double ElbowErrorAlongTheAxis(const ArmScene& s, const JointEstimationOptions& options,
                              bool* hinge) {
  const GrownStructure grown = GrowStructure(s.sequence, s.bones, options, 0.025);
  for (const JointEstimate& j : grown.joints) {
    if (j.bone_b != s.forearm) continue;
    *hinge = j.hinge;
    double sum = 0;
    int n = 0;
    for (size_t f = 0; f < j.world.size(); ++f)
      if (IsPresent(j.world[f])) sum += std::pow((j.world[f] - s.elbow[f]).dot(s.axis[f]), 2), ++n;
    return n > 0 ? std::sqrt(sum / n) : INFINITY;
  }
  return INFINITY;
}

TEST(LeafHinge, ElbowWithoutAHandComesToTheLimbLine) {
  const ArmScene scene = MakeArmScene();
  JointEstimationOptions options;
  bool hinge = false;
  const double placed = ElbowErrorAlongTheAxis(scene, options, &hinge);
  EXPECT_TRUE(hinge);
  EXPECT_LT(placed, 0.003);
  options.place_leaf_hinges = false;
  const double left = ElbowErrorAlongTheAxis(scene, options, &hinge);
  EXPECT_FALSE(hinge);
  std::cout << "elbow along its axis: " << left * 1000 << " mm left where the fit puts it, "
            << placed * 1000 << " mm placed by the limb line\n";
  // The fit alone leaves it out towards the lateral markers.
  EXPECT_GT(left, 0.01);
}

}  // namespace
}  // namespace mocap::calibrator
