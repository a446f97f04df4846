// The classification graph of one actor in one frame (paper 5.1 steps 2-3, 5.4): hypotheses as
// vertices, one list per bone; edges between hypotheses of adjacent bones (parent and child) that
// are geometrically compatible:
//  - they share no point;
//  - every distance between a marker of one and a marker of the other lies in the joint's
//    precomputed [d_min, d_max] (Figure 5), and every triple passes the multi-marker tables
//    (Figure 6);
//  - when both give a full bone pose, they put the joint centre in the same place.
// Kinematic pruning then keeps a hypothesis only in a consistent combination: since the skeleton
// is a tree, the best consistent choice of at most one hypothesis per bone (by score, with a bonus
// per satisfied edge) is found exactly by dynamic programming over the tree. Points used twice
// inside the actor by non-adjacent bones are resolved by dropping the weaker hypothesis and
// choosing again.
#pragma once

#include <vector>

#include "skeleton_tracker/actor_model.h"
#include "skeleton_tracker/frame_cloud.h"
#include "skeleton_tracker/tracker_options.h"

namespace mocap::tracker {

class ClassificationGraph {
 public:
  // Sizes the per-bone lists for up to `max_hypotheses` each.
  void Prepare(const ActorModel& model, int max_hypotheses);
  void Clear();
  std::vector<Hypothesis>& hypotheses(int bone) { return hypotheses_[bone]; }
  const std::vector<Hypothesis>& hypotheses(int bone) const { return hypotheses_[bone]; }

  // True when `parent` (a hypothesis of bone P) and `child` (of a child bone of P) may both hold.
  static bool Compatible(const ActorModel& model, const FrameCloud& cloud, const Hypothesis& parent,
                         const Hypothesis& child, const TrackerOptions& options);

  // Computes the edges, then chooses. Afterwards selected(b) is the index of bone b's chosen
  // hypothesis or -1. Returns the number of bones with a selection.
  int Select(const ActorModel& model, const FrameCloud& cloud, const TrackerOptions& options);
  // Chooses again after hypotheses were excluded (edges are kept).
  int Reselect(const ActorModel& model);
  int selected(int bone) const { return selected_[bone]; }
  const Hypothesis* selection(int bone) const {
    return selected_[bone] < 0 ? nullptr : &hypotheses_[bone][selected_[bone]];
  }
  // Sum of the selected hypotheses' scores.
  double total_score() const { return total_score_; }
  // Number of edges tested in the last Select (for the statistics).
  int edges_tested() const { return edges_tested_; }

 private:
  int Solve(const ActorModel& model);
  bool ResolveSharedPoints(const ActorModel& model);

  int width_ = 0;  // options per bone: none + hypotheses
  std::vector<std::vector<Hypothesis>> hypotheses_;
  // Per child bone b: compatibility of (parent option, child option), width_ x width_.
  std::vector<std::vector<uint8_t>> compatible_;
  std::vector<double> best_;    // bone x option: best subtree score with that option
  std::vector<int> argbest_;    // child bone x parent option: best child option
  std::vector<int> selected_;
  std::vector<int> point_bone_;  // scratch for shared-point resolution
  double total_score_ = 0;
  int edges_tested_ = 0;
};

}  // namespace mocap::tracker
