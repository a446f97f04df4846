#include "calibrator/fragment_tracking.h"

#include "calibrator/frame_assignment.h"

// The smoother's Eigen members are default-constructed (uninitialised) until the first Update,
// which always precedes any read; GCC cannot see that through the copies of a track.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "services/model/double_exponential_smoothing.h"

namespace mocap::calibrator {
namespace {

struct ActiveTrack {
  model::DoubleExponentialSmoother<Eigen::Vector3d> smoother;
  int fragment = -1;
  int missed = 0;
};

void CloseFragment(Fragment* fragment) {
  while (!fragment->positions.empty() && !IsPresent(fragment->positions.back()))
    fragment->positions.pop_back();
}

}  // namespace

std::vector<Fragment> TrackFragments(const PointCloudSequence& clouds,
                                     const MarkerLabellingOptions& o,
                                     MarkerLabellingSummary* summary) {
  std::vector<Fragment> fragments;
  std::vector<ActiveTrack> active, next;
  FrameAssignment assignment;
  std::vector<char> point_used, track_used;
  long long non_finite = 0;
  for (int f = 0; f < clouds.frame_count(); ++f) {
    const auto& points = clouds.frames[f];
    assignment.Reset(static_cast<int>(active.size()), static_cast<int>(points.size()));
    for (int t = 0; t < static_cast<int>(active.size()); ++t) {
      const ActiveTrack& track = active[t];
      const Eigen::Vector3d predicted = track.smoother.Predict(track.missed + 1);
      // The gate widens with the predicted step (see gate_speed_fraction).
      const double step = (track.smoother.Predict(1) - track.smoother.Current()).norm();
      const double gate =
          o.gate_m + o.gate_speed_fraction * step + o.gate_growth_m * track.missed;
      for (int p = 0; p < static_cast<int>(points.size()); ++p) {
        const double d = (points[p] - predicted).norm();
        if (d < gate) assignment.AddCandidate(t, p, (d / gate) * (d / gate));  // NaN: skipped
      }
    }
    assignment.Solve();
    point_used.assign(points.size(), 0);
    track_used.assign(active.size(), 0);
    for (int t = 0; t < static_cast<int>(active.size()); ++t) {
      const int p = assignment.point_of_track()[t];
      if (p < 0) continue;
      point_used[p] = track_used[t] = 1;
      ActiveTrack& track = active[t];
      track.smoother.Update(points[p]);
      track.missed = 0;
      fragments[track.fragment].positions.push_back(points[p]);
    }
    next.clear();
    for (int t = 0; t < static_cast<int>(active.size()); ++t) {
      ActiveTrack& track = active[t];
      if (!track_used[t]) {
        if (++track.missed > o.max_coast_frames) {
          CloseFragment(&fragments[track.fragment]);
          continue;
        }
        fragments[track.fragment].positions.push_back(MissingPoint());
      }
      next.push_back(track);
    }
    for (int p = 0; p < static_cast<int>(points.size()); ++p) {
      if (point_used[p]) continue;
      if (!points[p].allFinite()) {
        ++non_finite;
        continue;
      }
      ActiveTrack track;
      track.smoother = model::DoubleExponentialSmoother<Eigen::Vector3d>(o.smoothing_alpha);
      track.smoother.Update(points[p]);
      track.fragment = static_cast<int>(fragments.size());
      fragments.push_back({f, {points[p]}});
      next.push_back(track);
    }
    std::swap(active, next);
  }
  for (ActiveTrack& track : active) CloseFragment(&fragments[track.fragment]);
  if (non_finite > 0)
    summary->warnings.push_back(clouds.source + ": " + std::to_string(non_finite) +
                                " points with non-finite coordinates were ignored");
  return fragments;
}

}  // namespace mocap::calibrator
