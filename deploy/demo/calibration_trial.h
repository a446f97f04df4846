// The calibration trial of the demo: one actor's share of a simulated gym motion, written as an
// unlabelled point-cloud C3D for `mocap-calibrator skeleton`, with the truth of every slot kept
// on the side; and the mapping of a calibrated skeleton onto the studio's actor, by majority
// over the tracker's batch labels of that same trial.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "deploy/demo/live_scorer.h"
#include "services/base/status.h"
#include "services/sim/scenario.h"

namespace mocap::demo {

struct CalibrationTrial {
  std::filesystem::path c3d;
  int actor = 0;
  // truth[frame][slot]: studio marker index of the point in that slot, -1 for a ghost.
  std::vector<std::vector<int>> truth;
};

// Writes actor `actor`'s observed points of `scenario` (and the ghosts nearest to it), shuffled
// as the studio shuffled them, to `path`.
Result<CalibrationTrial> WriteCalibrationTrial(const sim::Scenario& scenario, int actor,
                                               const std::filesystem::path& path);

// Reads the tracker's batch outputs on `trial` (DESIGN.md's L.csv and J.csv) and maps the
// skeleton's model markers to studio markers (majority of labels) and its bones to studio bones
// (the truth joint centre nearest on average). The root bone is left out: its frame origin is
// where the calibrator put it, not a joint.
Result<ActorMapping> MapSkeletonToActor(const sim::Scenario& scenario,
                                        const CalibrationTrial& trial, const std::string& skeleton,
                                        const std::string& root_bone,
                                        const std::filesystem::path& labels_csv,
                                        const std::filesystem::path& joints_csv);

}  // namespace mocap::demo
