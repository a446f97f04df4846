#include "calibrator/fragment_joining.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <utility>

#include "calibrator/pair_stats.h"

namespace mocap::calibrator {
namespace {

// What the other tracks say about two tracks being one marker.
struct Evidence {
  // Rigid partners of both that agree, and that clearly disagree; of those, the ones clearly
  // rigid with both (a distance std under half the threshold): a partner across a joint that
  // moved little over a short fragment looks rigid, at the distance of that fragment's pose.
  int support = 0, contradict = 0, firm_contradict = 0;
  // Mean |difference of mean distances| over the supporting partners, metres.
  double error = 0;
  // Other well-known relations compared, and those whose distances in one track fall outside the
  // range seen in the other (the same marker on the other arm is elsewhere relative to the body).
  int ranges = 0, range_contradict = 0;
  // The first supporting partners, for the handedness test.
  static constexpr int kKept = 8;
  int supporters[kKept] = {};
  int kept() const { return std::min(support, kKept); }
  double range_disagreement() const { return ranges ? double(range_contradict) / ranges : 0; }
};

// Per end of a seen run (a track and the frame it ends or starts in), the best and runner-up
// track across the gap (ContinuityRound): a score is the distance over the gate for one
// continuing the other; lower is better, >= 1 impossible.
constexpr double kNoContinuation = std::numeric_limits<double>::infinity();
struct ContinuityChoice {
  double best = kNoContinuation, second = kNoContinuation;
  int who = -1;
  void Offer(double score, int candidate) {
    if (score < best) {
      second = best;
      best = score;
      who = candidate;
    } else {
      second = std::min(second, score);
    }
  }
  // Clearly better than any rival, and than the gate itself (score 1) where `by_gate`.
  bool Clear(bool by_gate) const {
    return std::min(second, by_gate ? 1.0 : kNoContinuation) >= 2 * best;
  }
};

// A link from x's run that ends at frame fx to y's run that starts at fy.
struct ContinuityLink {
  int x, fx, y, fy;
};

// b continuing a: after a's end, or inside a gap of a.
struct ContinuityCandidate {
  int a, b;
  std::vector<ContinuityLink> links;
  bool into_gap;  // b lies inside a gap of a
};

struct ContinuityOffers {
  using End = std::pair<int, int>;  // (track, frame)
  std::map<End, ContinuityChoice> ends, starts;
  // The same, offered by every track that could continue there, whatever its rigid partners say.
  std::map<End, ContinuityChoice> any_ends, any_starts;
  // The choice offered at `end` in `of`; an empty one (no continuation) where none was.
  static const ContinuityChoice& At(const std::map<End, ContinuityChoice>& of, End end) {
    static const ContinuityChoice kNone;
    const auto it = of.find(end);
    return it == of.end() ? kNone : it->second;
  }
};

struct Interval {
  int first, last;
};

// A track's member fragments by first frame, to find the one holding a frame without a scan over
// all members (a long take's tracks are joined from many).
struct SpanIndex {
  bool stale = true;
  // By first frame: the fragment's first and last frames, the greatest last frame up to it, and
  // its place in the track's member list (the earliest placed wins where spans overlap).
  std::vector<int> first, last, last_so_far, place;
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
    span_index_.resize(k);
    AccumulateStats();
  }

  // min_support: rigid partners that must agree (with 1, a bone's only other visible marker
  // decides). A join is made only when no rival marker fits nearly as well.
  int RigidityRound(int min_support, int* joins);
  int ContinuityRound(int* joins);
  // Joins whole rigid groups (a bone's markers) that vanished together and came back together,
  // by the shape they form: the distances between them, and their handedness.
  int GroupRound(int* joins);
  LabelledSequence Result(MarkerLabellingSummary* summary) const;

 private:
  PairStats& S(int a, int b) { return stats_[static_cast<size_t>(a) * fragments_.size() + b]; }
  const PairStats& S(int a, int b) const {
    return stats_[static_cast<size_t>(a) * fragments_.size() + b];
  }
  void AccumulateStats();
  // Keeps b in a's partners_ (and a in b's) while they share enough frames.
  void UpdatePartners(int a, int b);
  bool Disjoint(int a, int b) const;
  // Rigid partners that agree and disagree on a and b being one marker.
  Evidence Agreement(int a, int b) const;
  // The share of the ranges compared for a and b (Evidence::ranges) that disagree while the
  // first supporting partner's own distance to that marker, over the same frames, kept within
  // its range or left it on the other side: in a new pose of the bone (a hip flexed for the
  // only time, while the thigh marker's track was lost) every marker of the bone leaves the
  // ranges it kept in the rest of the take, its rigid partner too; a marker of another place
  // leaves them alone.
  double UnexplainedRangeDisagreement(int a, int b, const Evidence& e) const;
  // Whether another track seen together with `x` sits, over x's frames, at the distances from the
  // rigid partners in `e` that `y` keeps, as closely as x does (error `error`): then those
  // partners cannot tell which of the two markers y is (a wrist pair, equally far from a
  // shoulder that held still beside the arm), and the join waits for other evidence.
  bool RivalFitsAsWell(int x, int y, const Evidence& e, double error) const;
  // Whether evidence `e` is enough to join a and b in a rigidity round.
  bool RigidJoinAcceptable(int a, int b, const Evidence& e, int min_support) const;
  int Seen(int track) const;
  void Merge(int into, int from);
  // Frames in which the fragments of a and b both lie (coasting frames included).
  int SharedSpan(int a, int b) const;
  // Before a and b are joined: in every frame both were seen, the sample farther from the
  // distances to the rigid partners `e` found is dropped (a ghost the tracker followed).
  void DropSharedSamples(int a, int b, const Evidence& e);
  // Removes fragment m's sample in frame f from the statistics and the fragment.
  void DropSample(int m, int f);
  // Position of `track` in frame f, MissingPoint() when it was not seen.
  Eigen::Vector3d PositionAt(int track, int f) const;
  int First(int track) const;
  int Last(int track) const;
  bool Rigid(int a, int b) const;
  // Whether b is the mirror image of a relative to their common rigid partners (left and right
  // markers placed symmetrically about a plane keep every distance, not their handedness).
  bool Mirrored(int a, int b, const Evidence& e) const;
  // Whether the tracks `mb` (seen from frame `first_b`) are the mirror image of the tracks `ma`
  // (seen until frame `end_a`) they are matched with one by one; false when fewer than four or
  // nearly in a plane (no handedness), or not all seen within `max_gap` frames of the gap.
  bool GroupMirrored(const std::vector<int>& ma, const std::vector<int>& mb, int end_a,
                     int first_b, int max_gap) const;
  // The frame nearest the gap, from `from` stepping by `step` for up to `max_gap` frames, where
  // every track of `g` is seen, and their positions there; -1 when there is none.
  int Snapshot(const std::vector<int>& g, int from, int step, int max_gap,
               std::vector<Eigen::Vector3d>* p) const;
  // How far the tracks `mb` (first seen in frame `fb` at `pb`) are from where the tracks `ma`
  // (last seen in frame `fa` at `pa`) would be had they moved with the nearest rigid group of
  // other markers seen in both frames (mean over the tracks, metres); infinity without one. A
  // bone that turns across a gap moves little relative to its neighbour; the same markers
  // matched the wrong way round (a symmetric head turned half round) move by the bone's size.
  double BodyFrameDisplacement(const std::vector<int>& ma, const std::vector<int>& mb, int fa,
                               const std::vector<Eigen::Vector3d>& pa, int fb,
                               const std::vector<Eigen::Vector3d>& pb) const;
  // `track` and the tracks rigid with it and with each other (a bone's markers), at most 6.
  std::vector<int> RigidGroup(int track) const;
  // How far `b`'s position in frame fb is from `a`'s in frame fa (both seen) relative to the
  // markers seen near `a` in both frames (median over the nearest three), metres; the plain
  // distance when there are none. A limb that swings fast carries its neighbours along, so across
  // a short gap the relative displacement stays small while the absolute one does not.
  double RelativeDisplacement(int a, int fa, int b, int fb) const;
  // Where `b` could continue `a` (ContinuityRound): after a's end, or inside one of a's gaps.
  struct Continuation {
    // a's last frame seen before b starts; a's first frame seen after b ends, -1 when none.
    int entry = -1, exit = -1;
  };
  // Whether b's whole span lies after a's last frame or inside one gap of a (no interval of a
  // meets it), with a seen before it; then `c` receives the frames.
  bool ContinuesInto(int a, int b, Continuation* c) const;
  // Every track continuing another within the gate that nothing contradicts; `offers` receives
  // each link's score at its two ends.
  std::vector<ContinuityCandidate> ContinuityCandidates(ContinuityOffers* offers) const;
  // Whether each of the candidate's links is the best on both of its sides, the runner-up
  // clearly worse, and, for a piece inside a gap, against every track that could continue it.
  bool Unambiguous(const ContinuityCandidate& j, const ContinuityOffers& offers) const;

  const MarkerLabellingOptions& o_;
  std::vector<Fragment> fragments_;
  int frame_count_;
  double rate_hz_;
  std::vector<PairStats> stats_;
  std::vector<std::vector<int>> members_;
  std::vector<std::vector<Interval>> intervals_;
  std::vector<char> alive_;
  // Fragments seen in each frame, and the track each fragment belongs to.
  std::vector<std::vector<int>> at_frame_;
  std::vector<int> owner_;
  // For each live track, the live tracks it shares at least min_overlap_frames with, ascending:
  // the only ones Agreement can count, so that a pair costs the partners it has, not all tracks
  // (the number of fragments grows with the take).
  std::vector<std::vector<int>> partners_;
  // One per track, rebuilt on PositionAt's first use after the track's fragments changed.
  mutable std::vector<SpanIndex> span_index_;
  const SpanIndex& Spans(int track) const;
};

void TrackJoiner::AccumulateStats() {
  std::vector<std::vector<int>>& at_frame = at_frame_;
  at_frame.assign(frame_count_, {});
  owner_.resize(fragments_.size());
  for (int i = 0; i < static_cast<int>(fragments_.size()); ++i) owner_[i] = i;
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
        S(ids[x], ids[y]).Add(d);
      }
    }
  }
  const int k = static_cast<int>(fragments_.size());
  partners_.assign(k, {});
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b) {
      S(b, a) = S(a, b);
      UpdatePartners(a, b);
    }
}

void TrackJoiner::UpdatePartners(int a, int b) {
  if (a == b) return;
  const bool partners = S(a, b).n >= o_.min_overlap_frames;
  for (auto [of, other] : {std::pair{a, b}, std::pair{b, a}}) {
    std::vector<int>& list = partners_[of];
    const auto it = std::lower_bound(list.begin(), list.end(), other);
    const bool listed = it != list.end() && *it == other;
    if (partners && !listed) list.insert(it, other);
    if (!partners && listed) list.erase(it);
  }
}

bool TrackJoiner::Disjoint(int a, int b) const {
  for (const Interval& x : intervals_[a])
    for (const Interval& y : intervals_[b])
      if (x.first <= y.last && y.first <= x.last) return false;
  return true;
}

Evidence TrackJoiner::Agreement(int a, int b) const {
  Evidence e;
  const double rigid = o_.rigid_distance_std_m;
  // Only partners rigid with both fragments are evidence. A partner rigid with one fragment only
  // is none: over a short fragment, markers across a joint that happened to move little look
  // rigid; and a fragment of another bone gets no support from a's partners anyway.
  // Partners of both, ascending (as over all tracks, so the sums come out the same).
  const std::vector<int>& pa = partners_[a];
  const std::vector<int>& pb = partners_[b];
  for (auto ia = pa.begin(), ib = pb.begin(); ia != pa.end() && ib != pb.end();) {
    if (*ia != *ib) {
      ++(*ia < *ib ? ia : ib);
      continue;
    }
    const int r = *ia;
    ++ia;
    ++ib;
    if (r == a || r == b) continue;
    const PairStats& sa = S(a, r);
    const PairStats& sb = S(b, r);
    const double da = sa.stddev(), db = sb.stddev();
    if (da < rigid && db < rigid) {
      // Agreement within the noise of these two distances; a clear disagreement only when the
      // means differ by much more than that.
      const double tolerance =
          std::min(o_.join_tolerance_m, std::max(0.002, 3 * std::max(da, db)));
      const double diff = std::abs(sa.mean() - sb.mean());
      if (diff < tolerance) {
        if (e.support < Evidence::kKept) e.supporters[e.support] = r;
        ++e.support;
        e.error += diff;
      } else if (diff > 2 * tolerance) {
        ++e.contradict;
        e.firm_contradict += std::max(da, db) < 0.5 * rigid;
      }
      continue;
    }
    if (sa.n < o_.min_range_frames || sb.n < o_.min_range_frames) continue;
    // The shorter relation's distances must lie within the longer one's range: the same marker
    // stays within its reach of the partner, a mirrored one (other side of the body) does not.
    const PairStats& longer = sa.n >= sb.n ? sa : sb;
    const PairStats& shorter = sa.n >= sb.n ? sb : sa;
    const double margin =
        std::max(o_.range_margin_m, o_.range_margin_fraction * (longer.max - longer.min));
    ++e.ranges;
    e.range_contradict += shorter.min < longer.min - margin || shorter.max > longer.max + margin;
  }
  if (e.support > 0) e.error /= e.support;
  return e;
}

void TrackJoiner::Merge(int into, int from) {
  const int k = static_cast<int>(fragments_.size());
  for (int r = 0; r < k; ++r) {
    S(into, r).Add(S(from, r));
    S(r, into) = S(into, r);
    if (alive_[r] && r != from) UpdatePartners(into, r);
  }
  for (int r : partners_[from]) std::erase(partners_[r], from);
  partners_[from].clear();
  for (int m : members_[from]) owner_[m] = into;
  members_[into].insert(members_[into].end(), members_[from].begin(), members_[from].end());
  intervals_[into].insert(intervals_[into].end(), intervals_[from].begin(), intervals_[from].end());
  span_index_[into].stale = true;
  span_index_[from] = SpanIndex{};
  alive_[from] = 0;
}

int TrackJoiner::SharedSpan(int a, int b) const {
  int shared = 0;
  for (const Interval& x : intervals_[a])
    for (const Interval& y : intervals_[b])
      shared += std::max(0, std::min(x.last, y.last) - std::max(x.first, y.first) + 1);
  return shared;
}

void TrackJoiner::DropSample(int m, int f) {
  Fragment& fr = fragments_[m];
  const Eigen::Vector3d p = fr.positions[f - fr.start];
  std::vector<int>& here = at_frame_[f];
  for (int i : here) {
    if (i == m) continue;
    const double d = (fragments_[i].positions[f - fragments_[i].start] - p).norm();
    PairStats& s = S(owner_[m], owner_[i]);
    s.Remove(d);
    S(owner_[i], owner_[m]) = s;
    UpdatePartners(owner_[m], owner_[i]);
  }
  here.erase(std::find(here.begin(), here.end(), m));
  span_index_[owner_[m]].stale = true;
  fr.positions[f - fr.start] = MissingPoint();
  // A fragment starts and ends with a seen sample (the intervals, ContinuityRound).
  while (!fr.positions.empty() && !IsPresent(fr.positions.front())) {
    fr.positions.erase(fr.positions.begin());
    ++fr.start;
  }
  while (!fr.positions.empty() && !IsPresent(fr.positions.back())) fr.positions.pop_back();
}

void TrackJoiner::DropSharedSamples(int a, int b, const Evidence& e) {
  if (SharedSpan(a, b) == 0) return;
  // How far a sample in frame f is from the joined track's mean distances to the partners.
  auto misfit = [&](const Eigen::Vector3d& p, int f) {
    double sum = 0;
    for (int i = 0; i < e.kept(); ++i) {
      const int r = e.supporters[i];
      const Eigen::Vector3d q = PositionAt(r, f);
      if (!IsPresent(q)) continue;
      PairStats both = S(a, r);
      both.Add(S(b, r));
      sum += std::abs((p - q).norm() - both.mean());
    }
    return sum;
  };
  for (int ma : std::vector<int>(members_[a]))
    for (int mb : std::vector<int>(members_[b])) {
      const int first = std::max(fragments_[ma].start, fragments_[mb].start);
      const int last = std::min(fragments_[ma].end(), fragments_[mb].end());
      for (int f = first; f <= last; ++f) {
        if (f < fragments_[ma].start || f > fragments_[ma].end() || f < fragments_[mb].start ||
            f > fragments_[mb].end())
          continue;
        const Eigen::Vector3d pa = fragments_[ma].positions[f - fragments_[ma].start];
        const Eigen::Vector3d pb = fragments_[mb].positions[f - fragments_[mb].start];
        if (!IsPresent(pa) || !IsPresent(pb)) continue;
        if (misfit(pa, f) <= misfit(pb, f)) DropSample(mb, f);
        else DropSample(ma, f);
      }
    }
  // Fragments emptied by the drops leave their tracks; the others' spans shrank.
  for (int t : {a, b}) {
    std::erase_if(members_[t], [&](int m) { return fragments_[m].positions.empty(); });
    intervals_[t].clear();
    for (int m : members_[t]) intervals_[t].push_back({fragments_[m].start, fragments_[m].end()});
    span_index_[t].stale = true;
  }
}

double TrackJoiner::UnexplainedRangeDisagreement(int a, int b, const Evidence& e) const {
  if (e.support == 0 || e.ranges == 0) return e.range_disagreement();
  const int p = e.supporters[0];
  // The partner p's distances to r over the frames where track `t`, r and p are all seen.
  auto partner_distances = [&](int t, int r) {
    PairStats x;
    for (int m : members_[t]) {
      const Fragment& fr = fragments_[m];
      for (int f = fr.start; f <= fr.end(); ++f) {
        if (!IsPresent(fr.positions[f - fr.start])) continue;
        const Eigen::Vector3d qr = PositionAt(r, f), qp = PositionAt(p, f);
        if (IsPresent(qr) && IsPresent(qp)) x.Add((qp - qr).norm());
      }
    }
    return x;
  };
  // Whether `shorter` leaves the range of `longer` (with the slack of Agreement) above, below.
  auto leaves = [&](const PairStats& shorter, const PairStats& longer, bool* above, bool* below) {
    const double margin =
        std::max(o_.range_margin_m, o_.range_margin_fraction * (longer.max - longer.min));
    *above = shorter.n > 0 && shorter.max > longer.max + margin;
    *below = shorter.n > 0 && shorter.min < longer.min - margin;
  };
  const double rigid = o_.rigid_distance_std_m;
  int ranges = 0, unexplained = 0;
  for (int r = 0; r < static_cast<int>(fragments_.size()); ++r) {
    if (!alive_[r] || r == a || r == b || r == p) continue;
    const PairStats& sa = S(a, r);
    const PairStats& sb = S(b, r);
    // The relations Agreement compares as ranges.
    if (sa.n < o_.min_range_frames || sb.n < o_.min_range_frames) continue;
    if (sa.stddev() < rigid && sb.stddev() < rigid) continue;
    ++ranges;
    const bool a_longer = sa.n >= sb.n;
    bool above, below;
    leaves(a_longer ? sb : sa, a_longer ? sa : sb, &above, &below);
    if (!above && !below) continue;
    // Explained when the partner, over the same frames, left its own range on the same side.
    const PairStats pa = partner_distances(a, r), pb = partner_distances(b, r);
    bool p_above, p_below;
    leaves(a_longer ? pb : pa, a_longer ? pa : pb, &p_above, &p_below);
    unexplained += !((above && p_above) || (below && p_below));
  }
  return ranges ? double(unexplained) / ranges : 0;
}

bool TrackJoiner::RivalFitsAsWell(int x, int y, const Evidence& e, double error) const {
  if (e.kept() == 0) return false;
  // x's seen frames, at most about kFrames of them evenly spread.
  constexpr int kFrames = 240;
  int seen = 0;
  for (int m : members_[x])
    for (const auto& p : fragments_[m].positions) seen += IsPresent(p);
  const int stride = std::max(1, seen / kFrames);
  struct Rival {
    int track;
    PairStats to_partner[Evidence::kKept];
  };
  std::vector<Rival> rivals;
  int n = 0;
  for (int m : members_[x]) {
    const Fragment& fr = fragments_[m];
    for (int f = fr.start; f <= fr.end(); ++f) {
      const Eigen::Vector3d& px = fr.positions[f - fr.start];
      if (!IsPresent(px) || n++ % stride != 0) continue;
      for (int i : at_frame_[f]) {
        const int c = owner_[i];
        // A track seen together with y is another marker than y's, so it cannot be the marker
        // y is (a torso marker at the same distance from the one partner as y, by chance).
        if (c == x || c == y || !Disjoint(c, y)) continue;
        auto it = std::find_if(rivals.begin(), rivals.end(), [&](const Rival& r) {
          return r.track == c;
        });
        if (it == rivals.end()) it = rivals.insert(rivals.end(), Rival{c, {}});
        const Eigen::Vector3d& pc = fragments_[i].positions[f - fragments_[i].start];
        for (int k = 0; k < e.kept(); ++k) {
          const Eigen::Vector3d q = PositionAt(e.supporters[k], f);
          if (IsPresent(q)) it->to_partner[k].Add((pc - q).norm());
        }
      }
    }
  }
  const int min_samples = std::max(3, o_.min_overlap_frames / stride);
  for (const Rival& r : rivals) {
    double sum = 0;
    bool fits = true;
    for (int k = 0; k < e.kept() && fits; ++k) {
      const PairStats& c = r.to_partner[k];
      const PairStats& sy = S(y, e.supporters[k]);
      if (c.n < min_samples || c.stddev() >= o_.rigid_distance_std_m) {
        fits = false;
        break;
      }
      const double tolerance =
          std::min(o_.join_tolerance_m, std::max(0.002, 3 * std::max(c.stddev(), sy.stddev())));
      const double diff = std::abs(c.mean() - sy.mean());
      fits = diff < tolerance;
      sum += diff;
    }
    if (fits && sum / e.kept() < error * o_.ambiguity_ratio + o_.ambiguity_margin_m) return true;
  }
  return false;
}

bool TrackJoiner::RigidJoinAcceptable(int a, int b, const Evidence& e, int min_support) const {
  // One partner is weak evidence (over a short fragment, a partner across a joint that held
  // still looks rigid): the relations to the rest of the body must not contradict it either.
  // A bone in a new pose (the hip flexed for the only time) leaves the ranges with its partner:
  // those disagreements are no evidence, and what is left must be as little as for a join that
  // nothing contradicts.
  if (e.support < o_.min_join_support &&
      e.range_disagreement() > o_.weak_join_max_range_contradiction &&
      UnexplainedRangeDisagreement(a, b, e) > o_.max_range_contradiction)
    return false;
  return e.support >= min_support && o_.rigid_dissent_ratio * e.contradict <= e.support &&
         (min_support > 1 || e.contradict == 0) && !Mirrored(a, b, e);
}

int TrackJoiner::RigidityRound(int min_support, int* joins) {
  struct Join {
    int support;
    double error;
    int a, b;
  };
  std::vector<Join> candidates;
  const int k = static_cast<int>(fragments_.size());
  // Tracks with a partner in common with a: without one a pair has no support, and over a long
  // take most pairs are far apart in time.
  const bool need_partner = min_support >= 1;
  std::vector<char> near(k, 0);
  auto mark_near = [&](int a, char v) {
    for (int r : partners_[a])
      for (int b : partners_[r]) near[b] = v;
  };
  for (int a = 0; a < k; ++a) {
    if (!alive_[a]) continue;
    mark_near(a, 1);
    for (int b = a + 1; b < k; ++b) {
      if (!alive_[b] || (need_partner && !near[b])) continue;
      // A few shared frames are a ghost the tracker followed before (or after) the marker;
      // well-supported joins may drop it.
      const int shared = Disjoint(a, b) ? 0 : SharedSpan(a, b);
      if (shared > o_.max_shared_frames) continue;
      const Evidence e = Agreement(a, b);
      if (shared > 0 && e.support < o_.min_join_support) continue;
      if (RigidJoinAcceptable(a, b, e, min_support))
        candidates.push_back({e.support, e.error + o_.range_weight_m * e.range_disagreement(), a, b});
    }
    mark_near(a, 0);
  }
  // Best agreement first: with symmetric marker placements a wrong join can have as many
  // supporting partners as the right one, but not as small a disagreement.
  std::sort(candidates.begin(), candidates.end(), [](const Join& x, const Join& y) {
    return x.error < y.error;
  });
  std::vector<char> touched(k, 0);
  // A join is ambiguous when another marker (a track seen together with one side) fits the other
  // side nearly as well (as a candidate of its own; with `wait_for_rivals_over_frames` also over
  // the frames of that side, a candidate or not): markers close together on one bone sit at
  // nearly the same distances from every partner, and then the best of two fits is no evidence.
  // Only such a rival blocks a join: a track's other candidates that could be the same marker at
  // other times (its later fragments) are none.
  std::vector<std::vector<int>> of_track(k);
  for (int i = 0; i < static_cast<int>(candidates.size()); ++i) {
    of_track[candidates[i].a].push_back(i);
    of_track[candidates[i].b].push_back(i);
  }
  auto ambiguous = [&](const Join& j) {
    for (int side = 0; side < 2; ++side) {
      const int here = side == 0 ? j.a : j.b, there = side == 0 ? j.b : j.a;
      for (int i : of_track[here]) {
        const Join& alt = candidates[i];
        const int other = alt.a == here ? alt.b : alt.a;
        if (other == there || Disjoint(other, there)) continue;
        // One partner's distance cannot tell apart two markers that both fit it within the
        // noise (a wrist pair equidistant from the finger): then any rival blocks.
        if (j.support < o_.min_join_support) return true;
        if (alt.error < j.error * o_.ambiguity_ratio + o_.ambiguity_margin_m) return true;
      }
    }
    return false;
  };
  int made = 0;
  for (const Join& j : candidates) {
    if (touched[j.a] || touched[j.b]) continue;
    if (ambiguous(j)) continue;
    const Evidence e = Agreement(j.a, j.b);
    if (o_.wait_for_rivals_over_frames &&
        (RivalFitsAsWell(j.a, j.b, e, e.error) || RivalFitsAsWell(j.b, j.a, e, e.error)))
      continue;
    touched[j.a] = touched[j.b] = 1;
    DropSharedSamples(j.a, j.b, e);
    Merge(j.a, j.b);
    ++made;
  }
  *joins += made;
  return made;
}

const SpanIndex& TrackJoiner::Spans(int track) const {
  SpanIndex& s = span_index_[track];
  if (!s.stale) return s;
  const std::vector<int>& members = members_[track];
  std::vector<int> order(members.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return fragments_[members[x]].start < fragments_[members[y]].start;
  });
  s.first.clear();
  s.last.clear();
  s.last_so_far.clear();
  s.place.clear();
  for (int i : order) {
    const Fragment& fr = fragments_[members[i]];
    s.first.push_back(fr.start);
    s.last.push_back(fr.end());
    s.last_so_far.push_back(s.last_so_far.empty() ? fr.end()
                                                  : std::max(s.last_so_far.back(), fr.end()));
    s.place.push_back(i);
  }
  s.stale = false;
  return s;
}

Eigen::Vector3d TrackJoiner::PositionAt(int track, int f) const {
  const SpanIndex& s = Spans(track);
  // Of the fragments starting by f, those from the last back while one of them reaches f.
  int best = -1;
  for (int i = static_cast<int>(std::upper_bound(s.first.begin(), s.first.end(), f) -
                                s.first.begin()) - 1;
       i >= 0 && s.last_so_far[i] >= f; --i)
    if (s.last[i] >= f && (best < 0 || s.place[i] < best)) best = s.place[i];
  if (best < 0) return MissingPoint();
  const Fragment& fr = fragments_[members_[track][best]];
  return fr.positions[f - fr.start];
}

int TrackJoiner::First(int track) const {
  int v = frame_count_;
  for (const Interval& i : intervals_[track]) v = std::min(v, i.first);
  return v;
}

int TrackJoiner::Last(int track) const {
  int v = -1;
  for (const Interval& i : intervals_[track]) v = std::max(v, i.last);
  return v;
}

bool TrackJoiner::Rigid(int a, int b) const {
  const PairStats& p = S(a, b);
  return p.n >= o_.min_overlap_frames && p.stddev() < o_.rigid_distance_std_m;
}

std::vector<int> TrackJoiner::RigidGroup(int track) const {
  std::vector<std::pair<double, int>> partners;
  for (int r = 0; r < static_cast<int>(fragments_.size()); ++r)
    if (alive_[r] && r != track && Rigid(track, r)) partners.push_back({-S(track, r).n, r});
  std::sort(partners.begin(), partners.end());
  std::vector<int> group = {track};
  for (const auto& [n, r] : partners) {
    if (group.size() >= 6) break;
    if (std::all_of(group.begin(), group.end(), [&](int g) { return Rigid(g, r); }))
      group.push_back(r);
  }
  return group;
}

namespace {

// Signed volume of the tetrahedron (p0, p1, p2, p3): its sign is the handedness of the four.
double SignedVolume(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                    const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  return (p1 - p0).dot((p2 - p0).cross(p3 - p0));
}

// The tetrahedron's signed volume over twice its largest face's area: its smallest height, with
// the handedness as sign. The sign means something only when this is clearly larger than the
// noise: four markers nearly in a plane (a headband's four) keep every distance when mirrored,
// and their volume's sign then flips with the noise, however large the tetrahedron is.
double SignedThickness(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                       const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  const double face = std::max({(p2 - p1).cross(p3 - p1).norm(), (p2 - p0).cross(p3 - p0).norm(),
                                (p1 - p0).cross(p3 - p0).norm(), (p1 - p0).cross(p2 - p0).norm()});
  return face > 0 ? SignedVolume(p0, p1, p2, p3) / face : 0.0;
}

}  // namespace

bool TrackJoiner::Mirrored(int a, int b, const Evidence& e) const {
  if (e.kept() < 3) return false;
  // A frame of `t` where it and the three partners are seen, nearest the gap between a and b.
  auto volume = [&](int t, int from, int to, int step, const int* r) {
    for (int f = from; f != to; f += step) {
      const Eigen::Vector3d p = PositionAt(t, f);
      if (!IsPresent(p)) continue;
      const Eigen::Vector3d q0 = PositionAt(r[0], f), q1 = PositionAt(r[1], f),
                            q2 = PositionAt(r[2], f);
      if (IsPresent(q0) && IsPresent(q1) && IsPresent(q2)) return SignedThickness(p, q0, q1, q2);
    }
    return 0.0;
  };
  const bool a_first = Last(a) < First(b);
  const int ta = a_first ? a : b, tb = a_first ? b : a;
  // Clearly off the plane: by more than two distances that agree may differ.
  const double significant = o_.join_tolerance_m;
  // The partner triple that the first track is furthest off the plane of decides.
  double best_va = 0, best_vb = 0;
  for (int i = 0; i < e.kept(); ++i)
    for (int j = i + 1; j < e.kept(); ++j)
      for (int q = j + 1; q < e.kept(); ++q) {
        const int r[3] = {e.supporters[i], e.supporters[j], e.supporters[q]};
        // Only a triple on one bone keeps its handedness through motion.
        if (!Rigid(r[0], r[1]) || !Rigid(r[0], r[2]) || !Rigid(r[1], r[2])) continue;
        const double va = volume(ta, Last(ta), First(ta) - 1, -1, r);
        if (std::abs(va) <= std::abs(best_va)) continue;
        best_va = va;
        best_vb = volume(tb, First(tb), Last(tb) + 1, 1, r);
      }
  return std::abs(best_va) > significant && std::abs(best_vb) > significant &&
         (best_va > 0) != (best_vb > 0);
}

int TrackJoiner::Snapshot(const std::vector<int>& g, int from, int step, int max_gap,
                          std::vector<Eigen::Vector3d>* p) const {
  for (int f = from, n = 0; f >= 0 && f < frame_count_ && n < max_gap; f += step, ++n) {
    p->clear();
    for (int t : g) p->push_back(PositionAt(t, f));
    if (std::all_of(p->begin(), p->end(), [](const auto& q) { return IsPresent(q); })) return f;
  }
  return -1;
}

double TrackJoiner::BodyFrameDisplacement(const std::vector<int>& ma, const std::vector<int>& mb,
                                          int fa, const std::vector<Eigen::Vector3d>& pa,
                                          int fb, const std::vector<Eigen::Vector3d>& pb) const {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& q : pa) centre += q / static_cast<double>(pa.size());
  // Other tracks seen in both frames, nearest the group first.
  std::vector<std::pair<double, int>> near;
  for (int i : at_frame_[fa]) {
    const int r = owner_[i];
    if (std::find(ma.begin(), ma.end(), r) != ma.end() ||
        std::find(mb.begin(), mb.end(), r) != mb.end() || !IsPresent(PositionAt(r, fb)))
      continue;
    near.push_back({(fragments_[i].positions[fa - fragments_[i].start] - centre).norm(), r});
  }
  std::sort(near.begin(), near.end());
  for (const auto& [distance, r0] : near) {
    // The nearest track's rigid group, as far as it is seen in both frames.
    std::vector<int> refs;
    for (int r : RigidGroup(r0))
      if (IsPresent(PositionAt(r, fa)) && IsPresent(PositionAt(r, fb))) refs.push_back(r);
    if (refs.size() < 3) continue;
    Eigen::Matrix3Xd from(3, refs.size()), to(3, refs.size());
    for (size_t i = 0; i < refs.size(); ++i) {
      from.col(i) = PositionAt(refs[i], fa);
      to.col(i) = PositionAt(refs[i], fb);
    }
    const Eigen::Matrix4d motion = Eigen::umeyama(from, to, false);
    double sum = 0;
    for (size_t i = 0; i < pa.size(); ++i)
      sum +=
          ((motion.topLeftCorner<3, 3>() * pa[i] + motion.topRightCorner<3, 1>()) - pb[i]).norm();
    return sum / static_cast<double>(pa.size());
  }
  return std::numeric_limits<double>::infinity();
}

bool TrackJoiner::GroupMirrored(const std::vector<int>& ma, const std::vector<int>& mb,
                                int end_a, int first_b, int max_gap) const {
  if (ma.size() < 4) return false;
  std::vector<Eigen::Vector3d> pa, pb;
  if (Snapshot(ma, end_a, -1, max_gap, &pa) < 0 || Snapshot(mb, first_b, 1, max_gap, &pb) < 0)
    return false;
  // The thickest tetrahedron of the matched points says the handedness.
  double va = 0, vb = 0;
  const size_t n = pa.size();
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      for (size_t q = j + 1; q < n; ++q)
        for (size_t r = q + 1; r < n; ++r) {
          const double v = SignedThickness(pa[i], pa[j], pa[q], pa[r]);
          if (std::abs(v) > std::abs(va)) {
            va = v;
            vb = SignedThickness(pb[i], pb[j], pb[q], pb[r]);
          }
        }
  const double significant = o_.join_tolerance_m;
  return std::abs(va) > significant && std::abs(vb) > significant && (va > 0) != (vb > 0);
}

int TrackJoiner::GroupRound(int* joins) {
  const int k = static_cast<int>(fragments_.size());
  const int max_gap = static_cast<int>(o_.max_group_gap_s * rate_hz_);
  struct GroupJoin {
    int matched;
    // Mean range disagreement of the matched pairs with the rest of the body (Evidence).
    double range_disagreement;
    double error;
    // Mean displacement of the matched pairs across the gap in the frame of the nearest rigid
    // group seen at both ends (BodyFrameDisplacement), metres.
    double displacement;
    std::vector<std::pair<int, int>> pairs;
    // Largest distance between the group's markers, metres.
    double extent = 0;
  };
  std::vector<GroupJoin> joins_found;
  std::vector<std::vector<int>> groups(k);
  for (int t = 0; t < k; ++t)
    if (alive_[t]) groups[t] = RigidGroup(t);
  struct Mapping {
    int matched;
    double error;
    std::vector<int> map;
  };
  std::vector<Mapping> mappings;
  for (int a = 0; a < k; ++a) {
    if (!alive_[a] || groups[a].size() < 3) continue;
    const int end_a = Last(a);
    std::vector<GroupJoin> options;
    for (int b = 0; b < k; ++b) {
      if (!alive_[b] || b == a || groups[b].size() < 3) continue;
      const int gap = First(b) - end_a;
      if (gap <= 0 || gap > max_gap || !Disjoint(a, b)) continue;
      const std::vector<int>& ga = groups[a];
      const std::vector<int>& gb = groups[b];
      // Every injective mapping of a's group into b's with a -> b, by depth-first search; keep
      // the mappings where all matched distances agree and every matched pair could be one
      // marker (never seen together).
      std::vector<int> map(ga.size(), -1);
      map[0] = 0;
      int best_matched = 0;
      mappings.clear();
      std::vector<char> used(gb.size(), 0);
      used[0] = 1;
      auto consistent = [&](size_t i, size_t j, double* err) {
        const double da = S(ga[i], ga[j]).mean(), db = S(gb[map[i]], gb[map[j]]).mean();
        *err = std::abs(da - db);
        return *err < o_.join_tolerance_m;
      };
      std::function<void(size_t, int, double)> search = [&](size_t i, int matched, double err) {
        if (i == ga.size()) {
          if (matched < 3 || matched < best_matched) return;
          best_matched = matched;
          mappings.push_back({matched, err, map});
          return;
        }
        search(i + 1, matched, err);  // ga[i] unmatched
        for (size_t j = 1; j < gb.size(); ++j) {
          if (used[j] || !Disjoint(ga[i], gb[j])) continue;
          map[i] = static_cast<int>(j);
          double add = 0, e;
          bool ok = true;
          for (size_t q = 0; q < i && ok; ++q)
            if (map[q] >= 0) {
              ok = consistent(q, i, &e);
              add += e;
            }
          if (ok) {
            used[j] = 1;
            search(i + 1, matched + 1, err + add);
            used[j] = 0;
          }
          map[i] = -1;
        }
      };
      search(1, 1, 0.0);
      // Every mapping that matches the most markers is an option: a shape with a symmetry (three
      // markers on an isosceles triangle, four nearly on a rectangle) fits several alike, and
      // only the handedness or the relations to the rest of the body tell them apart.
      for (const Mapping& m : mappings) {
        if (m.matched < best_matched) continue;
        std::vector<int> ma, mb;
        for (size_t i = 0; i < ga.size(); ++i)
          if (m.map[i] >= 0) {
            ma.push_back(ga[i]);
            mb.push_back(gb[m.map[i]]);
          }
        if (GroupMirrored(ma, mb, end_a, First(b), max_gap)) continue;
        GroupJoin j{m.matched, 0, m.error, std::numeric_limits<double>::infinity(), {}};
        for (size_t i = 0; i < ma.size(); ++i) {
          j.pairs.push_back({ma[i], mb[i]});
          j.range_disagreement += Agreement(ma[i], mb[i]).range_disagreement() / ma.size();
        }
        std::vector<Eigen::Vector3d> pa, pb;
        const int fa = Snapshot(ma, end_a, -1, max_gap, &pa);
        const int fb = Snapshot(mb, First(b), 1, max_gap, &pb);
        if (fa >= 0 && fb >= 0) {
          j.displacement = BodyFrameDisplacement(ma, mb, fa, pa, fb, pb);
          for (const auto& p : pa)
            for (const auto& q : pa) j.extent = std::max(j.extent, (p - q).norm());
        }
        options.push_back(std::move(j));
      }
    }
    if (options.empty()) continue;
    int most = 0;
    for (const GroupJoin& j : options) most = std::max(most, j.matched);
    std::erase_if(options, [&](const GroupJoin& j) { return j.matched < most; });
    // The option that moved least relative to the body across the gap, when the others moved
    // clearly more (a limb or head turns within a second, it does not swap its markers round);
    // else the one that fits the rest of the body clearly best.
    auto by = [&](auto key) {
      std::sort(options.begin(), options.end(),
                [&](const GroupJoin& x, const GroupJoin& y) { return key(x) < key(y); });
    };
    // A group that kept its place relative to its neighbour is strong evidence, so the ranges
    // may then disagree as much as for a join by one partner: a limb swung through new poses
    // after its dropout.
    by([](const GroupJoin& j) { return j.displacement; });
    const bool kept_place =
        options[0].displacement < 0.5 * options[0].extent &&
        (options.size() == 1 || options[1].displacement >= 2 * options[0].displacement);
    bool clear = kept_place;
    if (!clear) {
      by([](const GroupJoin& j) { return j.range_disagreement; });
      clear = options.size() == 1 || options[1].range_disagreement >=
                                         options[0].range_disagreement + o_.group_range_margin;
    }
    const double max_range = kept_place ? o_.weak_join_max_range_contradiction
                                 : o_.max_range_contradiction;
    if (!clear || options[0].range_disagreement > max_range) continue;
    joins_found.push_back(std::move(options[0]));
  }
  std::sort(joins_found.begin(), joins_found.end(), [](const GroupJoin& x, const GroupJoin& y) {
    if (x.matched != y.matched) return x.matched > y.matched;
    return x.error < y.error;
  });
  std::vector<char> touched(k, 0);
  int made = 0;
  for (const GroupJoin& j : joins_found) {
    if (std::any_of(j.pairs.begin(), j.pairs.end(),
                    [&](const auto& p) { return touched[p.first] || touched[p.second]; }))
      continue;
    for (const auto& [x, y] : j.pairs) {
      if (!alive_[x] || !alive_[y] || !Disjoint(x, y)) continue;
      touched[x] = touched[y] = 1;
      Merge(x, y);
      ++made;
    }
  }
  *joins += made;
  return made;
}

double TrackJoiner::RelativeDisplacement(int a, int fa, int b, int fb) const {
  const Eigen::Vector3d pa = PositionAt(a, fa), pb = PositionAt(b, fb);
  constexpr int kReferences = 3;
  std::pair<double, double> nearest[kReferences];  // (distance to pa, relative displacement)
  int found = 0;
  for (int i : at_frame_[fa]) {
    const int r = owner_[i];
    if (r == a || r == b) continue;
    const Eigen::Vector3d ra = fragments_[i].positions[fa - fragments_[i].start];
    const double near = (ra - pa).norm();
    if (found == kReferences && near >= nearest[kReferences - 1].first) continue;
    const Eigen::Vector3d rb = PositionAt(r, fb);
    if (!IsPresent(rb)) continue;
    const double displacement = ((pb - rb) - (pa - ra)).norm();
    int slot = found < kReferences ? found++ : kReferences - 1;
    nearest[slot] = {near, displacement};
    for (; slot > 0 && nearest[slot].first < nearest[slot - 1].first; --slot)
      std::swap(nearest[slot], nearest[slot - 1]);
  }
  if (found == 0) return (pb - pa).norm();
  double d[kReferences];
  for (int i = 0; i < found; ++i) d[i] = nearest[i].second;
  std::sort(d, d + found);
  return d[found / 2];
}

bool TrackJoiner::ContinuesInto(int a, int b, Continuation* c) const {
  const int first_b = First(b), last_b = Last(b);
  *c = Continuation{};
  for (const Interval& i : intervals_[a]) {
    if (i.first <= last_b && first_b <= i.last) return false;
    if (i.last < first_b) c->entry = std::max(c->entry, i.last);
    if (i.first > last_b && (c->exit < 0 || i.first < c->exit)) c->exit = i.first;
  }
  return c->entry >= 0;
}

std::vector<ContinuityCandidate> TrackJoiner::ContinuityCandidates(
    ContinuityOffers* offers) const {
  const int k = static_cast<int>(fragments_.size());
  const int max_gap = static_cast<int>(o_.max_continuity_gap_s * rate_hz_);
  auto score_of = [&](const ContinuityLink& l) {
    const double gate = o_.gate_m + o_.max_speed_m_s * (l.fy - l.fx) / rate_hz_;
    return RelativeDisplacement(l.x, l.fx, l.y, l.fy) / gate;
  };
  std::vector<ContinuityCandidate> candidates;
  for (int a = 0; a < k; ++a) {
    if (!alive_[a]) continue;
    for (int b = 0; b < k; ++b) {
      Continuation c;
      if (!alive_[b] || b == a || !ContinuesInto(a, b, &c)) continue;
      // After a's end b continues a; inside a gap of a (a marker alone on its bone, whose
      // pieces while the bone turned have no rigid partner to be joined by) b must continue a
      // at either end of the gap that is short enough, and at one at least.
      std::vector<ContinuityLink> links;
      std::vector<double> scores;
      const ContinuityLink in{a, c.entry, b, First(b)}, out{b, Last(b), a, c.exit};
      for (const ContinuityLink& l : {in, out}) {
        if (l.fx < 0 || l.fy < 0 || l.fy - l.fx > max_gap) continue;
        links.push_back(l);
        scores.push_back(score_of(l));
      }
      if (links.empty() || *std::max_element(scores.begin(), scores.end()) >= 1.0) continue;
      for (size_t i = 0; i < links.size(); ++i) {
        offers->any_ends[{links[i].x, links[i].fx}].Offer(scores[i], links[i].y);
        offers->any_starts[{links[i].y, links[i].fy}].Offer(scores[i], links[i].x);
      }
      const Evidence e = Agreement(a, b);
      // Continuity is evidence of its own: only a partner clearly rigid with both speaks
      // against it (the finger's turning piece in a gap of its track: a forearm marker seen
      // with it for 26 frames, 5.6 mm std, 18 mm nearer than to the track).
      if (e.firm_contradict > 0 || e.range_disagreement() > o_.max_range_contradiction ||
          Mirrored(a, b, e))
        continue;
      for (size_t i = 0; i < links.size(); ++i) {
        offers->ends[{links[i].x, links[i].fx}].Offer(scores[i], links[i].y);
        offers->starts[{links[i].y, links[i].fy}].Offer(scores[i], links[i].x);
      }
      candidates.push_back({a, b, std::move(links), c.exit >= 0});
    }
  }
  return candidates;
}

bool TrackJoiner::Unambiguous(const ContinuityCandidate& j,
                              const ContinuityOffers& offers) const {
  // One link must also be well within the gate, two that agree (a piece that continues its
  // track into a gap and out of it again) need only be within it.
  const bool by_gate = j.links.size() < 2;
  for (const ContinuityLink& l : j.links) {
    const ContinuityChoice& from = ContinuityOffers::At(offers.ends, {l.x, l.fx});
    const ContinuityChoice& to = ContinuityOffers::At(offers.starts, {l.y, l.fy});
    if (from.who != l.y || to.who != l.x || !from.Clear(by_gate) || !to.Clear(by_gate))
      return false;
  }
  if (!j.into_gap) return true;
  // A piece inside a gap of a track has only continuity for it, and a close neighbour's piece in
  // the same gap continues the track nearly as well (random seed 6: markers 20-45 mm apart). So
  // each end of the piece linked to the track must prefer the track clearly over every track
  // that could continue it there, rejected by the rigid partners or not (the neighbour's own
  // short piece), and an end not linked must have no continuation at all (the neighbour's track
  // coming back just after the piece).
  bool linked_start = false, linked_end = false;
  for (const ContinuityLink& l : j.links) {
    linked_start |= l.y == j.b;
    linked_end |= l.x == j.b;
    const ContinuityChoice& piece =
        l.y == j.b ? ContinuityOffers::At(offers.any_starts, {l.y, l.fy})
                   : ContinuityOffers::At(offers.any_ends, {l.x, l.fx});
    if (piece.who != j.a || !piece.Clear(false)) return false;
  }
  if (!linked_start && ContinuityOffers::At(offers.any_starts, {j.b, First(j.b)}).who >= 0)
    return false;
  if (!linked_end && ContinuityOffers::At(offers.any_ends, {j.b, Last(j.b)}).who >= 0)
    return false;
  return true;
}

int TrackJoiner::ContinuityRound(int* joins) {
  ContinuityOffers offers;
  const std::vector<ContinuityCandidate> candidates = ContinuityCandidates(&offers);
  int made = 0;
  std::vector<char> touched(fragments_.size(), 0);
  for (const ContinuityCandidate& j : candidates) {
    if (touched[j.a] || touched[j.b] || !Unambiguous(j, offers)) continue;
    touched[j.a] = touched[j.b] = 1;
    Merge(j.a, j.b);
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

LabelledSequence JoinFragments(std::vector<Fragment> fragments, int frame_count, double rate_hz,
                               const MarkerLabellingOptions& options,
                               MarkerLabellingSummary* summary) {
  TrackJoiner joiner(std::move(fragments), frame_count, rate_hz, options);
  auto rigidity = [&] {
    for (;;) {
      while (joiner.RigidityRound(options.min_join_support, &summary->rigidity_joins) > 0) {
      }
      if (joiner.RigidityRound(1, &summary->rigidity_joins) == 0) break;
    }
  };
  rigidity();
  for (;;) {
    if (joiner.ContinuityRound(&summary->continuity_joins) > 0 ||
        joiner.GroupRound(&summary->rigidity_joins) > 0) {
      rigidity();
      continue;
    }
    break;
  }
  return joiner.Result(summary);
}

}  // namespace mocap::calibrator
