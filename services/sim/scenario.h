// A scenario of the synthetic studio: actors with their bodies and motions in a camera rig, and
// per frame both the exact truth (joint parameters, joint centres, labelled marker positions)
// and what a reconstructor would emit (an unordered, unlabelled, noisy 3D point cloud with gaps
// and ghosts). Every point of the cloud keeps its truth on the side — (actor, marker) or ghost —
// so a test can score a labeller exactly. The tracker and calibrator judge themselves against
// it; nothing here includes a solver.
//
//   ScenarioOptions options;
//   options.name = "gym";
//   options.seed = 7;
//   options.occlusion = 0.2;     // 20 % of marker samples missing from the cloud
//   options.ghost_rate = 0.05;   // 5 ghosts per 100 present markers
//   Result<Scenario> scenario = MakeScenario(options);
//   if (!scenario.ok()) { std::cerr << scenario.status().message() << "\n"; return 1; }
//   const ActorTruth& actor = scenario->actors[0];
//   for (int f = 0; f < scenario->frame_count; ++f)
//     for (const ObservedPoint& p : scenario->observed[f])
//       if (!p.ghost()) Check(p.position, actor.Marker(f, p.marker));
//
// Scenarios (ScenarioNames()): tpose, gym, walk, reach, head, wand, mixed. `mixed` puts 2–4
// actors (default 2) with different bodies and motions in one volume (walk, gym, head, walk);
// the others put `actors` copies of their motion on different bodies (walkers share the loop,
// standing actors stand on a grid 1.4 m × 2.2 m apart), never colliding. `wand` films the
// calibration wand alone.
//
// Randomness: every random choice is drawn from generators seeded by (seed, purpose, actor), so
// the same options give the same scenario bit for bit on every machine (std::mt19937_64 and
// hand-written distributions, not the library's).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mocap/v1/rig.pb.h"
#include "services/base/status.h"
#include "services/sim/body.h"
#include "services/sim/motion.h"

namespace mocap::sim {

struct ScenarioOptions {
  // One of ScenarioNames().
  std::string name = "gym";
  uint64_t seed = 1;
  // Number of cameras of the rig, 2..64 (default rig: 8 around a 4 × 4 m volume, 2.5 m high).
  int cameras = 8;
  // Standard deviation of a blob centroid, pixels per axis (2D blobs only), 0..5.
  double blob_noise_px = 0.1;
  // Ghost points in the 3D cloud per present true marker, 0..1 (0.05 → ~2 ghosts per frame of a
  // 41-marker actor); the same rate of ghost blobs per visible blob in 2D. Ghosts appear near the
  // body (2–15 cm from a marker, as reflections and false correspondences do) and live 1–12
  // frames.
  double ghost_rate = 0.0;
  // Target fraction of (frame, marker) samples missing from the 3D cloud, 0..0.9. Markers seen
  // by fewer than 2 cameras (body self-occlusion, out of view) count towards it; random gaps
  // (2–40 frames) and whole-limb dropouts (up to `max_limb_dropout_s`) fill the rest. When the
  // cameras alone hide more, more is missing (ScenarioSummary says how much).
  double occlusion = 0.0;
  // Share of the extra occlusion that comes as whole-limb dropouts, 0..1.
  double limb_dropout_share = 0.3;
  double max_limb_dropout_s = 1.0;
  // Whether camera visibility hides markers at all (false: only the random occlusion).
  bool camera_occlusion = true;
  // Number of actors; 0 = the scenario's default (1; mixed 2; wand 1). 1..8 (mixed 2..4,
  // standing scenarios ≤ 6, wand 1).
  int actors = 0;
  // Length in seconds, 0 = the scenario's default (tpose 3, gym 20, walk 12, reach 10, head 10,
  // wand 30, mixed 12); otherwise 0.1..600.
  double seconds = 0;
  // Frames per second, 1..2000.
  double rate_hz = 120;
  // Standard deviation of the 3D position noise of an observed point, metres per axis, 0..0.01.
  double marker_noise_m = 0.0005;
  // One of MarkerSetNames() (ignored by wand).
  std::string marker_set = "full41";
  // Markers per bone of the `random` set, uniformly in [min, max] (1 <= min <= max <= 8).
  int random_markers_min = 1;
  int random_markers_max = 4;
  // RMS soft-tissue wobble of the markers relative to their bones, metres per axis, 0..0.02.
  double wobble_m = 0.002;
  Articulation articulation = Articulation::kObservable;

  // The first bad field, named, with its valid range (and for a name the valid names).
  Status Validate() const;
};

// Scenario names in the order `mocap-sim list` prints them, with a one-line description each.
std::vector<std::string> ScenarioNames();
std::string ScenarioDescription(const std::string& name);

// One actor's truth over the scenario.
struct ActorTruth {
  // Body (skeleton with model markers, capsules, soft tissue) and motion.
  ActorBody body;
  Motion motion;
  // Per frame, frame-major: joint centres (the origin of every bone frame, bone order) and
  // marker positions (skin wobble included, no noise, marker order), world metres.
  std::vector<Eigen::Vector3d> joint_centres;
  std::vector<Eigen::Vector3d> markers;
  // Per frame and marker: cameras that see the marker (unoccluded, in view), and whether the
  // marker is present in the observed cloud.
  std::vector<uint8_t> camera_count;
  std::vector<uint8_t> observed;

  const model::Skeleton& skeleton() const { return body.skeleton; }
  const std::string& name() const { return body.skeleton.name(); }
  int bone_count() const { return body.skeleton.bone_count(); }
  int marker_count() const { return body.skeleton.marker_count(); }
  std::span<const double> Parameters(int frame) const { return motion.Frame(frame); }
  const Eigen::Vector3d& JointCentre(int frame, int bone) const {
    return joint_centres[static_cast<size_t>(frame) * bone_count() + bone];
  }
  const Eigen::Vector3d& Marker(int frame, int marker) const {
    return markers[static_cast<size_t>(frame) * marker_count() + marker];
  }
  bool Observed(int frame, int marker) const {
    return observed[static_cast<size_t>(frame) * marker_count() + marker] != 0;
  }
  int CameraCount(int frame, int marker) const {
    return camera_count[static_cast<size_t>(frame) * marker_count() + marker];
  }
};

// One point of the observed cloud with its truth.
struct ObservedPoint {
  // Noisy world position, metres.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  // Index into Scenario::actors and into that actor's skeleton markers; both -1 for a ghost.
  int actor = -1;
  int marker = -1;
  bool ghost() const { return actor < 0; }
};

// What came out, against what was asked.
struct ScenarioSummary {
  int frames = 0;
  // Marker samples (frame × marker over all actors), and how many the cloud misses.
  int64_t marker_samples = 0;
  int64_t missing_samples = 0;
  // ... of which because fewer than 2 cameras saw them.
  int64_t camera_hidden_samples = 0;
  int64_t ghost_points = 0;
  double occlusion_fraction() const {
    return marker_samples ? double(missing_samples) / marker_samples : 0;
  }
  double camera_occlusion_fraction() const {
    return marker_samples ? double(camera_hidden_samples) / marker_samples : 0;
  }
  // Ghosts per present true marker.
  double ghost_fraction() const {
    const int64_t present = marker_samples - missing_samples;
    return present ? double(ghost_points) / present : 0;
  }
  double generation_seconds = 0;
};

struct Scenario {
  // The options it was made from, with defaults resolved (actors, seconds filled in).
  ScenarioOptions options;
  std::string name;
  uint64_t seed = 0;
  double rate_hz = 120;
  int frame_count = 0;
  v1::CameraRig rig;
  std::vector<ActorTruth> actors;
  // Per frame the cloud, shuffled (a point's index carries no identity).
  std::vector<std::vector<ObservedPoint>> observed;
  ScenarioSummary summary;

  // Capture time of a frame on the scenario's clock, nanoseconds from its start.
  int64_t CaptureTimeNs(int frame) const {
    return static_cast<int64_t>(frame * (1e9 / rate_hz) + 0.5);
  }
};

// Builds the whole scenario in memory (no files). Fast: a 20 s, 120 Hz, 41-marker, 8-camera gym
// takes well under a few seconds. Errors: Validate()'s.
Result<Scenario> MakeScenario(const ScenarioOptions& options);

// Actor names: "truth" when there is one actor (its file is truth.skeleton.json), else
// "actor1" ... "actorK" (actorK.skeleton.json).
std::string ActorName(int index, int actor_count);

}  // namespace mocap::sim
