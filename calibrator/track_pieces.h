// Pieces of one marker's track that the labelling did not join and the clustering put on
// different bones, merged back into one track before the bones are clustered afresh.
//
// A marker lost for a moment comes out of the labelling as two tracks that are never seen
// together. When the marker's bone moved relative to its neighbour in one piece's frames only
// (the wrist turned in two seconds of a gym take, the finger marker was occluded just before),
// the distance variations of the pieces differ: the still piece clusters with the forearm, the
// turning piece becomes a one-marker bone, and the skeleton carries two model markers for one
// finger marker; the tracker then puts ghosts on the spare one. A piece seen only while a limb
// held still is rigid with every bone that held still too, and clusters with any of them (a
// wrist marker's short piece on the trunk). Whatever cluster it fell in, a track never seen
// together with another and passing where that one sits in the frame of its bone is that
// marker: nothing else is where a marker is while it is gone.
#pragma once

#include <vector>

#include "calibrator/marker_clustering.h"
#include "calibrator/marker_sequence.h"

namespace mocap::calibrator {

struct TrackPieceOptions {
  // A piece passes within this distance of the other track's place on its bone (bone frame),
  // metres: the labelling's split-track radius (marker sets keep markers several centimetres
  // apart).
  double radius_m = 0.015;
  // Frames of the piece that must come within `radius_m`: one frame could be a limb passing ...
  int min_near_frames = 3;
  // ... and the share of the piece's frames that must: a piece of the marker sits at its place
  // while its bone holds still against the other track's, and passes it again and again while
  // it turns to and fro (the demo's wrist pieces: 37-44 % of their frames, a piece on the same
  // bone all), where a piece of another marker only passes by (2-15 % in the studio's seed-6
  // gym, whose pieces several tracks would take alike).
  double min_near_fraction = 0.25;
  // Share of the shorter track's frames that two tracks may share and still be pieces of one
  // marker: in a shared frame one of them holds a ghost or a stray point the labelling took (the
  // demo's take: 6 of the finger piece's 600 frames). Two markers worn together are seen
  // together in most frames.
  double max_shared_fraction = 0.02;
  // Tracks that still cover less than this fraction of the take after the merges are dropped: a
  // piece that joined no marker is a ghost the labelling followed or two markers' pieces joined
  // into one, and a bone or a model marker made of it tracks nothing (the labelling's own
  // threshold for a marker; the calibrator has it keep shorter pieces so that they can merge).
  double min_track_coverage = 0.1;
  // Tracks seen in fewer frames than this are neither merged nor dropped: they show no distance
  // variation (MarkerClusteringOptions::min_overlap_frames) and the calibrator sets them aside
  // as rare tracks, listed as unused.
  int min_piece_frames = 30;
  // MergePiecesByTurn: the longest gap between a bone's last frame and its next pieces' first,
  // seconds ...
  double max_hidden_s = 2.0;
  // ... the bone's pose before and after the gap taken in the frame that shows the most of its
  // tracks, within this long of the gap, seconds ...
  double pose_window_s = 0.5;
  // ... its angular velocity on either side taken over this long next to that pose, seconds ...
  double turn_rate_window_s = 0.1;
  // ... the turn that velocity predicts over the gap (the mean of the two sides) trusted only
  // while half their difference over the gap is at most this, radians (the studio's seed-1 body
  // hidden whole over frames 1911-2003 sets off at 3-6 rad/s from standing still: the prediction
  // leaves 0.41 rad to a swapped map of its two-marker bone, 2.73 to the true one) ...
  double max_rate_change_turn_rad = 0.5;
  // ... the largest turn left over the predicted one for a map to be taken by it, radians (with
  // every other map `min_turn_margin_rad` more); otherwise the least turn decides, as below ...
  double max_predicted_turn_rad = 0.6;
  // ... the largest turn of the bone over the gap, radians (the studio's seed-1 head: 0.88 over
  // its 92-frame gap, every other map 2.53; Kirk's two-marker foot 0.87-0.97, the mirror
  // 2.17-2.27) ...
  double max_turn_rad = 1.2;
  // ... and the largest for undoing a join the labelling made across such a gap, radians: the
  // labelling's join is evidence of its own (in the studio's exact seed-1 trajectories two rigid
  // groups hidden over frames 1911-2003 turn 2.1 rad by their true map and 1.0 by a swapped one;
  // Kirk's foot 1.16 by the swapped map it needs, 1.98 by the labelling's) ...
  double max_rejoin_turn_rad = 0.6;
  // ... how much more every other map that keeps the shape must turn it (the mirror of a
  // two-marker bone turns it by pi less the turn), radians: a wrong merge is worse than a split
  // ...
  double min_turn_margin_rad = 0.8;
  // ... the most tracks a bone's group may hold (the maps tried grow as its factorial) ...
  int max_turn_group = 6;
  // ... and the shortest gap in which none of a group's tracks is seen that the labelling's
  // joins across it are checked for, seconds.
  double min_hidden_s = 0.1;
};

// Merges every track into a track (of its own cluster or another, of three markers or more)
// that it is (almost) never seen with and whose place on that bone it passes within the radius,
// the nearest first (in a frame both hold a point, the track keeps its own); then drops the
// tracks that still cover too little. Removes the merged and dropped tracks from `sequence` and
// renumbers `clusters` (a merged track stays on the cluster of the track it joined; emptied
// clusters go). Returns the tracks merged or dropped.
int MergeTrackPiecesAcrossBones(const TrackPieceOptions& options, LabelledSequence* sequence,
                                std::vector<std::vector<int>>* clusters);

// A bone hidden whole for a moment (a foot in the other leg's shadow) comes back as new tracks for
// all its markers at once, and no marker of the bone bridges the gap: the pieces before and after
// are never seen together, the distance variations hold no evidence that they are one bone, and the
// clustering makes two bones of one (two left feet on one shank, which no template takes). Such
// pieces are told by the shape of the bone instead: tracks a and b are one marker when a triangle
// of a and two of its rigid partners is congruent with one of b and two of its rigid partners (mean
// distances within three standard deviations of their difference), every corresponding pair being
// two tracks (almost) never seen together that follow each other in the same order (or, all of
// them, the one inside a gap of the other: a limb's own exercise lost by the labelling and taken
// up again, its frames pieces of their own), and no other
// correspondence of the triangle fitting nearly as well; a track with two such matches that are not
// pieces of one marker themselves is left alone. Pieces with a partner in view on both sides are
// MergeTrackPiecesAcrossBones's. The other foot of a body has the same shape but is seen with the
// first, so it never matches. Pairs with a std of at most `rigid_std_m` are rigid partners. Merges
// run best-fitting first, joining groups only while all their tracks stay apart in time; the merged
// tracks are removed from `sequence` (indices renumbered in track order). Returns the tracks merged
// away.
int MergePiecesByShape(const DistanceVariation& variation, double rigid_std_m,
                       const TrackPieceOptions& options, LabelledSequence* sequence);

// A bone of two markers has no triangle for MergePiecesByShape and no frame for
// MergeTrackPiecesAcrossBones: when one of its markers is lost, the pieces before and after are
// placed only by their distance to the other, which stays in view. Tracks a and b are one marker
// when they are (almost) never seen together (in whatever order: the labelling may have joined
// a marker's first and last pieces around a middle one), at least one track is rigid
// with both (distance std at most `rigid_std_m`), and every track rigid with both keeps one mean
// distance to both (within three standard deviations of their difference, at least 2 mm, at
// most the radius). Pieces of two markers rarely sit at one distance from a common rigid partner
// within millimetres; a track with two such matches that are not pieces of one marker themselves
// (the partner of a piece seen only while its joint held still is rigid with both sides) is left
// alone. Merges as MergePiecesByShape does; returns the tracks merged away.
int MergePiecesByPartner(const DistanceVariation& variation, double rigid_std_m,
                         const TrackPieceOptions& options, LabelledSequence* sequence);

// A bone hidden whole whose markers make a (near-)symmetric shape (the head's rectangle of four
// markers, a two-marker foot) leaves MergePiecesByShape and MergePiecesByPartner a tie: every
// triangle fits its mirror image, and a two-marker bone has one distance. What is not symmetric is
// the bone's motion: over a short gap it turns little, and the mirror map turns it by half a turn
// (for two markers, by pi less the true turn). The tracks are grouped by rigidity (distance std at
// most `rigid_std_m`, seen in `min_piece_frames` or more, at most `max_turn_group` to a group); a
// group whose every track ends before every track of another starts, within `max_hidden_s`, maps
// onto it (the smaller group into the larger) by every map that keeps the mean distances (as
// MergePiecesByShape's triangles), and the map that turns the bone least from the last pose before
// the gap to the first after it (the frames within `pose_window_s` that show the most tracks; the
// rigid fit's rotation) is taken when it turns it at most `max_turn_rad` and every other map at
// least `min_turn_margin_rad` more. A bone that turns fast across the gap turns more by its true
// map than by its mirror: where its angular velocity measured on either side agrees
// (`max_rate_change_turn_rad`), the turn it predicts over the gap is taken off first, and the map
// that leaves at most `max_predicted_turn_rad` with every other map the margin more wins; the
// least raw turn decides only where no map does. Merges as MergePiecesByShape does. Before that,
// where the labelling bridged such a gap itself (no track of a group seen for `min_hidden_s` or
// more, all of them seen on both sides), it took the same tie, and the tails after the gap go to
// the tracks by the same test (distances within `radius_m` instead of the shape's means, the raw
// turn at most `max_rejoin_turn_rad`). Returns the tracks merged away and the tracks whose tails
// changed.
int MergePiecesByTurn(const DistanceVariation& variation, double rigid_std_m,
                      const TrackPieceOptions& options, LabelledSequence* sequence);

// Removes the tracks marked in `gone` from `sequence` and renumbers `clusters` to the tracks
// kept; clusters left empty go. For every step that merges or drops tracks after clustering.
void RemoveTracks(const std::vector<char>& gone, LabelledSequence* sequence,
                  std::vector<std::vector<int>>* clusters);

}  // namespace mocap::calibrator
