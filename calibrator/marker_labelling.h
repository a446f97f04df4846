// Step 1 of skeleton calibration (paper section 4): give every marker one identity over the whole
// calibration sequence, from nothing but unordered point clouds with gaps and ghosts.
//
// Two passes, as the paper describes:
//  1. Frame-to-frame tracking. Each track predicts its next position with double exponential
//     smoothing (LaViola 2003; Kirk et al. 2005 use linear prediction) and may take a point inside
//     a gate that widens with the track's speed; each frame's tracks and points are associated by
//     a minimum-cost assignment (frame_assignment.h), so two markers passing close by are not
//     swapped because one of them was taken first. A track that finds no point coasts on its
//     prediction for a few frames with a growing gate, which bridges short dropouts. The result is
//     a set of track fragments, cut again where a coasting track took up another marker that
//     reappeared near its prediction (its rigid partners' distances jump across the gap).
//  2. Joining fragments after occlusions with the help of the distance-variation structure that
//     the clustering step also uses (fragment_joining.h): markers on one bone keep their
//     distances, so a fragment that starts after another ended and sits at the same distances
//     from their rigid partners, with the same handedness, is the same marker; whole bones that
//     vanished together are matched by their shape; the ranges of distance to the rest of the
//     body break ties between left and right; an unambiguous reappearance continues a track.
//  Very short fragments (ghosts, flicker) are discarded, and the marker count is the number of
//  joined tracks that cover enough of the sequence.
//
//   MarkerLabellingSummary summary;
//   Result<LabelledSequence> labelled = LabelMarkers(clouds, {}, &summary);
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "calibrator/marker_sequence.h"
#include "services/base/status.h"

namespace mocap::calibrator {

struct MarkerLabellingOptions {
  // Weight of a new measurement in the double exponential smoother (0..1).
  double smoothing_alpha = 0.7;
  // Largest distance between a track's prediction and the point it takes, metres, for a marker at
  // rest ...
  double gate_m = 0.03;
  // ... plus this fraction of the distance the track is predicted to move in the frame: a fast
  // marker is one whose speed also changes fast, so its prediction errs by more (CMU 85_12: a
  // foot flicking at 10 m/s, 80 mm per frame, is predicted up to 48 mm off, while a tight gate
  // keeps ghosts 2-15 cm from slow markers out).
  double gate_speed_fraction = 0.5;
  // How much the gate grows per frame a track coasts without a point, metres.
  double gate_growth_m = 0.005;
  // Frames a track may coast before its fragment ends. Short: a track that coasts on where its
  // marker went takes whatever appears there, a ghost (2-15 cm from a marker) or the next marker,
  // while a fragment that ends is rejoined in pass 2 on the evidence of its rigid partners (on
  // the studio's gym sets 8 frames gave 0.9957 pass-1 purity, 3 frames 0.9988).
  int max_coast_frames = 3;
  // A fragment whose position jumps by more than this between two seen frames (its second
  // difference, metres) is examined for a swap there as across a gap (see CutAtSwaps): at 120 Hz
  // a limb's acceleration gives a few millimetres, a ghost or a neighbouring marker taken up
  // without a gap centimetres.
  double swap_jump_m = 0.01;
  // Fragments shorter than this are ghosts or flicker and are discarded (0.15 s at 120 Hz: a
  // reflection can follow a body point for a few frames and look like a marker meanwhile).
  int min_fragment_frames = 18;
  // Frames two fragments must share before their distance statistics count.
  int min_overlap_frames = 10;
  // Standard deviation of a distance below which two fragments are rigid partners, metres.
  double rigid_distance_std_m = 0.006;
  // Largest difference of mean distances to a common rigid partner for a join, metres.
  double join_tolerance_m = 0.008;
  // Frames two fragments must each share with a partner that is not rigid before that relation's
  // range of distances counts.
  int min_range_frames = 60;
  // Slack around such a range: at least this many metres, or this fraction of the range.
  double range_margin_m = 0.03;
  double range_margin_fraction = 0.25;
  // Ranges decide between joins that rigid partners find equally good (left/right mirror
  // placements): the fraction that disagree, times this, is added to the join's error, metres.
  double range_weight_m = 0.01;
  // Fraction of compared ranges that may disagree for a join by continuity alone.
  double max_range_contradiction = 0.25;
  // Agreeing rigid partners needed per dissenting one (a partner across a joint that held still
  // looks rigid) for a join.
  int rigid_dissent_ratio = 3;
  // A join is refused while another marker (a track seen together with the other side) fits one
  // of its sides with an error below the join's times this ratio plus this margin (metres).
  double ambiguity_ratio = 2.0;
  double ambiguity_margin_m = 0.001;
  // Also refuse a join while a track seen together with one side, whether a candidate or not,
  // sits over that side's frames at the other side's distances from the join's rigid partners
  // about as well (a wrist pair equally far from a shoulder that held still beside the arm); a
  // track seen together with the other side too is no such rival (it is another marker than
  // that side's). Measured against off: the studio's full41 seed 4 43 -> 41 tracks, purity
  // 0.99301 -> 0.99857; the demo take 43 -> 42; random seed 6 56 -> 57, 0.98469 -> 0.98842; the
  // met sets, seed 1, upper seed 3 and the CMU recordings unchanged; CMU 85_12 with added
  // dropouts 53 -> 54 and with limb dropouts 65 -> 67 tracks at the same purity (joins by one
  // partner that a foot's or the torso's other marker at that partner's distance holds back).
  bool wait_for_rivals_over_frames = true;
  // Frames two tracks may share and still be joined by rigid partners (at least
  // `min_join_support` of them): a ghost that follows a marker for a few frames hands its track
  // over to the marker, so the track starts beside the marker's own (the studio's ghosts live up
  // to 0.1 s). In the shared frames the sample that fits the partners' distances is kept.
  int max_shared_frames = 12;
  // Rigid partners that must agree before two fragments are joined.
  int min_join_support = 2;
  // Fraction of compared ranges that may disagree for a join that only one rigid partner
  // supports (after the joins by `min_join_support`). Measured on the CMU 85_12 dropouts and the
  // studio's gym sets: such wrong joins disagree on 0.44-0.51 of the ranges, right ones mostly
  // below 0.25, and a gym that swings one joint after another through new poses puts right ones
  // up to about 0.35 (0.25 there left 43 tracks for 41 markers).
  double weak_join_max_range_contradiction = 0.4;
  // Largest gap across which a whole rigid group (a bone that vanished together) is rejoined by
  // its shape, seconds.
  double max_group_gap_s = 2.0;
  // How much better (fraction of ranges) the best of several groups matching the same shape must
  // fit the rest of the body to be taken.
  double group_range_margin = 0.2;
  // Continuity joins: largest gap bridged, seconds, and the assumed largest speed, m/s.
  double max_continuity_gap_s = 0.5;
  double max_speed_m_s = 1.5;
  // A joined track must cover at least this fraction of the frames to be a marker.
  double min_coverage = 0.1;
};

struct MarkerLabellingSummary {
  int frames = 0;
  // Points over all frames, and frames with no point at all.
  long long points = 0;
  int empty_frames = 0;
  // Largest number of points in one frame.
  int max_points_per_frame = 0;
  // Fragments out of the frame-to-frame tracker, and how many were too short to keep.
  int fragments = 0;
  int short_fragments = 0;
  // Fragments cut where the tracker had taken up another marker across a dropout (included in
  // `fragments`).
  int swap_cuts = 0;
  // Joins made by rigid-partner agreement (whole-bone shape matches included) and by continuity.
  int rigidity_joins = 0;
  int continuity_joins = 0;
  // Joined tracks kept as markers, and tracks dropped for covering too little.
  int markers = 0;
  int dropped_tracks = 0;
  // Fraction of all points that ended up on a marker (the rest: ghosts, dropped tracks).
  double labelled_point_fraction = 0;
  // Per marker: fraction of frames in which it was seen.
  std::vector<double> coverage;
  std::vector<std::string> warnings;
};

// The most track fragments the joining considers (the longest) on a take of `frames` at
// `rate_hz`: 1500 up to 20 s, 75 per second of take beyond, at most 3000.
size_t MaxFragments(int frames, double rate_hz);

// Labels `clouds`. Fails (FailedPrecondition) when there are fewer than `min_fragment_frames`
// frames or no marker could be tracked over enough of the sequence.
Result<LabelledSequence> LabelMarkers(const PointCloudSequence& clouds,
                                      const MarkerLabellingOptions& options,
                                      MarkerLabellingSummary* summary);

}  // namespace mocap::calibrator
