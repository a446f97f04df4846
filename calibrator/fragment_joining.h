// Pass 2 of marker labelling (marker_labelling.h): the fragments of the frame-to-frame tracker
// joined into one track per physical marker, across occlusions and through ghosts.
//
// Evidence that two fragments that do not overlap are one marker, in rounds until nothing
// changes:
//  - rigid partners (markers on the same bone) seen at the same distance from both; a partner at
//    a clearly different distance contradicts. Among joins that rigid partners find equally good
//    (left/right markers placed symmetrically), the relations to the rest of the body decide (the
//    ranges of distance to non-rigid partners), and a join whose rigid partners see it with the
//    other handedness (a mirror image) is refused. Against a join by one partner count only the
//    ranges that the partner kept over the same frames: a bone in a pose it took only while one
//    of its marker's fragments was seen (a hip flexed once) leaves its ranges, on the same side,
//    with all its markers.
//    Well-supported joins may share a few frames (a ghost the tracker followed before the
//    marker): there the sample that misfits is dropped;
//  - whole rigid groups (a bone whose markers vanished together, e.g. in a limb dropout) matched
//    by their shape: the distances between them and their handedness; of the mappings that a
//    shape with a symmetry allows, the one that kept its place relative to the nearest rigid
//    group seen on both sides of the gap, else the one the ranges clearly prefer, else none;
//  - continuity: the unambiguous nearest reappearance of a track that ended, within a limb's
//    speed, when nothing contradicts it; and a piece inside a gap of a track (a marker alone on
//    its bone, seen while the bone turned) that continues it at the gap's ends, when no other
//    track could continue the piece there, whatever its rigid partners say (a close neighbour's
//    piece).
// Handedness is read only from tetrahedra clearly thicker than the noise: four markers nearly in
// a plane have none.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calibrator/marker_labelling.h"

namespace mocap::calibrator {

// A run of frames in which the frame-to-frame tracker followed one point; NaN where it coasted.
struct Fragment {
  int start = 0;
  std::vector<Eigen::Vector3d> positions;
  int end() const { return start + static_cast<int>(positions.size()) - 1; }
};

// Joins `fragments` over a sequence of `frame_count` frames; fills the join counts, the tracks
// dropped for short coverage, the coverage and the marker count of `summary`.
LabelledSequence JoinFragments(std::vector<Fragment> fragments, int frame_count, double rate_hz,
                               const MarkerLabellingOptions& options,
                               MarkerLabellingSummary* summary);

}  // namespace mocap::calibrator
