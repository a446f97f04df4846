#include "calibrator/marker_labelling.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <cstdio>
#include <cstdlib>

// The smoother's Eigen members are default-constructed (uninitialised) until the first Update,
// which always precedes any read; GCC cannot see that through the copies of a track.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "services/model/double_exponential_smoothing.h"

namespace mocap::calibrator {
namespace {

// A run of frames in which the tracker followed one point; NaN where it coasted.
struct Fragment {
  int start = 0;
  std::vector<Eigen::Vector3d> positions;
  int end() const { return start + static_cast<int>(positions.size()) - 1; }
};

struct ActiveTrack {
  model::DoubleExponentialSmoother<Eigen::Vector3d> smoother;
  int fragment = -1;
  int missed = 0;
};

struct Candidate {
  double distance;
  int track;
  int point;
};

void CloseFragment(Fragment* fragment) {
  while (!fragment->positions.empty() && !IsPresent(fragment->positions.back()))
    fragment->positions.pop_back();
}

// Pass 1: frame-to-frame tracking into fragments.
std::vector<Fragment> TrackFragments(const PointCloudSequence& clouds,
                                     const MarkerLabellingOptions& o,
                                     MarkerLabellingSummary* summary) {
  std::vector<Fragment> fragments;
  std::vector<ActiveTrack> active, next;
  std::vector<Candidate> candidates;
  std::vector<char> point_used, track_used;
  long long non_finite = 0;
  for (int f = 0; f < clouds.frame_count(); ++f) {
    const auto& points = clouds.frames[f];
    candidates.clear();
    for (int t = 0; t < static_cast<int>(active.size()); ++t) {
      const Eigen::Vector3d predicted = active[t].smoother.Predict(active[t].missed + 1);
      const double gate = o.gate_m + o.gate_growth_m * active[t].missed;
      for (int p = 0; p < static_cast<int>(points.size()); ++p) {
        const double d = (points[p] - predicted).norm();
        if (d < gate) candidates.push_back({d, t, p});  // NaN compares false: skipped
      }
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
    point_used.assign(points.size(), 0);
    track_used.assign(active.size(), 0);
    for (const Candidate& c : candidates) {
      if (point_used[c.point] || track_used[c.track]) continue;
      point_used[c.point] = track_used[c.track] = 1;
      ActiveTrack& track = active[c.track];
      track.smoother.Update(points[c.point]);
      track.missed = 0;
      fragments[track.fragment].positions.push_back(points[c.point]);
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

// Sums over co-visible frames of the distance between two tracks. Tracks that are joined never
// share a frame, so the statistics of a joined track are the sums of its parts.
struct PairStats {
  double n = 0, sum = 0, sum2 = 0;
  double mean() const { return sum / n; }
  double stddev() const { return std::sqrt(std::max(0.0, sum2 / n - mean() * mean())); }
  void Add(const PairStats& o) {
    n += o.n;
    sum += o.sum;
    sum2 += o.sum2;
  }
};

struct Interval {
  int first, last;
};

// The joined tracks during pass 2.
class TrackJoiner {
 public:
  TrackJoiner(std::vector<Fragment> fragments, int frame_count, double rate_hz,
              const MarkerLabellingOptions& o)
      : o_(o), fragments_(std::move(fragments)), frame_count_(frame_count), rate_hz_(rate_hz) {
    const int k = static_cast<int>(fragments_.size());
    stats_.assign(static_cast<size_t>(k) * k, PairStats{});
    members_.resize(k);
    intervals_.resize(k);
    alive_.assign(k, 1);
    for (int i = 0; i < k; ++i) {
      members_[i] = {i};
      intervals_[i] = {{fragments_[i].start, fragments_[i].end()}};
    }
    AccumulateStats();
  }

  // min_support: rigid partners that must agree. With 1, only joins that are each side's only
  // candidate are made.
  int RigidityRound(int min_support, int* joins);
  int ContinuityRound(int* joins);
  LabelledSequence Result(MarkerLabellingSummary* summary) const;

 private:
  PairStats& S(int a, int b) { return stats_[static_cast<size_t>(a) * fragments_.size() + b]; }
  const PairStats& S(int a, int b) const {
    return stats_[static_cast<size_t>(a) * fragments_.size() + b];
  }
  void AccumulateStats();
  bool Disjoint(int a, int b) const;
  // Rigid partners that agree and disagree on a and b being one marker.
  void Agreement(int a, int b, int* support, int* contradict, double* error) const;
  void Merge(int into, int from);
  Eigen::Vector3d FirstPosition(int track) const;
  Eigen::Vector3d LastPosition(int track) const;

  const MarkerLabellingOptions& o_;
  std::vector<Fragment> fragments_;
  int frame_count_;
  double rate_hz_;
  std::vector<PairStats> stats_;
  std::vector<std::vector<int>> members_;
  std::vector<std::vector<Interval>> intervals_;
  std::vector<char> alive_;
};

void TrackJoiner::AccumulateStats() {
  std::vector<std::vector<int>> at_frame(frame_count_);
  for (int i = 0; i < static_cast<int>(fragments_.size()); ++i)
    for (int f = fragments_[i].start; f <= fragments_[i].end(); ++f)
      if (IsPresent(fragments_[i].positions[f - fragments_[i].start])) at_frame[f].push_back(i);
  for (int f = 0; f < frame_count_; ++f) {
    const auto& ids = at_frame[f];
    for (size_t x = 0; x < ids.size(); ++x) {
      const Eigen::Vector3d& px = fragments_[ids[x]].positions[f - fragments_[ids[x]].start];
      for (size_t y = x + 1; y < ids.size(); ++y) {
        const Eigen::Vector3d& py = fragments_[ids[y]].positions[f - fragments_[ids[y]].start];
        const double d = (px - py).norm();
        PairStats& s = S(ids[x], ids[y]);
        s.n += 1;
        s.sum += d;
        s.sum2 += d * d;
      }
    }
  }
  const int k = static_cast<int>(fragments_.size());
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b) S(b, a) = S(a, b);
}

bool TrackJoiner::Disjoint(int a, int b) const {
  for (const Interval& x : intervals_[a])
    for (const Interval& y : intervals_[b])
      if (x.first <= y.last && y.first <= x.last) return false;
  return true;
}

void TrackJoiner::Agreement(int a, int b, int* support, int* contradict, double* error) const {
  *support = *contradict = 0;
  *error = 0;
  // Only partners rigid with both fragments are evidence. A partner rigid with one fragment only
  // is none: over a short fragment, markers across a joint that happened to move little look
  // rigid; and a fragment of another bone gets no support from a's partners anyway.
  const double rigid = o_.rigid_distance_std_m;
  for (int r = 0; r < static_cast<int>(fragments_.size()); ++r) {
    if (!alive_[r] || r == a || r == b) continue;
    const PairStats& sa = S(a, r);
    const PairStats& sb = S(b, r);
    if (sa.n < o_.min_overlap_frames || sb.n < o_.min_overlap_frames) continue;
    const double da = sa.stddev(), db = sb.stddev();
    if (da < rigid && db < rigid) {
      // Agreement within the noise of these two distances; a clear disagreement only when the
      // means differ by much more than that.
      const double tolerance =
          std::min(o_.join_tolerance_m, std::max(0.002, 3 * std::max(da, db)));
      const double diff = std::abs(sa.mean() - sb.mean());
      if (diff < tolerance) {
        ++*support;
        *error += diff;
      } else if (diff > 2 * tolerance) {
        ++*contradict;
      }
    }
  }
}

void TrackJoiner::Merge(int into, int from) {
  const int k = static_cast<int>(fragments_.size());
  for (int r = 0; r < k; ++r) {
    S(into, r).Add(S(from, r));
    S(r, into) = S(into, r);
  }
  members_[into].insert(members_[into].end(), members_[from].begin(), members_[from].end());
  intervals_[into].insert(intervals_[into].end(), intervals_[from].begin(), intervals_[from].end());
  alive_[from] = 0;
}

int TrackJoiner::RigidityRound(int min_support, int* joins) {
  struct Join {
    int support;
    double error;
    int a, b;
  };
  std::vector<Join> candidates;
  const int k = static_cast<int>(fragments_.size());
  for (int a = 0; a < k; ++a) {
    if (!alive_[a]) continue;
    for (int b = a + 1; b < k; ++b) {
      if (!alive_[b] || !Disjoint(a, b)) continue;
      int support, contradict;
      double error;
      Agreement(a, b, &support, &contradict, &error);
      if (support >= min_support && 2 * contradict <= support &&
          (min_support > 1 || contradict == 0))
        candidates.push_back({support, error / support, a, b});
    }
  }
  // Best agreement first: with symmetric marker placements a wrong join can have as many
  // supporting partners as the right one, but not as small a disagreement.
  std::sort(candidates.begin(), candidates.end(), [](const Join& x, const Join& y) {
    return x.error < y.error;
  });
  std::vector<char> touched(k, 0);
  std::vector<int> options(k, 0);
  for (const Join& j : candidates) {
    ++options[j.a];
    ++options[j.b];
  }
  int made = 0;
  for (const Join& j : candidates) {
    if (touched[j.a] || touched[j.b]) continue;
    if (min_support <= 1 && (options[j.a] > 1 || options[j.b] > 1)) continue;
    touched[j.a] = touched[j.b] = 1;
    Merge(j.a, j.b);
    ++made;
  }
  *joins += made;
  return made;
}

Eigen::Vector3d TrackJoiner::FirstPosition(int track) const {
  int best = -1;
  for (int m : members_[track])
    if (best < 0 || fragments_[m].start < fragments_[best].start) best = m;
  return fragments_[best].positions.front();
}

Eigen::Vector3d TrackJoiner::LastPosition(int track) const {
  int best = -1;
  for (int m : members_[track])
    if (best < 0 || fragments_[m].end() > fragments_[best].end()) best = m;
  return fragments_[best].positions.back();
}

int TrackJoiner::ContinuityRound(int* joins) {
  const int k = static_cast<int>(fragments_.size());
  auto first = [&](int t) {
    int v = frame_count_;
    for (const Interval& i : intervals_[t]) v = std::min(v, i.first);
    return v;
  };
  auto last = [&](int t) {
    int v = -1;
    for (const Interval& i : intervals_[t]) v = std::max(v, i.last);
    return v;
  };
  // score[a][b]: distance over the gate for b continuing a; lower is better, >= 1 impossible.
  std::vector<double> best_next(k, 1.0), second_next(k, 1.0), best_prev(k, 1.0),
      second_prev(k, 1.0);
  std::vector<int> next(k, -1), prev(k, -1);
  const int max_gap = static_cast<int>(o_.max_continuity_gap_s * rate_hz_);
  for (int a = 0; a < k; ++a) {
    if (!alive_[a]) continue;
    const int end_a = last(a);
    for (int b = 0; b < k; ++b) {
      if (!alive_[b] || b == a) continue;
      const int gap = first(b) - end_a;
      if (gap <= 0 || gap > max_gap || !Disjoint(a, b)) continue;
      const double gate = o_.gate_m + o_.max_speed_m_s * gap / rate_hz_;
      const double score = (FirstPosition(b) - LastPosition(a)).norm() / gate;
      if (score >= 1.0) continue;
      int support, contradict;
      double error;
      Agreement(a, b, &support, &contradict, &error);
      if (contradict > 0) continue;
      if (score < best_next[a]) {
        second_next[a] = best_next[a];
        best_next[a] = score;
        next[a] = b;
      } else {
        second_next[a] = std::min(second_next[a], score);
      }
      if (score < best_prev[b]) {
        second_prev[b] = best_prev[b];
        best_prev[b] = score;
        prev[b] = a;
      } else {
        second_prev[b] = std::min(second_prev[b], score);
      }
    }
  }
  int made = 0;
  std::vector<char> touched(k, 0);
  for (int a = 0; a < k; ++a) {
    const int b = next[a];
    if (b < 0 || prev[b] != a || touched[a] || touched[b]) continue;
    // Unambiguous: the runner-up on either side is clearly worse.
    if (second_next[a] < 2 * best_next[a] || second_prev[b] < 2 * best_prev[b]) continue;
    touched[a] = touched[b] = 1;
    Merge(a, b);
    ++made;
  }
  *joins += made;
  return made;
}

LabelledSequence TrackJoiner::Result(MarkerLabellingSummary* summary) const {
  LabelledSequence out;
  out.frame_count = frame_count_;
  const int k = static_cast<int>(fragments_.size());
  const double min_frames = o_.min_coverage * frame_count_;
  long long labelled_points = 0;
  // Deterministic marker order: by first appearance.
  std::vector<std::pair<int, int>> order;
  for (int t = 0; t < k; ++t) {
    if (!alive_[t]) continue;
    int seen = 0, start = frame_count_;
    for (int m : members_[t]) {
      start = std::min(start, fragments_[m].start);
      for (const auto& p : fragments_[m].positions) seen += IsPresent(p);
    }
    if (seen < min_frames) {
      ++summary->dropped_tracks;
      continue;
    }
    labelled_points += seen;
    order.push_back({start, t});
  }
  std::sort(order.begin(), order.end());
  for (const auto& [start, t] : order) {
    std::vector<Eigen::Vector3d> trajectory(frame_count_, MissingPoint());
    int seen = 0;
    for (int m : members_[t])
      for (size_t i = 0; i < fragments_[m].positions.size(); ++i) {
        trajectory[fragments_[m].start + i] = fragments_[m].positions[i];
        seen += IsPresent(fragments_[m].positions[i]);
      }
    out.positions.push_back(std::move(trajectory));
    summary->coverage.push_back(static_cast<double>(seen) / frame_count_);
  }
  summary->markers = out.marker_count();
  summary->labelled_point_fraction =
      summary->points > 0 ? static_cast<double>(labelled_points) / summary->points : 0;
  return out;
}

}  // namespace

Result<LabelledSequence> LabelMarkers(const PointCloudSequence& clouds,
                                      const MarkerLabellingOptions& options,
                                      MarkerLabellingSummary* summary) {
  MarkerLabellingSummary local;
  MarkerLabellingSummary& s = summary ? *summary : local;
  s = MarkerLabellingSummary{};
  s.frames = clouds.frame_count();
  if (s.frames < options.min_fragment_frames * 2)
    return FailedPrecondition(clouds.source + ": " + std::to_string(s.frames) +
                              " frames are too few for skeleton calibration (need at least " +
                              std::to_string(options.min_fragment_frames * 2) + ")");
  for (const auto& frame : clouds.frames) {
    s.points += static_cast<long long>(frame.size());
    s.empty_frames += frame.empty();
    s.max_points_per_frame = std::max(s.max_points_per_frame, static_cast<int>(frame.size()));
  }
  std::vector<Fragment> all = TrackFragments(clouds, options, &s);
  s.fragments = static_cast<int>(all.size());
  std::vector<Fragment> kept;
  for (Fragment& f : all) {
    int seen = 0;
    for (const auto& p : f.positions) seen += IsPresent(p);
    if (seen >= options.min_fragment_frames) kept.push_back(std::move(f));
  }
  s.short_fragments = s.fragments - static_cast<int>(kept.size());
  // Keep the statistics table bounded on pathological input (thousands of long ghost tracks).
  constexpr size_t kMaxFragments = 1500;
  if (kept.size() > kMaxFragments) {
    std::sort(kept.begin(), kept.end(), [](const Fragment& a, const Fragment& b) {
      return a.positions.size() > b.positions.size();
    });
    s.warnings.push_back(clouds.source + ": " + std::to_string(kept.size()) +
                         " track fragments; only the longest " + std::to_string(kMaxFragments) +
                         " were considered (very noisy input?)");
    kept.resize(kMaxFragments);
  }
  TrackJoiner joiner(std::move(kept), s.frames, clouds.rate_hz > 0 ? clouds.rate_hz : 120.0, options);
  auto rigidity = [&] {
    for (;;) {
      while (joiner.RigidityRound(options.min_join_support, &s.rigidity_joins) > 0) {
      }
      if (joiner.RigidityRound(1, &s.rigidity_joins) == 0) break;
    }
  };
  rigidity();
  while (joiner.ContinuityRound(&s.continuity_joins) > 0) rigidity();
  LabelledSequence labelled = joiner.Result(&s);
  labelled.rate_hz = clouds.rate_hz;
  if (labelled.marker_count() == 0)
    return FailedPrecondition(clouds.source + ": no marker was tracked over " +
                              std::to_string(static_cast<int>(options.min_coverage * 100)) +
                              "% of the frames");
  if (clouds.declared_points > labelled.marker_count())
    s.warnings.push_back(clouds.source + ": the file declares " +
                         std::to_string(clouds.declared_points) + " points but only " +
                         std::to_string(labelled.marker_count()) +
                         " markers were tracked (a marker never or rarely seen?)");
  return labelled;
}

}  // namespace mocap::calibrator
