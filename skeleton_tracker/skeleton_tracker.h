// The skeleton tracker: labels an unordered, unlabelled 3D point cloud with the markers of one or
// more skeletons and fits every skeleton's pose, frame by frame, in real time (the paper's
// section 5). The pure core: it knows no bus and no file; the service shell and the batch tool
// feed it frames in order, so live and batch give the same answer on the same frames.
//
// Per frame and actor:
//  1. prediction: double exponential smoothing of every joint parameter and the root; an actor
//     without a track (first frame, or lost) is searched for in the whole volume with no prior,
//     starting from the skeleton's rest (T) pose;
//  2. rigid clique search per bone (RigidCliqueSearch) into a classification graph;
//  3. pruning against the prediction and the kinematic tables, and selection
//     (ClassificationGraph), with points that two actors both want given to the better fit;
//  4. filling in occluded inner chains whose end effector is seen (SolveChainSdls), after which
//     the chain's bones are searched again near their new place;
//  5. posture estimation (PostureFitter) on the labelled markers, then every model marker of the
//     fitted pose takes the nearest free point (one global assignment across actors), labels with
//     large residuals are dropped, and occluded markers become virtual markers;
//  6. per-bone re-acquisition, top-down, without the prediction: a bone with unlabelled markers
//     whose parent is posed takes free points on the spheres about its known joint centre that
//     match its marker distances (the root about a posed child's joint; a single marker within
//     the joint's limits); a rigid clique below an unposed parent is searched within the chain's
//     reach and taken when inverse kinematics reaches it; then the fit again. A joint with no
//     labelled marker below it keeps its prediction.
//
//   std::vector<model::Skeleton> skeletons = ...;    // one per actor
//   Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons, {});
//   TrackedFrame frame;
//   for (each frame) {
//     Status s = (*tracker)->Track(points, &frame);   // points: any order, metres
//     frame.actors[0].marker_point[m];                // input index labelled as marker m, or -1
//   }
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "services/base/status.h"
#include "services/model/skeleton.h"
#include "skeleton_tracker/tracker_options.h"

namespace mocap::tracker {

// One actor's result for one frame.
struct ActorFrame {
  // True while tracked; false when the actor could not be found in this frame (the rest then
  // holds the last estimate).
  bool tracking = false;
  // True when this frame found the actor without a prior (first frame or after a loss).
  bool acquired = false;
  // Joint parameters (kinematics.h layout), world_from_bone per bone (origin = joint centre).
  std::vector<double> parameters;
  std::vector<Eigen::Isometry3d> world_from_bone;
  // Per model marker: the index in the input frame of the point labelled with it, -1 when the
  // marker is occluded (then marker_position is the model's virtual marker).
  std::vector<int> marker_point;
  std::vector<Eigen::Vector3d> marker_position;
  // Per model marker, confidence in [0, 1] that its label is right (0 for a virtual marker).
  std::vector<float> confidence;
  int labelled = 0;
  // RMS distance between labelled points and their fitted model markers, metres.
  double alignment_rms_m = 0;
};

// Time spent per stage in the last frame, microseconds (all actors).
struct TrackerSummary {
  double prepare_us = 0;      // validating points, distance matrix
  double prediction_us = 0;
  double clique_search_us = 0;
  double pruning_us = 0;      // classification graph and conflicts between actors
  double fill_in_us = 0;
  double posture_us = 0;      // fits and labelling
  double total_us = 0;
  int points = 0;             // valid points in the frame
  int rejected_points = 0;    // NaN or out of range
  int hypotheses = 0;
};

struct TrackedFrame {
  std::vector<ActorFrame> actors;
  // Per input point: the actor that labelled it and its model marker, -1 for an unlabelled one
  // (a ghost, or a marker of no loaded skeleton).
  std::vector<int> point_actor;
  std::vector<int> point_marker;
  TrackerSummary summary;
};

class SkeletonTracker {
 public:
  // Builds the tracker for these actors (their skeletons' names must be unique). Errors name the
  // skeleton or the option that is wrong.
  static Result<std::unique_ptr<SkeletonTracker>> Create(std::vector<model::Skeleton> skeletons,
                                                         const TrackerOptions& options = {});
  ~SkeletonTracker();

  // Tracks one frame. `points` in metres, in any order; non-finite or absurd points are ignored
  // and never labelled. Errors (frame too large) leave every actor's state unchanged and `out`
  // describing a frame in which nobody was tracked. Allocates nothing once `out` has its sizes.
  Status Track(std::span<const Eigen::Vector3d> points, TrackedFrame* out);

  // Forgets every track: the next frame searches the whole volume.
  void Reset();

  int actor_count() const;
  // The actor's skeleton as tracked: marker offsets follow the markers seen (offset adaptation).
  const model::Skeleton& skeleton(int actor) const;
  const TrackerOptions& options() const;

 private:
  SkeletonTracker();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::tracker
