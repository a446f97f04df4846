// Between the two passes of marker labelling (marker_labelling.h): the fragments of the
// frame-to-frame tracker cut where it followed one marker and then another, so that pass 2
// (fragment_joining.h) joins each piece to its own marker.
#pragma once

#include <vector>

#include "calibrator/fragment_joining.h"
#include "calibrator/marker_labelling.h"

namespace mocap::calibrator {

// Cuts fragments where the frame-to-frame tracker, coasting through a dropout, took up another
// marker that appeared near its prediction (a heel passing a knee): across such a gap no marker
// rigid with the fragment on one side keeps its distance on the other, while the old partners'
// distances jump; and, by the same test, where a fragment jumps between two seen frames (a ghost
// where the marker reappeared, a neighbour taken over without a gap). A gap across which the
// fragment's own motion breaks on both sides is cut too, with no partner in view (a foot's
// marker taken up by its neighbour while the whole foot was hidden). Returns the number of
// cuts. A cut that was not needed costs little: pass 2 rejoins the pieces on the evidence of
// their rigid partners.
int CutAtSwaps(std::vector<Fragment>* fragments, int frame_count,
               const MarkerLabellingOptions& options);

}  // namespace mocap::calibrator
