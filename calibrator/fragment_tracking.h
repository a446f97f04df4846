// Pass 1 of marker labelling (marker_labelling.h): the frame-to-frame tracker. Each track predicts
// its next position by double exponential smoothing and takes a point inside a gate that widens
// with its speed, tracks and points of a frame associated at minimum cost (frame_assignment.h);
// a track that finds no point coasts for a few frames. Its output, fragments of one followed
// point each, goes to the swap cutting (swap_cutting.h) and the joining (fragment_joining.h).
#pragma once

#include <vector>

#include "calibrator/fragment_joining.h"
#include "calibrator/marker_labelling.h"

namespace mocap::calibrator {

// The fragments of `clouds`, in the order they were started; fills the warning on non-finite
// points of `summary`.
std::vector<Fragment> TrackFragments(const PointCloudSequence& clouds,
                                     const MarkerLabellingOptions& options,
                                     MarkerLabellingSummary* summary);

}  // namespace mocap::calibrator
