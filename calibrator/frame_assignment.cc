#include "calibrator/frame_assignment.h"

#include <algorithm>
#include <limits>

namespace mocap::calibrator {
namespace {

// The cost of a pair that is no candidate: far above any sum of real costs in a group.
constexpr double kForbidden = 1e9;

}  // namespace

void FrameAssignment::Reset(int tracks, int points) {
  tracks_ = tracks;
  points_ = points;
  candidates_.clear();
  point_of_track_.assign(tracks, -1);
  parent_.resize(tracks + points);
  for (int i = 0; i < tracks + points; ++i) parent_[i] = i;
  local_.assign(tracks + points, -1);
}

int FrameAssignment::Find(int node) {
  while (parent_[node] != node) {
    parent_[node] = parent_[parent_[node]];
    node = parent_[node];
  }
  return node;
}

void FrameAssignment::AddCandidate(int track, int point, double cost) {
  candidates_.push_back({track, point, cost});
  const int a = Find(track), b = Find(tracks_ + point);
  if (a != b) parent_[a] = b;
}

void FrameAssignment::Solve() {
  order_.resize(candidates_.size());
  for (size_t i = 0; i < candidates_.size(); ++i) order_[i] = static_cast<int>(i);
  // Group roots, computed once (Find compresses paths, so the sort must not call it).
  std::vector<int>& root = root_;
  root.resize(candidates_.size());
  for (size_t i = 0; i < candidates_.size(); ++i) root[i] = Find(candidates_[i].track);
  std::sort(order_.begin(), order_.end(), [&](int a, int b) { return root[a] < root[b]; });
  std::vector<int>& group = group_candidates_;
  for (size_t i = 0; i < order_.size();) {
    size_t j = i;
    while (j < order_.size() && root[order_[j]] == root[order_[i]]) ++j;
    if (j - i == 1) {
      const Candidate& c = candidates_[order_[i]];
      point_of_track_[c.track] = c.point;
    } else {
      group.assign(order_.begin() + i, order_.begin() + j);
      SolveGroup(group);
    }
    i = j;
  }
}

void FrameAssignment::SolveGroup(const std::vector<int>& group_candidates) {
  group_tracks_.clear();
  group_points_.clear();
  for (int c : group_candidates) {
    const Candidate& x = candidates_[c];
    if (local_[x.track] < 0) {
      local_[x.track] = static_cast<int>(group_tracks_.size());
      group_tracks_.push_back(x.track);
    }
    if (local_[tracks_ + x.point] < 0) {
      local_[tracks_ + x.point] = static_cast<int>(group_points_.size());
      group_points_.push_back(x.point);
    }
  }
  // Rows: the group's tracks; columns: its points, then one slack column per track (cost 1: the
  // track goes without a point). 1-based, as the classic formulation of the Hungarian method.
  const int n = static_cast<int>(group_tracks_.size());
  const int m = static_cast<int>(group_points_.size()) + n;
  cost_.assign(static_cast<size_t>(n + 1) * (m + 1), kForbidden);
  auto cost = [&](int row, int col) -> double& { return cost_[static_cast<size_t>(row) * (m + 1) + col]; };
  for (int r = 1; r <= n; ++r)
    for (int c = static_cast<int>(group_points_.size()) + 1; c <= m; ++c) cost(r, c) = 1.0;
  for (int c : group_candidates) {
    const Candidate& x = candidates_[c];
    cost(local_[x.track] + 1, local_[tracks_ + x.point] + 1) = x.cost;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  u_.assign(n + 1, 0);
  v_.assign(m + 1, 0);
  std::vector<int>& row_of_col = row_of_col_;
  row_of_col.assign(m + 1, 0);
  way_.assign(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    row_of_col[0] = i;
    int j0 = 0;
    min_v_.assign(m + 1, kInf);
    visited_.assign(m + 1, 0);
    do {
      visited_[j0] = 1;
      const int i0 = row_of_col[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (visited_[j]) continue;
        const double reduced = cost(i0, j) - u_[i0] - v_[j];
        if (reduced < min_v_[j]) {
          min_v_[j] = reduced;
          way_[j] = j0;
        }
        if (min_v_[j] < delta) {
          delta = min_v_[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (visited_[j]) {
          u_[row_of_col[j]] += delta;
          v_[j] -= delta;
        } else {
          min_v_[j] -= delta;
        }
      }
      j0 = j1;
    } while (row_of_col[j0] != 0);
    do {
      const int j1 = way_[j0];
      row_of_col[j0] = row_of_col[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= static_cast<int>(group_points_.size()); ++j) {
    const int r = row_of_col[j];
    if (r > 0 && cost(r, j) < kForbidden) point_of_track_[group_tracks_[r - 1]] = group_points_[j - 1];
  }
  for (int t : group_tracks_) local_[t] = -1;
  for (int p : group_points_) local_[tracks_ + p] = -1;
}

}  // namespace mocap::calibrator
