// What the tracker precomputes for one skeleton when it loads ("it loads the skeleton and
// optimizes the internal representation", paper 3.2): the marker distance tables, every bone's
// chain of ancestors, and the local index of every marker on its bone. Immutable while tracking
// but for the offset adaptation (marker offsets, their bone tables and range tolerances).
#pragma once

#include <vector>

#include "services/base/status.h"
#include "services/model/marker_distance_tables.h"
#include "services/model/skeleton.h"
#include "skeleton_tracker/tracker_options.h"

namespace mocap::tracker {

struct ActorModel {
  model::Skeleton skeleton;
  model::MarkerDistanceTables tables;
  // Per bone: the bones from the root down to it (inclusive).
  std::vector<std::vector<int>> chain;
  // Per model marker: its index within its bone's markers.
  std::vector<int> marker_local;
  // Largest number of parameters along any chain (sizes the Jacobian blocks).
  int max_chain_parameters = 0;
  // Smallest rigid clique searched for without a prior: 3 when at least two bones carry three
  // markers or more (a pair of distances anywhere in the volume is too weak a clue; the bones
  // with fewer markers are found from the fitted pose), else 2.
  int initialising_clique_markers = 3;
  // Tolerances from the skeleton's measured non-rigidity (TrackerOptions::spread_*): per bone
  // its sigma (as in its distance table), largest alignment RMS and the range tolerance across
  // its joint with the parent; per model marker its label, reject and unambiguous-point radius
  // (0 when its spread is unknown); the largest label
  // radius; the actor's largest tracking RMS. Equal to the fixed options when nothing is known.
  std::vector<double> bone_sigma, bone_alignment_rms, joint_range_tolerance;
  std::vector<double> label_radius, reject_radius, unambiguous_radius;
  double widest_label_radius = 0;
  double max_tracking_rms = 0;

  // Checks that `skeleton` can be tracked (a root, at most kMaxBoneMarkers markers per bone that
  // take part in cliques, at least one marker) and builds the tables. Errors name the skeleton.
  static Result<ActorModel> Build(model::Skeleton skeleton, const TrackerOptions& options);
  // Sets the tolerances above from the skeleton's spreads (the tables are built).
  void SetTolerances(const model::Skeleton& skeleton, const TrackerOptions& options);
};

}  // namespace mocap::tracker
