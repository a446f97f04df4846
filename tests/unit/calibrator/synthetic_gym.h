// A small hand-built humanoid and a gym motion made with model::ForwardKinematics, for testing
// every calibration step against exact truth without the simulator: truth joint centres, truth
// marker bones, and point clouds with noise, dropouts, ghosts and shuffled order.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <string>
#include <vector>

#include "calibrator/marker_sequence.h"
#include "services/model/kinematics.h"
#include "services/model/skeleton.h"
#include "services/sim/scenario.h"

namespace mocap::calibrator::testing {

struct GymOptions {
  uint64_t seed = 1;
  double seconds = 12;
  double rate_hz = 120;
  double noise_m = 0.0005;
  // Probability per frame that a visible marker starts a dropout, and its mean length (frames).
  double dropout_start = 0.004;
  double dropout_frames = 30;
  // Ghost points per frame (Poisson mean) and how long a ghost lives (frames).
  double ghosts_per_frame = 0.0;
  int ghost_frames = 3;
  // Markers per bone (1..4); 0: the default set (3 on most bones).
  int markers_per_bone = 0;
  // Body scale (1 = 1.75 m).
  double scale = 1.0;
  // World rotation applied to everything (tests that nothing assumes Z up).
  Eigen::Quaterniond world = Eigen::Quaterniond::Identity();
  // Whether to include the arms (false: a legs-and-trunk body).
  bool arms = true;
};

struct GymSequence {
  model::Skeleton truth;
  PointCloudSequence clouds;
  // labels[f][i]: truth marker index of clouds.frames[f][i], -1 for a ghost.
  std::vector<std::vector<int>> labels;
  // joints[b][f]: world position of bone b's joint (its frame origin).
  std::vector<std::vector<Eigen::Vector3d>> joints;
  // frames[b][f]: world_from_bone of bone b (the studio's gym only; empty otherwise).
  std::vector<std::vector<Eigen::Isometry3d>> frames;
};

GymSequence MakeGymSequence(const GymOptions& options);

// The same from the synthetic studio (services/sim): the first actor of `options` (a gym motion
// with the 41-marker set, a partial set, wobble, occlusion, ghosts), its truth skeleton (the
// observable tree), joint centres and point labels; the clouds shuffled per frame as the studio
// emits them.
Result<GymSequence> MakeStudioGym(const sim::ScenarioOptions& options);

// Trajectories with the truth's identities (gaps where the studio occluded a marker): the
// calibration's steps after labelling on their own, whatever the labelling does.
LabelledSequence TruthTrajectories(const GymSequence& gym);

}  // namespace mocap::calibrator::testing
