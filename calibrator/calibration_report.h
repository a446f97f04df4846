// The calibration report (`--report R.json`): per sequence and per step what was found (markers
// tracked, bones and their markers, joint costs, bone lengths, joint types and ranges), what was
// left out (unused markers), the warnings, and which sequence was chosen and why (its score).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "calibrator/skeleton_calibrator.h"

namespace mocap::calibrator {

// One sequence's part of the report.
nlohmann::json SequenceReport(const SkeletonCalibration& calibration);

// The whole report over several sequences: `sources` names each input.
nlohmann::json CalibrationReport(const MultiCalibration& multi,
                                 const std::vector<std::string>& sources);

}  // namespace mocap::calibrator
