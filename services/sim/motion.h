// Motions of the synthetic studio: joint-parameter trajectories of an actor's skeleton, sampled
// at a frame rate, for model::ForwardKinematics. Every trajectory is smooth (C2 in time: sums of
// sinusoids, and minimum-jerk quintic transitions between held poses), stays inside the joint
// limits, and keeps the feet near the floor (z = 0).
//
//   HumanoidBody body = MakeHumanoid(3, {});
//   MotionOptions options;
//   options.seconds = 20;
//   Result<Motion> gym = MakeMotion(MotionKind::kGym, body, options);
//   std::vector<Eigen::Isometry3d> world_from_bone;
//   model::ForwardKinematics(body.skeleton, gym->Frame(240), &world_from_bone);
//
// The root's rotation parameters are the shortest rotation vector (|v| <= pi): they flip sign
// where the heading passes pi (walking a loop) although the rotation itself turns smoothly.
//
// The motions drive bones by their template names and skip the bones a body lacks (a missing
// limb, the merged Spine of an observable body), so every marker set works with every motion.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "services/base/status.h"
#include "services/sim/body.h"

namespace mocap::sim {

enum class MotionKind {
  // Standing still in the T-pose (breathing-sized sway only).
  kTPose,
  // The calibration exercise: ~1 s T-pose, then every joint through its range, one joint group
  // after another (neck/head, spine, each arm: shoulder, elbow, wrist; each leg: hip, knee,
  // ankle, toes), then combined movements; time-scaled to fill the requested seconds.
  kGym,
  // Walking a loop (a circle of MotionOptions::loop_radius_m) around the volume at ~1.2 m/s.
  kWalk,
  // Standing, reaching with either arm forward, up, to the side and across, with some trunk lean.
  kReach,
  // Standing, head flexion/extension, lateral bending and axial rotation, then combined circles.
  kHead,
  // A prop waved through the volume: position sweeps its extent at ~1 m/s and the orientation
  // tumbles (for the wand; any FREE-root body works).
  kWand,
};

// "tpose", "gym", "walk", "reach", "head", "wand".
std::string_view MotionKindName(MotionKind kind);
Result<MotionKind> ParseMotionKind(std::string_view name);

struct MotionOptions {
  // Length of the motion, seconds (> 0, ≤ 600).
  double seconds = 10;
  // Frames per second (> 0, ≤ 2000).
  double rate_hz = 120;
  // Varies amplitudes, phases and the order of reaches; same seed, same trajectory.
  uint64_t seed = 1;
  // Where a standing actor stands (the Hips above it) and which way it faces (radians about +Z,
  // 0 = facing +X). For kWalk: the centre of the loop.
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double heading_rad = 0;
  // kWalk: loop radius and where on it the actor starts (radians, counter-clockwise from +X).
  double loop_radius_m = 1.6;
  double loop_phase_rad = 0;
  // kWand: half extents of the box the prop sweeps, centred on (position, 1.1 m high).
  Eigen::Vector3d sweep_half_extent_m = Eigen::Vector3d(1.6, 1.6, 0.8);

  Status Validate() const;
};

// A sampled trajectory: frame_count × parameter_count parameters, frame-major.
struct Motion {
  MotionKind kind = MotionKind::kTPose;
  double rate_hz = 120;
  int frame_count = 0;
  int parameter_count = 0;
  std::vector<double> parameters;

  std::span<const double> Frame(int frame) const {
    return {parameters.data() + static_cast<size_t>(frame) * parameter_count,
            static_cast<size_t>(parameter_count)};
  }
  double TimeOf(int frame) const { return frame / rate_hz; }
};

// The motion `kind` for `body`. Errors: invalid options; kWand on a humanoid or a human motion
// on a prop.
Result<Motion> MakeMotion(MotionKind kind, const ActorBody& body, const MotionOptions& options);

}  // namespace mocap::sim
