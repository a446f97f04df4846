// One frame's association of tracked markers with the points of a cloud, for pass 1 of marker
// labelling (marker_labelling.h).
//
// Every track has a prediction and a gate; a (track, point) pair inside the gate is a candidate
// with the cost (distance / gate)^2, and a track left without a point costs 1 (the gate's edge).
// Greedy nearest-first association swaps two markers that pass close to each other when one
// prediction is off (a foot flicking at 10 m/s): the nearest pair is taken first and the other
// track is left with the wrong point or none. Instead, the candidates are split into connected
// groups (tracks and points linked by candidates) and each group that has a choice at all is
// solved exactly as a minimum-cost assignment (Hungarian method with one slack column per track).
// Groups are nearly always one track and one point, which cost nothing extra.
//
//   FrameAssignment assignment;
//   assignment.Reset(tracks, points);
//   assignment.AddCandidate(t, p, cost);        // cost in [0, 1)
//   assignment.Solve();                          // assignment.point_of_track()[t], -1: none
#pragma once

#include <vector>

namespace mocap::calibrator {

class FrameAssignment {
 public:
  // Starts a frame with `tracks` tracks and `points` points; keeps the buffers of earlier frames.
  void Reset(int tracks, int points);
  // `cost` in [0, 1): (distance / gate)^2 of point `point` for track `track`.
  void AddCandidate(int track, int point, double cost);
  // Solves every group; afterwards point_of_track()[t] is t's point or -1.
  void Solve();
  const std::vector<int>& point_of_track() const { return point_of_track_; }

 private:
  struct Candidate {
    int track, point;
    double cost;
  };
  int Find(int node);
  void SolveGroup(const std::vector<int>& group_candidates);

  int tracks_ = 0, points_ = 0;
  std::vector<Candidate> candidates_;
  std::vector<int> point_of_track_;
  // Union-find over tracks (0..tracks-1) and points (tracks..tracks+points-1).
  std::vector<int> parent_;
  // Candidates sorted by group, and the working arrays of one group's Hungarian solve.
  std::vector<int> order_, root_, group_candidates_, group_tracks_, group_points_, local_;
  std::vector<double> cost_, u_, v_, min_v_;
  std::vector<int> row_of_col_, way_;
  std::vector<char> visited_;
};

}  // namespace mocap::calibrator
