// How far from rigid each bone and each marker is on the calibration trial: the RMS distance of
// every model marker from where the rigid fit of its bone puts it, frame by frame, and per bone
// the RMS over its markers. Real bones are not rigid (skin slides over the chest and shoulder,
// muscles bulge on the upper arm), and by how much differs by bone and by subject; the tracker
// widens its tolerances per bone and per marker from these figures instead of loosening them for
// everyone (which would let ghosts in on the bones that are rigid).
//
//   MarkerSpreadSummary spread = MeasureMarkerSpread(out.labelled, out.model_marker_of,
//                                                   out.joints, {}, &out.skeleton);
#pragma once

#include <string>
#include <vector>

#include "calibrator/marker_sequence.h"
#include "calibrator/skeleton_calibrator.h"
#include "services/model/skeleton.h"

namespace mocap::calibrator {

struct MarkerSpreadOptions {
  // A bone is fitted in a frame with at least this many points (markers present, plus its joint
  // centres when the markers alone are fewer than three).
  int min_points = 3;
  // A marker's spread is written only when it was measured in at least this many frames; fewer
  // say nothing about the trial and the marker stays unknown (0: the tracker's defaults).
  int min_frames = 30;
};

struct MarkerSpreadSummary {
  // Frames in which each bone (skeleton order) was fitted.
  std::vector<int> frames_fitted;
  // The least rigid bone and its fit RMS, metres.
  std::string least_rigid_bone;
  double least_rigid_rms_m = 0;
  // Markers and bones whose spread was written (the others stay unknown).
  int markers_measured = 0;
  int bones_measured = 0;
};

// Measures the spread of every model marker and the fit RMS of every bone of `skeleton` on
// `labelled` (model_marker_of: per labelled marker, the model marker's name or "" when unused;
// joints: the joint-centre trajectories, used as extra fit points of bones with fewer than three
// markers in a frame) and writes them into the skeleton (Skeleton::set_marker_spread,
// set_bone_fit_rms).
MarkerSpreadSummary MeasureMarkerSpread(const LabelledSequence& labelled,
                                        const std::vector<std::string>& model_marker_of,
                                        const std::vector<JointTrajectory>& joints,
                                        const MarkerSpreadOptions& options,
                                        model::Skeleton* skeleton);

}  // namespace mocap::calibrator
