// Pass 2 of marker labelling (marker_labelling.h): the fragments of the frame-to-frame tracker
// joined into one track per physical marker, across occlusions and through ghosts.
//
// Evidence that two fragments that never overlap are one marker, in rounds until nothing changes:
//  - rigid partners (markers on the same bone) seen at the same distance from both; a partner at
//    a clearly different distance contradicts. Among joins that rigid partners find equally good
//    (left/right markers placed symmetrically), the relations to the rest of the body decide (the
//    ranges of distance to non-rigid partners), and a join whose rigid partners see it with the
//    other handedness (a mirror image) is refused;
//  - whole rigid groups (a bone whose markers vanished together, e.g. in a limb dropout) matched
//    by their shape: the distances between them and their handedness; a shape with a symmetry
//    that several reappearing groups fit alike is left alone;
//  - continuity: the unambiguous nearest reappearance of a track that ended, within a limb's
//    speed, when nothing contradicts it.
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

// Cuts fragments where the frame-to-frame tracker, coasting through a dropout, took up another
// marker that appeared near its prediction (a heel passing a knee): across such a gap no marker
// rigid with the fragment on one side keeps its distance on the other, while the old partners'
// distances jump; and, by the same test, where a fragment jumps between two seen frames (a ghost
// where the marker reappeared, a neighbour taken over without a gap). Returns the number of cuts. A cut that was not needed costs little: pass 2
// rejoins the pieces on the evidence of their rigid partners.
int CutAtSwaps(std::vector<Fragment>* fragments, int frame_count,
               const MarkerLabellingOptions& options);

// Joins `fragments` over a sequence of `frame_count` frames; fills the join counts, the tracks
// dropped for short coverage, the coverage and the marker count of `summary`.
LabelledSequence JoinFragments(std::vector<Fragment> fragments, int frame_count, double rate_hz,
                               const MarkerLabellingOptions& options,
                               MarkerLabellingSummary* summary);

}  // namespace mocap::calibrator
