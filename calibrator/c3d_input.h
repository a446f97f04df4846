// C3D files as calibration input: every frame's valid points as an unordered cloud in metres.
// Labels and point slots are deliberately dropped (DESIGN.md: the calibrator ignores them), and so
// are the model outputs some writers store as points (POINT:ANGLES, FORCES, MOMENTS, POWERS,
// MODELED_MARKERS), which are not markers at all.
#pragma once

#include <filesystem>

#include "calibrator/marker_sequence.h"
#include "services/base/status.h"

namespace mocap::calibrator {

Result<PointCloudSequence> ReadPointClouds(const std::filesystem::path& path);

}  // namespace mocap::calibrator
