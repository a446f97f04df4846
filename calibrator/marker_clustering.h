// Step 2 of skeleton calibration (paper section 4): group the labelled markers into bones.
//
// Markers fixed to one bone keep their mutual distances while the body moves; markers on
// different bones do not. The distance-variation matrix (standard deviation over the sequence of
// every pairwise distance) holds that structure. Each marker is embedded by its row of that
// matrix, squashed as 1 - exp(-std / scale) so that the few large variations do not dominate, and
// the rows are clustered with k-means++ (Arthur & Vassilvitskii 2007; the paper prefers it to the
// spectral clustering of Kirk et al. 2005). Because the rows hold variations, not positions, a
// wide cluster (chest markers 30 cm apart) and a tight one (three wrist markers) look alike.
//
// For every k the better (more rigid) of k-means++ and a complete-linkage agglomeration of the
// std matrix is kept; a clustering's rigidity is the largest distance std inside any cluster.
// The number of bones comes from the data: the fewest clusters that are rigid at the data's own
// noise level (sensor noise plus soft tissue, measured as the std of each marker to its most
// rigid partner), so that a marker which barely moves relative to a bone stays on it and one
// that moves a little more (the finger marker across the wrist) becomes its own bone.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "calibrator/marker_sequence.h"
#include "services/base/status.h"

namespace mocap::calibrator {

// Pairwise distance statistics over the frames in which both markers were seen.
struct DistanceVariation {
  Eigen::MatrixXd mean;     // metres
  Eigen::MatrixXd stddev;   // metres; +inf where the markers were seen together too rarely
  Eigen::MatrixXi count;    // frames seen together
};

DistanceVariation ComputeDistanceVariation(const LabelledSequence& sequence,
                                           int min_overlap_frames);

struct MarkerClusteringOptions {
  // Frames two markers must be seen together for their distance variation to count.
  int min_overlap_frames = 30;
  // When > 0, the largest distance std allowed inside a bone (metres), instead of choosing k from
  // the data.
  double rigidity_threshold_m = 0;
  // Clusterings with a larger intra-bone std than this are never chosen, metres.
  double max_rigid_std_m = 0.02;
  // Rigidity below this counts as this when looking for the drop: the noise level of markers on
  // one bone (sensor noise and soft tissue), metres.
  double noise_floor_m = 0.002;
  // The bones are the fewest clusters whose largest intra-bone std is at most this times the
  // noise level (the median over markers of the std to their most rigid partner). Only when no
  // clustering is that rigid is k taken at the sharpest drop of rigidity.
  double noise_ratio = 1.6;
  // A drop in rigidity must be at least this ratio to mark the true k.
  double min_rigidity_drop = 1.6;
  // Soft-tissue merge (MergeSoftTissueSplits): two clusters are one bone when a rigid fit of their
  // union leaves a residual at most this many times the recording's own one-bone residual (the
  // median fit residual of its clusters of three or more markers). A joint that moves through
  // its range leaves residuals of centimetres; skin sliding and a bending trunk a few millimetres
  // more than a bone's own.
  double union_fit_ratio = 1.75;
  // Frames (evenly spread over the sequence) on which those rigid fits are made.
  int union_fit_frames = 600;
  // TracksOffTheirFrame: a track is off its bone when its residual in the rigid frame of the
  // bone's other tracks is more than this many times the median of the members' own such
  // residuals. The studio's gym: a foot marker on the pelvis 19-21 mm against the pelvis's own
  // 4.5-6 mm (3.5-4.2 times); the members of a bone within 1.2 times their median, of a foot and
  // shank that moved as one 1.7.
  double off_frame_ratio = 2.5;
  // JudgeTracksOffTheirFrame: such a track follows a candidate bone only when its residual in
  // that bone's frame is at most this many times the median of the bone's members' own...
  double follow_ratio = 1.5;
  // ...and that ratio is at most this fraction of every other candidate's (and of its own
  // bone's): a leg whose joints barely turned gives a foot marker several frames it follows
  // nearly alike, and then none of them is evidence.
  double follow_margin = 0.5;
  // k-means++ restarts per k; the lowest inertia wins.
  int restarts = 16;
  // Seed of the pseudo-random seeding (runs are reproducible).
  uint64_t seed = 20050620;
  // Run k-means++ and the refinement over the markers in a canonical order (by their sorted rows
  // of distance std) rather than in track order: the clustering then does not depend on the
  // order of the tracks.
  bool order_invariant = true;
};

struct MarkerClusteringSummary {
  int bones = 0;
  // Largest distance std inside a bone and smallest "closest pair" std between two bones (m).
  double max_intra_std_m = 0;
  double min_inter_std_m = 0;
  // Rigidity (largest intra-cluster std, metres) of the best clustering for k = 1, 2, ...
  std::vector<double> rigidity_by_k;
  // The noise level of a rigid pair (see noise_ratio), metres.
  double noise_std_m = 0;
  // The scale of the embedding, metres.
  double embedding_scale_m = 0;
  // The soft-tissue merge: clusters before it, the one-bone residual it compares with (metres)
  // and the residual of each merge made, in order (metres).
  int bones_before_merge = 0;
  double one_bone_fit_m = 0;
  std::vector<double> merge_fits_m;
  std::vector<std::string> warnings;
};

struct MarkerClusters {
  // bone_of_marker[m] in 0..bone_count-1.
  std::vector<int> bone_of_marker;
  std::vector<std::vector<int>> markers_of_bone;
  int bone_count() const { return static_cast<int>(markers_of_bone.size()); }
};

// The noise level of a rigid pair: the median over markers of the distance std to their most
// rigid partner (nearly always a marker of their own bone); `fallback_m` when no pair was seen.
double PairNoiseLevel(const Eigen::MatrixXd& stddev, double fallback_m);

Result<MarkerClusters> ClusterMarkers(const DistanceVariation& variation,
                                      const MarkerClusteringOptions& options,
                                      MarkerClusteringSummary* summary);

// Real soft tissue makes the markers of one bone look less rigid than sensor noise alone, and a
// rigidity threshold taken at the data's noise level then splits a trunk or a shank into pieces.
// This undoes such splits with a model that does not depend on a cluster's spatial size: clusters
// are merged, the best-fitting pair first, while a rigid fit of the union leaves at most
// `union_fit_ratio` times the residual of the recording's own rigid clusters. Returns the merges
// made; `summary` (if given) receives the figures.
int MergeSoftTissueSplits(const LabelledSequence& sequence, const MarkerClusteringOptions& options,
                          std::vector<std::vector<int>>* markers_of_bone,
                          MarkerClusteringSummary* summary);

// A cluster holds its tracks by evidence only where pairs of them were seen together: two pieces
// of different markers never seen together have no distance variation, and the clustering puts
// them wherever the embedding's "unknown" happens to land (a foot marker's piece with a head
// marker's piece). Every cluster is split into the groups its tracks form when joined by the
// pairs with a finite distance std (seen together often enough), or by `one_marker` (when given:
// two tracks that are pieces of one marker by other evidence, one continuing the other where it
// ended); a track rigid with one marker of the group is on it by evidence, a group joined to the
// rest by no pair is not. Tracks of one marker that are never seen together still stay together
// when both are seen with a third. Returns the clusters added.
int SplitClustersWithoutEvidence(const Eigen::MatrixXd& stddev,
                                 const std::function<bool(int, int)>& one_marker,
                                 std::vector<std::vector<int>>* markers_of_bone);

// Distances hold little evidence of a joint that barely turned: a foot marker a metre below the
// pelvis keeps its distances to the pelvis's markers within the noise while the hip swings a
// degree or two (the foot moves on a sphere about the hip, and the pelvis's markers sit near its
// centre), and the clustering may put it on the pelvis. In the pelvis's frame the same swing
// moves it by centimetres. Returns, for every bone of four tracks or more, the track (if any)
// whose RMS residual in the rigid frame of the bone's other tracks is the largest and more than
// `options.off_frame_ratio` times the median of the members' such residuals (fits on
// `options.union_fit_frames` evenly spread frames); `ratio` (if given) receives each one's
// residual over that median. At most one per bone: a second is judged once the first is gone.
std::vector<int> TracksOffTheirFrame(const LabelledSequence& sequence,
                                     const MarkerClusteringOptions& options,
                                     const std::vector<std::vector<int>>& markers_of_bone,
                                     std::vector<double>* ratio);

// How closely a track follows the rigid frame of a bone: its RMS residual there (at its mean
// place in the frame) and the median of the bone's members' own residuals, each in the frame of
// the bone's other members. members_m is +inf for a bone of fewer than four markers (no frame of
// three others to measure a member in), residual_m for one of fewer than three.
struct FrameFollowing {
  int bone = -1;
  double residual_m = 0;
  double members_m = 0;
  double ratio() const { return residual_m / members_m; }
};

// One track found off its bone's frame (TracksOffTheirFrame) and the frame it follows.
struct OffFrameTrack {
  int track = -1;
  int from_bone = -1;
  // The candidate bone whose frame it clearly follows; -1 when none does.
  int follows_bone = -1;
  // Its residual in its own bone's frame over the median of that bone's members'.
  double ratio_here = 0;
  // How it follows every candidate bone, best first.
  std::vector<FrameFollowing> candidates;
};

FrameFollowing FollowFrame(const LabelledSequence& sequence, const std::vector<int>& bone,
                           int track, int frames);

// The distances cannot place a track far down a limb whose joints barely turned (a foot marker
// on the pelvis), a bone's frame can: every track TracksOffTheirFrame finds is compared with the
// frames of `candidates_of_bone[b]` for the bone b it is on (the bones that may hold it: the
// bones below it in the structure, the limb it hangs from), those of four markers or more. It
// follows the one whose frame leaves it at most `follow_ratio` times that bone's members' own
// residual, when that ratio is at most `follow_margin` times every other candidate's and its
// own bone's; else none. Nothing is moved: moving such a track into the frame it follows made
// the studio's gym worse (that frame was a foot fused with its shank), so the calibration names
// it in a warning. Returns every track judged.
std::vector<OffFrameTrack> JudgeTracksOffTheirFrame(
    const LabelledSequence& sequence, const MarkerClusteringOptions& options,
    const std::vector<std::vector<int>>& candidates_of_bone,
    const std::vector<std::vector<int>>& markers_of_bone);

// For every bone (0..bone_count-1) the bones below it in a tree given by its (parent, child)
// edges: the children, theirs, and so on.
std::vector<std::vector<int>> BonesBelow(int bone_count,
                                         const std::vector<std::pair<int, int>>& parent_child);

// The largest per-marker RMS residual (metres, unbiased for the six degrees of freedom of the
// fit) of one rigid fit of `markers` on `frames` evenly spread frames; +inf when they define no
// frame (fewer than three markers, or too few frames seen).
double RigidUnionFit(const LabelledSequence& sequence, const std::vector<int>& markers,
                     int frames);

// A marker on a joint's axis keeps its distances to the markers of both bones, and the
// clustering may put it on either: a thigh left with one marker (LTHI) because the knee marker
// went to the shank cannot carry the shank. A bone of one marker therefore takes the marker of
// another bone that is rigid with it; the move to the parent after the structure is known
// (MoveJointMarkersToParents) undoes it where the one-marker bone is really a leaf (a hand
// taking a wrist marker). The moves are made most rigid pair first over all one-marker bones at
// once (each marker moved at most once), so that the result does not depend on the order of the
// bones: taken bone by bone, a hand that came first took the wrist marker the upper arm needed
// more (on 85_12 RFIN-RWRA 6.4 mm std against RUPA-RELB 5.0 mm), and the upper arm then took the
// shoulder marker of the trunk. A partner is rigid when their distance std is below `rigid_std`.
// A bone of three keeps its markers (its frame); a bone of two gives one only when no bone of
// four or more holds a rigid partner: it is left a lone marker itself.
void AbsorbIntoSingletons(const Eigen::MatrixXd& stddev, double rigid_std,
                          std::vector<std::vector<int>>* bones);

// Complete-linkage agglomeration on the distance std `s` (markers × markers, +inf where a pair
// was never seen together): from one marker per cluster, the two clusters whose worst pair is
// the smallest merge first. by_k[k] (by_k sized n + 1) receives the clustering into k clusters.
void Agglomerate(const Eigen::MatrixXd& s, std::vector<std::vector<std::vector<int>>>* by_k);

// k-means++ (seeding by D^2 sampling, then Lloyd iterations) of the rows of `points`; the best of
// `restarts` runs by inertia. Returns the cluster of every row.
std::vector<int> KMeansPlusPlus(const Eigen::MatrixXd& points, int k, int restarts, uint64_t seed,
                                double* inertia);

// A canonical rank of every marker that does not depend on the row order: markers sorted by
// their row of `s` (the std to every other marker, sorted ascending), lexicographically; markers
// with equal rows keep their index order (nothing else tells them apart).
std::vector<int> CanonicalOrder(const Eigen::MatrixXd& s);

// KMeansPlusPlus of the rows (and, for a square matrix, the columns) taken in canonical order
// (`rank` from CanonicalOrder): permuting the rows, and `rank` with them, permutes the result
// alike.
std::vector<int> KMeansPlusPlusInOrder(const Eigen::MatrixXd& points, const std::vector<int>& rank,
                                       int k, int restarts, uint64_t seed, double* inertia);

}  // namespace mocap::calibrator
