// Marker files as calibration input: every frame's valid points as an unordered cloud in metres,
// from a C3D file or a TRC file (told apart by the name's extension, .trc in any case; anything
// else is read as C3D, whose reader names what is wrong when it is not). Labels and point slots
// are deliberately dropped (DESIGN.md: the calibrator ignores them), and so are the model outputs
// some C3D writers store as points (POINT:ANGLES, FORCES, MOMENTS, POWERS, MODELED_MARKERS), which
// are not markers at all. Every error names the file.
#pragma once

#include <filesystem>

#include "calibrator/marker_sequence.h"
#include "services/base/status.h"

namespace mocap::calibrator {

Result<PointCloudSequence> ReadPointClouds(const std::filesystem::path& path);

}  // namespace mocap::calibrator
