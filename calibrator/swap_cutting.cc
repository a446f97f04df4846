#include "calibrator/swap_cutting.h"

#include <algorithm>

#include "calibrator/pair_stats.h"

namespace mocap::calibrator {
namespace {

// Distance statistics of one fragment to the others on both sides of one of its coasting gaps:
// over `kWindow` frames (rigidity) and the `kNear` frames next to the gap (what a rigid partner's
// distance became).
struct GapSides {
  static constexpr int kWindow = 60, kNear = 5;
  PairStats before, after, near_before, near_after;
};

// Whether fragment `f`'s gap [g0, g1] joins two different markers; `at_frame` lists the
// fragments seen in each frame, `sides` is scratch indexed by fragment.
bool IsSwap(const std::vector<Fragment>& fragments, int f, int g0, int g1,
            const std::vector<std::vector<int>>& at_frame, const MarkerLabellingOptions& o,
            std::vector<GapSides>* sides, std::vector<int>* touched) {
  const Fragment& fr = fragments[f];
  auto at = [&](int i, int frame) -> const Eigen::Vector3d& {
    return fragments[i].positions[frame - fragments[i].start];
  };
  touched->clear();
  const int from = std::max(fr.start, g0 - GapSides::kWindow);
  const int to = std::min(fr.end(), g1 + GapSides::kWindow);
  for (int frame = from; frame <= to; ++frame) {
    if (frame >= g0 && frame <= g1) continue;
    const Eigen::Vector3d& p = at(f, frame);
    if (!IsPresent(p)) continue;
    const bool is_before = frame < g0;
    const bool near = is_before ? frame >= g0 - GapSides::kNear : frame <= g1 + GapSides::kNear;
    for (int r : at_frame[frame]) {
      if (r == f) continue;
      GapSides& s = (*sides)[r];
      if (s.before.n + s.after.n == 0) touched->push_back(r);
      const double d = (at(r, frame) - p).norm();
      (is_before ? s.before : s.after).Add(d);
      if (near) (is_before ? s.near_before : s.near_after).Add(d);
    }
  }
  // Clearly rigid: half the joining threshold, as a partner across a joint that moves slowly
  // looks nearly rigid over a second and then, across the gap, seems to jump.
  auto rigid = [&](const PairStats& p) {
    return p.n >= o.min_overlap_frames && p.stddev() < 0.5 * o.rigid_distance_std_m;
  };
  int agree = 0, broken = 0, compared = 0;
  for (int r : *touched) {
    GapSides& s = (*sides)[r];
    const bool rb = rigid(s.before), ra = rigid(s.after);
    // A partner rigid on one side whose distance right across the gap is the same (the marker's
    // bone) or clearly another (a bone the new point is not on).
    const int enough = 3;
    for (int side = 0; side < 2; ++side) {
      const PairStats& rigid_side = side == 0 ? s.before : s.after;
      const PairStats& across = side == 0 ? s.near_after : s.near_before;
      if (!(side == 0 ? rb : ra) || across.n < enough) continue;
      ++compared;
      const double diff = std::abs(rigid_side.mean() - across.mean());
      agree += diff < o.join_tolerance_m;
      broken += diff > 2 * o.join_tolerance_m;
    }
    s = GapSides{};
  }
  // No partner keeps its distance, and most of those compared jump.
  return agree == 0 && broken >= o.min_join_support && 2 * broken > compared;
}

// Whether fragment `fr`'s coasting gap [g0, g1] cannot be one marker's motion: the point after it
// is far from where the speed before the gap leads, and the point before it far from where the
// speed after the gap leads back. A limb's acceleration changes a step by at most `swap_jump_m`
// a frame (the jump test above), so over the k + 1 steps across a gap of k frames a marker
// leaves the straight line by at most half that times (k + 1)^2; another marker that reappeared
// near the prediction (a foot's marker taking over its neighbour's track while the whole foot,
// every rigid partner, is hidden) misses on both sides. Needs two seen frames on either side.
bool BreaksItsMotion(const Fragment& fr, int g0, int g1, const MarkerLabellingOptions& o) {
  if (g0 - 2 < fr.start || g1 + 2 > fr.end()) return false;
  auto at = [&](int frame) -> const Eigen::Vector3d& { return fr.positions[frame - fr.start]; };
  const Eigen::Vector3d &b0 = at(g0 - 2), &b1 = at(g0 - 1), &a0 = at(g1 + 1), &a1 = at(g1 + 2);
  if (!IsPresent(b0) || !IsPresent(b1) || !IsPresent(a0) || !IsPresent(a1)) return false;
  const double steps = g1 - g0 + 2;
  const double bound = 0.5 * o.swap_jump_m * steps * steps;
  const double forward = (a0 - (b1 + steps * (b1 - b0))).norm();
  const double backward = (b1 - (a0 - steps * (a1 - a0))).norm();
  return forward > bound && backward > bound;
}

}  // namespace

int CutAtSwaps(std::vector<Fragment>* fragments, int frame_count,
               const MarkerLabellingOptions& o) {
  std::vector<Fragment>& all = *fragments;
  std::vector<std::vector<int>> at_frame(frame_count);
  for (int i = 0; i < static_cast<int>(all.size()); ++i)
    for (int f = all[i].start; f <= all[i].end(); ++f)
      if (IsPresent(all[i].positions[f - all[i].start])) at_frame[f].push_back(i);
  std::vector<GapSides> sides(all.size());
  std::vector<int> touched;
  // Per fragment, the first frame after each gap that joins two markers; the fragments stay
  // whole until all are examined (at_frame indexes them).
  std::vector<std::vector<int>> cut_at(all.size());
  int cuts = 0;
  for (int i = 0; i < static_cast<int>(all.size()); ++i) {
    const Fragment& fr = all[i];
    if (static_cast<int>(fr.positions.size()) < 2 * o.min_overlap_frames) continue;
    for (int f = fr.start + 1; f < fr.end(); ++f) {
      if (IsPresent(fr.positions[f - fr.start])) {
        // A jump between two seen frames: the tracker may have changed points without a gap
        // (a ghost sitting where the marker reappeared, the next marker taking over where this
        // one vanished); examined as an empty gap before frame f.
        // The second difference of the frame after a cut straddles the same jump.
        if (f < fr.start + 2 || (!cut_at[i].empty() && cut_at[i].back() == f - 1)) continue;
        const Eigen::Vector3d& p0 = fr.positions[f - 2 - fr.start];
        const Eigen::Vector3d& p1 = fr.positions[f - 1 - fr.start];
        const Eigen::Vector3d& p2 = fr.positions[f - fr.start];
        if (IsPresent(p0) && IsPresent(p1) && (p2 - 2 * p1 + p0).norm() > o.swap_jump_m &&
            IsSwap(all, i, f, f - 1, at_frame, o, &sides, &touched))
          cut_at[i].push_back(f);
        continue;
      }
      int g1 = f;
      while (!IsPresent(fr.positions[g1 + 1 - fr.start])) ++g1;
      if (BreaksItsMotion(fr, f, g1, o) || IsSwap(all, i, f, g1, at_frame, o, &sides, &touched))
        cut_at[i].push_back(g1 + 1);
      f = g1;
    }
    cuts += static_cast<int>(cut_at[i].size());
  }
  auto trim = [](Fragment* f) {
    while (!IsPresent(f->positions.back())) f->positions.pop_back();
  };
  const int k = static_cast<int>(all.size());
  for (int i = 0; i < k; ++i) {
    if (cut_at[i].empty()) continue;
    std::vector<int>& at = cut_at[i];
    at.push_back(all[i].end() + 1);
    for (size_t c = 0; c + 1 < at.size(); ++c) {
      Fragment piece{at[c], {}};
      piece.positions.assign(all[i].positions.begin() + (at[c] - all[i].start),
                             all[i].positions.begin() + (at[c + 1] - all[i].start));
      trim(&piece);
      all.push_back(std::move(piece));
    }
    all[i].positions.resize(at[0] - all[i].start);
    trim(&all[i]);
  }
  return cuts;
}

}  // namespace mocap::calibrator
