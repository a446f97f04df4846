#include "calibrator/track_pieces.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <tuple>

#include "calibrator/bone_motion.h"

namespace mocap::calibrator {
namespace {

// Whether `a` and `b` share few enough frames to be pieces of one marker.
bool RarelyTogether(const LabelledSequence& seq, int a, int b, double max_shared_fraction) {
  int shared = 0, seen_a = 0, seen_b = 0;
  for (int f = 0; f < seq.frame_count; ++f) {
    seen_a += seq.present(a, f);
    seen_b += seq.present(b, f);
    shared += seq.present(a, f) && seq.present(b, f);
  }
  return shared <= max_shared_fraction * std::min(seen_a, seen_b);
}

// Mean distance of `marker` to `partner` over the frames where both are seen; NaN if none.
double MeanDistance(const LabelledSequence& seq, int marker, int partner) {
  double sum = 0;
  int n = 0;
  for (int f = 0; f < seq.frame_count; ++f)
    if (seq.present(marker, f) && seq.present(partner, f)) {
      sum += (seq.positions[marker][f] - seq.positions[partner][f]).norm();
      ++n;
    }
  return n ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

// How near `piece` comes to the place of `track` on its bone (its distances to `partners`, the
// other markers of its cluster, at least two of them seen): the frames where every partner seen
// is within `radius_m` of the distance it keeps to `track`, and the smallest worst deviation.
struct Nearness {
  int frames = 0;
  double closest_m = std::numeric_limits<double>::infinity();
};
Nearness NearPlace(const LabelledSequence& seq, int piece, int track,
                   const std::vector<int>& partners, double radius_m) {
  std::vector<double> keeps;
  for (int p : partners) keeps.push_back(MeanDistance(seq, track, p));
  Nearness out;
  for (int f = 0; f < seq.frame_count; ++f) {
    if (!seq.present(piece, f)) continue;
    int seen = 0;
    double worst = 0;
    for (size_t i = 0; i < partners.size(); ++i) {
      if (!seq.present(partners[i], f) || std::isnan(keeps[i])) continue;
      ++seen;
      worst = std::max(
          worst,
          std::abs((seq.positions[piece][f] - seq.positions[partners[i]][f]).norm() - keeps[i]));
    }
    if (seen < 2) continue;
    out.closest_m = std::min(out.closest_m, worst);
    out.frames += worst <= radius_m;
  }
  return out;
}

// Whether `track` keeps its place on the bone of `markers` to within `radius_m`: every marker
// seen with it in at least `min_frames` frames keeps its distance to the track with a standard
// deviation of at most the radius, and at least two are. Only then is the track's place in that
// bone's frame defined as closely as a piece must come to it.
bool KeepsPlaceOn(const LabelledSequence& seq, int track, const std::vector<int>& markers,
                  double radius_m, int min_frames) {
  int rigid = 0;
  for (int p : markers) {
    double sum = 0, sum2 = 0;
    int n = 0;
    for (int f = 0; f < seq.frame_count; ++f)
      if (seq.present(track, f) && seq.present(p, f)) {
        const double d = (seq.positions[track][f] - seq.positions[p][f]).norm();
        sum += d;
        sum2 += d * d;
        ++n;
      }
    if (n < min_frames) continue;
    const double mean = sum / n;
    if (std::sqrt(std::max(0.0, sum2 / n - mean * mean)) > radius_m) return false;
    ++rigid;
  }
  return rigid >= 2;
}

// One pass: every pair (piece, track) that qualifies, the nearest first, each track in at most
// one merge. A track's place is looked for on its own cluster (when it holds two other markers)
// and on every other cluster of three or more that the track keeps its place on: a track seen
// only while its joint held still is rigid with the bones on both sides of it, the clustering
// put it on either, and the piece that holds the joint's motion sits at the track's place on the
// bone the track is on, which need not be the cluster it fell in (the demo take's LTHI, whose
// hip flexion is a piece of its own: the main track fell on the pelvis or on the knee as the rest
// of the take tipped the clustering, and the piece is near its place on the knee side only).
// Returns the merges.
int MergeOnePass(const TrackPieceOptions& options, LabelledSequence* seq,
                 std::vector<std::vector<int>>* clusters, std::vector<char>* gone) {
  std::vector<int> cluster_of(seq->marker_count(), -1);
  for (size_t c = 0; c < clusters->size(); ++c)
    for (int m : (*clusters)[c]) cluster_of[m] = static_cast<int>(c);
  std::vector<int> frames_seen(seq->marker_count(), 0);
  for (int m = 0; m < seq->marker_count(); ++m)
    for (int f = 0; f < seq->frame_count; ++f) frames_seen[m] += seq->present(m, f);
  std::vector<std::tuple<double, int, int>> candidates;  // (closest, piece, track)
  for (int track = 0; track < seq->marker_count(); ++track) {
    if ((*gone)[track] || cluster_of[track] < 0) continue;
    std::vector<int> pieces;  // the tracks that could be pieces of `track`
    for (int piece = 0; piece < seq->marker_count(); ++piece)
      if (!(*gone)[piece] && piece != track && cluster_of[piece] >= 0 &&
          frames_seen[piece] >= options.min_piece_frames &&
          RarelyTogether(*seq, piece, track, options.max_shared_fraction))
        pieces.push_back(piece);
    if (pieces.empty()) continue;
    for (size_t c = 0; c < clusters->size(); ++c) {
      const std::vector<int>& cluster = (*clusters)[c];
      const bool own = static_cast<int>(c) == cluster_of[track];
      if (cluster.size() < 3) continue;
      std::vector<int> partners;
      for (int p : cluster)
        if (p != track && !(*gone)[p]) partners.push_back(p);
      if (partners.size() < 2) continue;
      if (!own && !KeepsPlaceOn(*seq, track, partners, options.radius_m, options.min_piece_frames))
        continue;
      for (int piece : pieces) {
        const Nearness near = NearPlace(*seq, piece, track, partners, options.radius_m);
        if (near.frames >= options.min_near_frames &&
            near.frames >= options.min_near_fraction * frames_seen[piece])
          candidates.push_back({near.closest_m, piece, track});
      }
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<char> used(seq->marker_count(), 0);
  int merges = 0;
  for (const auto& [closest, piece, track] : candidates) {
    if (used[piece] || used[track]) continue;
    used[piece] = used[track] = 1;
    auto& into = seq->positions[track];
    for (int f = 0; f < seq->frame_count; ++f)
      if (seq->present(piece, f) && !IsPresent(into[f])) into[f] = seq->positions[piece][f];
    (*gone)[piece] = 1;
    auto& from = (*clusters)[cluster_of[piece]];
    from.erase(std::find(from.begin(), from.end(), piece));
    ++merges;
  }
  return merges;
}

// Groups of tracks joined by MergePiecesByShape (union-find with the members of each root).
struct PieceGroups {
  std::vector<int> root;
  std::vector<std::vector<int>> members;
  explicit PieceGroups(int n) : root(n), members(n) {
    for (int i = 0; i < n; ++i) {
      root[i] = i;
      members[i] = {i};
    }
  }
  int Find(int i) const {
    while (root[i] != i) i = root[i];
    return i;
  }
  // Puts the group of root `from` into the group of root `into`.
  void Join(int into, int from) {
    root[from] = into;
    members[into].insert(members[into].end(), members[from].begin(), members[from].end());
    members[from].clear();
  }
};

// How well the triangle (a, p, q) matches (b, r, t) with a->b, p->r, q->t: the worst difference
// of corresponding sides' mean lengths (metres; +inf when a pair is not rigid or a corresponding
// pair is two different tracks seen together) and the tolerance of that difference.
struct TriangleFit {
  double difference_m = std::numeric_limits<double>::infinity();
  double tolerance_m = 0;
};
TriangleFit FitTriangle(const DistanceVariation& v, double rigid_std, double radius_m,
                        const std::vector<char>& apart_rows, int n, int a, int p, int q, int b,
                        int r, int t) {
  auto apart = [&](int x, int y) { return x == y || apart_rows[x * n + y]; };
  TriangleFit fit;
  // Three pieces for three pieces: with a partner seen on both sides (a marker of the bone that
  // stayed in view), a and b are only known to lie at the same distances from two points, which
  // a marker's mirror image across their line does too (the demo take's two-actor trunk: a
  // piece of one marker matched another at 0.18 mm); MergeTrackPiecesAcrossBones places such
  // pieces frame by frame instead.
  if (p == r || q == t || p == q || r == t) return fit;
  if (!apart(a, b) || !apart(p, r) || !apart(q, t)) return fit;
  // Pieces of one bone follow each other in the same order: a before b, p before r.
  const int order = apart_rows[a * n + b];
  if (apart_rows[p * n + r] != order || apart_rows[q * n + t] != order) return fit;
  const int sides[3][4] = {{a, p, b, r}, {a, q, b, t}, {p, q, r, t}};
  double worst = 0;
  for (const auto& side : sides) {
    const double sx = v.stddev(side[0], side[1]), su = v.stddev(side[2], side[3]);
    if (!(sx <= rigid_std) || !(su <= rigid_std)) return fit;
    // Three standard deviations of the two pairs' difference (the mean of a pose-dependent soft
    // tissue shifts with the poses of each piece), at least 2 mm, at most the radius.
    fit.tolerance_m =
        std::max(fit.tolerance_m, std::clamp(3 * std::hypot(sx, su), 0.002, radius_m));
    worst = std::max(worst, std::abs(v.mean(side[0], side[1]) - v.mean(side[2], side[3])));
  }
  fit.difference_m = worst;
  return fit;
}

// The side difference of a->b in the triangle (b, r, t) when it fits, +inf when it does not or
// when a could nearly as well be r or t (the synthetic gym's foot: sides of 113.0, 112.0 and
// 105.6 mm; a triangle with two sides alike fits its mirror image too, unless time tells them
// apart): every such alternative must differ by a quarter of the tolerance more.
double UniqueMisfit(const DistanceVariation& v, double rigid_std, double radius_m,
                    const std::vector<char>& apart, int n, int a, int p, int q, int b, int r,
                    int t) {
  const double inf = std::numeric_limits<double>::infinity();
  const TriangleFit fit = FitTriangle(v, rigid_std, radius_m, apart, n, a, p, q, b, r, t);
  if (!(fit.difference_m <= fit.tolerance_m)) return inf;
  const int others[4][3] = {{r, b, t}, {r, t, b}, {t, b, r}, {t, r, b}};
  for (const auto& o : others)
    if (FitTriangle(v, rigid_std, radius_m, apart, n, a, p, q, o[0], o[1], o[2]).difference_m <
        fit.difference_m + 0.25 * fit.tolerance_m)
      return inf;
  return fit.difference_m;
}

// The tracks' frames seen and, for every ordered pair, whether they share (almost) no frame
// and follow each other: apart[a * n + b] is 1 when a comes first, 2 when b does, 3 when b lies
// inside a gap of a (a unseen, within the shared frames allowed, over b's whole span: a limb's
// own exercise lost by the labelling and taken up again, its frames a piece of their own), 4
// when a lies inside a gap of b, 0 when they are seen together or (when `ordered`) interleave
// otherwise; without `ordered` tracks that interleave are 1 (a marker in three pieces, the
// labelling having joined the first and the last).
struct TrackSpans {
  int n = 0;
  std::vector<int> seen, first, last;  // first and last: -1 for a track never seen
  std::vector<char> apart;
};
// Frames of track m seen in [from, to], from its running count `seen_before` (frames seen
// before each frame, frame_count + 1 entries).
int SeenWithin(const std::vector<int>& seen_before, int from, int to) {
  return seen_before[to + 1] - seen_before[from];
}
TrackSpans SpansOf(const DistanceVariation& v, const TrackPieceOptions& options,
                   const LabelledSequence& sequence, bool ordered) {
  TrackSpans out;
  const int n = out.n = sequence.marker_count();
  out.seen.assign(n, 0);
  out.first.assign(n, -1);
  out.last.assign(n, -1);
  std::vector<int>& first = out.first;
  std::vector<int>& last = out.last;
  for (int m = 0; m < n; ++m)
    for (int f = 0; f < sequence.frame_count; ++f)
      if (sequence.present(m, f)) {
        ++out.seen[m];
        if (first[m] < 0) first[m] = f;
        last[m] = f;
      }
  std::vector<std::vector<int>> seen_before(n, std::vector<int>(sequence.frame_count + 1, 0));
  for (int m = 0; m < n; ++m)
    for (int f = 0; f < sequence.frame_count; ++f)
      seen_before[m][f + 1] = seen_before[m][f] + sequence.present(m, f);
  out.apart.assign(static_cast<size_t>(n) * n, 0);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      if (a == b || first[a] < 0 || first[b] < 0) continue;
      const double shared = options.max_shared_fraction * std::min(out.seen[a], out.seen[b]);
      if (v.count(a, b) > shared) continue;
      if (last[a] <= first[b] + shared) out.apart[a * n + b] = 1;
      else if (last[b] <= first[a] + shared) out.apart[a * n + b] = 2;
      else if (!ordered) out.apart[a * n + b] = 1;
      else if (SeenWithin(seen_before[a], first[b], last[b]) <= shared) out.apart[a * n + b] = 3;
      else if (SeenWithin(seen_before[b], first[a], last[a]) <= shared) out.apart[a * n + b] = 4;
    }
  return out;
}

// Merges the candidate pairs (misfit, (a, b)) best-fitting first, leaving out a track with two
// candidates that are not pieces of one marker themselves, and joining groups only while all
// their tracks stay apart in time; the merged tracks are removed from `sequence` (indices
// renumbered in track order). Returns the merges.
int MergeCandidates(std::vector<std::pair<double, std::pair<int, int>>> candidates,
                    const TrackSpans& spans, LabelledSequence* sequence) {
  const int n = spans.n;
  const std::vector<char>& apart = spans.apart;
  std::vector<std::pair<double, std::pair<int, int>>> unique;
  for (const auto& c : candidates) {
    const auto [a, b] = c.second;
    bool ambiguous = false;
    for (const auto& o : candidates) {
      const auto [x, y] = o.second;
      if (o.second == c.second) continue;
      for (const auto& [mine, theirs, other] :
           {std::tuple(a, x, y), std::tuple(a, y, x), std::tuple(b, x, y), std::tuple(b, y, x)})
        if (mine == theirs && other != a && other != b &&
            !apart[other * n + (mine == a ? b : a)])
          ambiguous = true;
    }
    if (!ambiguous) unique.push_back(c);
  }
  std::sort(unique.begin(), unique.end());
  PieceGroups groups(n);
  int merges = 0;
  for (const auto& [misfit, ab] : unique) {
    const int ra = groups.Find(ab.first), rb = groups.Find(ab.second);
    if (ra == rb) continue;
    bool all_apart = true;
    for (int x : groups.members[ra])
      for (int y : groups.members[rb]) all_apart = all_apart && apart[x * n + y];
    if (!all_apart) continue;
    groups.Join(std::min(ra, rb), std::max(ra, rb));
    ++merges;
  }
  if (merges == 0) return 0;
  std::vector<char> gone(n, 0);
  for (int m = 0; m < n; ++m) {
    const int into = groups.Find(m);
    if (into == m) continue;
    auto& track = sequence->positions[into];
    for (int f = 0; f < sequence->frame_count; ++f)
      if (sequence->present(m, f) && !IsPresent(track[f])) track[f] = sequence->positions[m][f];
    gone[m] = 1;
  }
  std::vector<std::vector<int>> no_clusters;
  RemoveTracks(gone, sequence, &no_clusters);
  return merges;
}

// Tracks of a bone found rigid with each other (distance std at most `rigid_std`), each seen in
// `min_frames` frames or more: the connected groups of two to `max_size` tracks.
std::vector<std::vector<int>> RigidGroups(const DistanceVariation& v, double rigid_std,
                                          const TrackSpans& spans, int min_frames, int max_size) {
  PieceGroups groups(spans.n);
  for (int a = 0; a < spans.n; ++a)
    for (int b = a + 1; b < spans.n; ++b) {
      if (spans.seen[a] < min_frames || spans.seen[b] < min_frames ||
          !(v.stddev(a, b) <= rigid_std))
        continue;
      const int ra = groups.Find(a), rb = groups.Find(b);
      if (ra != rb) groups.Join(ra, rb);
    }
  std::vector<std::vector<int>> out;
  for (int r = 0; r < spans.n; ++r)
    if (groups.root[r] == r && groups.members[r].size() >= 2 &&
        static_cast<int>(groups.members[r].size()) <= max_size) {
      out.push_back(groups.members[r]);
      std::sort(out.back().begin(), out.back().end());
    }
  return out;
}

// The frame of `group` nearest its end (`last`) or its start (otherwise), within `window` frames
// of that edge, in which the most of its tracks are seen.
int PoseFrame(const LabelledSequence& seq, const std::vector<int>& group, int edge, int window,
              bool last) {
  int best = edge, most = -1;
  for (int i = 0; i <= window; ++i) {
    const int f = last ? edge - i : edge + i;
    if (f < 0 || f >= seq.frame_count) break;
    int seen = 0;
    for (int m : group) seen += seq.present(m, f);
    if (seen > most) {
      most = seen;
      best = f;
    }
  }
  return best;
}

// The rotation that carries the bone from frame `fa` of tracks `from`, turned first by
// `predicted`, onto frame `fb` of tracks `to` (from[i] becoming to[i]), over the pairs seen there:
// for two markers the least rotation of one line onto the other (a turn about the line is not
// seen), for more the rigid fit's (Kabsch); nullopt with fewer than two pairs.
std::optional<Eigen::Matrix3d> Turn(const LabelledSequence& seq, const std::vector<int>& from,
                                    const std::vector<int>& to, int fa, int fb,
                                    const Eigen::Matrix3d& predicted) {
  std::vector<Eigen::Vector3d> x, y;
  for (size_t i = 0; i < from.size(); ++i)
    if (seq.present(from[i], fa) && seq.present(to[i], fb)) {
      x.push_back(predicted * seq.positions[from[i]][fa]);
      y.push_back(seq.positions[to[i]][fb]);
    }
  if (x.size() < 2) return std::nullopt;
  if (x.size() == 2)
    return Eigen::Quaterniond::FromTwoVectors(x[1] - x[0], y[1] - y[0]).toRotationMatrix();
  return FitRigidTransform(x, y).linear();
}

// The angle of the turn that is left between frame `fa` of `from` and frame `fb` of `to` once
// the bone has been turned by `predicted`; NaN with fewer than two pairs seen.
double TurnAngle(const LabelledSequence& seq, const std::vector<int>& from,
                 const std::vector<int>& to, int fa, int fb,
                 const Eigen::Matrix3d& predicted = Eigen::Matrix3d::Identity()) {
  const std::optional<Eigen::Matrix3d> r = Turn(seq, from, to, fa, fb, predicted);
  if (!r) return std::numeric_limits<double>::quiet_NaN();
  return std::acos(std::clamp((r->trace() - 1) / 2, -1.0, 1.0));
}

// The bone's angular velocity (world frame, radians per second) at the edge `edge` of the
// frames of `group` (its last frame before a gap when `last`, else its first after it): the turn
// of the same tracks between the pose frame at the edge and one `turn_rate_window_s` further in;
// nullopt when no two tracks are seen in both. The same tracks on both frames: no map is assumed.
std::optional<Eigen::Vector3d> TurnRate(const LabelledSequence& seq, const std::vector<int>& group,
                                        int edge, const TrackPieceOptions& options, bool last) {
  const int pose_window = static_cast<int>(options.pose_window_s * seq.rate_hz);
  const int step = std::max(1, static_cast<int>(options.turn_rate_window_s * seq.rate_hz));
  const int at = PoseFrame(seq, group, edge, pose_window, last);
  const int inner = PoseFrame(seq, group, last ? at - step : at + step, step, last);
  if (inner < 0 || inner >= seq.frame_count || inner == at) return std::nullopt;
  const int f0 = std::min(at, inner), f1 = std::max(at, inner);
  const std::optional<Eigen::Matrix3d> r =
      Turn(seq, group, group, f0, f1, Eigen::Matrix3d::Identity());
  if (!r) return std::nullopt;
  const Eigen::AngleAxisd turn(*r);
  return Eigen::Vector3d(turn.angle() * turn.axis() * seq.rate_hz / (f1 - f0));
}

// The bone's turn from frame `fa` (the last pose of `before`, whose tracks end at `ends`) to
// frame `fb` (the first of `after`, starting at `starts`) predicted from its angular velocity on
// either side of the gap: the mean of the two, constant over the gap (exact for a rate that
// changes at a steady pace). Nullopt when a side has no rate, or when the rates differ by so
// much that half their difference over the gap exceeds `max_rate_change_turn_rad` (a bone that
// starts or stops turning in the gap: any turn is possible).
std::optional<Eigen::Matrix3d> PredictedTurn(const LabelledSequence& seq,
                                             const std::vector<int>& before,
                                             const std::vector<int>& after, int ends, int starts,
                                             int fa, int fb, const TrackPieceOptions& options) {
  const std::optional<Eigen::Vector3d> rate_before = TurnRate(seq, before, ends, options, true);
  const std::optional<Eigen::Vector3d> rate_after = TurnRate(seq, after, starts, options, false);
  if (!rate_before || !rate_after) return std::nullopt;
  const double seconds = (fb - fa) / seq.rate_hz;
  if (0.5 * (*rate_after - *rate_before).norm() * seconds > options.max_rate_change_turn_rad)
    return std::nullopt;
  const Eigen::Vector3d turn = 0.5 * (*rate_before + *rate_after) * seconds;
  if (turn.norm() < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(turn.norm(), turn.normalized()).toRotationMatrix();
}

// The least turn over the maps tried, the map that gives it and the next least turn: the map is
// taken when it turns the bone at most some angle and every other map clearly more.
struct LeastTurn {
  double best = std::numeric_limits<double>::infinity();
  double next = std::numeric_limits<double>::infinity();
  std::vector<int> map;
  void Offer(double turn, const std::vector<int>& candidate) {
    if (turn < best) {
      next = best;
      best = turn;
      map = candidate;
    } else {
      next = std::min(next, turn);
    }
  }
  bool Clear(double max_turn_rad, double min_margin_rad) const {
    return best <= max_turn_rad && next - best >= min_margin_rad;
  }
};

// The least raw turn and the least turn left over the prediction, offered every map alike.
struct TurnSearch {
  std::optional<Eigen::Matrix3d> predicted;
  LeastTurn raw, left;
  // Whether `map` was offered already (each map may come up more than once).
  bool Offered(const std::vector<int>& map) const { return map == raw.map || map == left.map; }
  void Offer(const LabelledSequence& seq, const std::vector<int>& from,
             const std::vector<int>& to, int fa, int fb, const std::vector<int>& map) {
    const double turn = TurnAngle(seq, from, to, fa, fb);
    if (std::isnan(turn)) return;
    raw.Offer(turn, map);
    if (predicted) left.Offer(TurnAngle(seq, from, to, fa, fb, *predicted), map);
  }
  // The map the prediction leaves least turn to, when that is clear; else the map that turns
  // the bone least, when that is under `max_turn_rad` and clear; else null.
  const LeastTurn* Chosen(const TrackPieceOptions& options, double max_turn_rad) const {
    if (predicted && left.Clear(options.max_predicted_turn_rad, options.min_turn_margin_rad))
      return &left;
    if (raw.Clear(max_turn_rad, options.min_turn_margin_rad)) return &raw;
    return nullptr;
  }
};

// Whether the map from[i] -> to[i] keeps the bone's shape: every pair of `from` seen together
// keeps its mean distance in `to` (within three standard deviations of the difference, at least
// 2 mm, at most `radius_m`), and at least one pair is.
bool KeepsShape(const DistanceVariation& v, double radius_m, const std::vector<int>& from,
                const std::vector<int>& to) {
  int pairs = 0;
  for (size_t i = 0; i < from.size(); ++i)
    for (size_t j = i + 1; j < from.size(); ++j) {
      const double sx = v.stddev(from[i], from[j]), sy = v.stddev(to[i], to[j]);
      if (!std::isfinite(sx) || !std::isfinite(sy)) continue;
      const double tolerance = std::clamp(3 * std::hypot(sx, sy), 0.002, radius_m);
      if (std::abs(v.mean(from[i], from[j]) - v.mean(to[i], to[j])) > tolerance) return false;
      ++pairs;
    }
  return pairs > 0;
}

// For groups `before` and `after` (every track of `before` ending before every one of `after`
// starts), the maps of the smaller group into the larger that keep the bone's shape, and of
// them the one that turns the bone least from `before`'s last pose to `after`'s first: when it
// turns it little and every other map clearly more, its pairs go to `candidates` as
// (angle, (a, b)).
void TurnCandidates(const DistanceVariation& v, const TrackPieceOptions& options,
                    const LabelledSequence& seq, const TrackSpans& spans,
                    const std::vector<int>& before, const std::vector<int>& after,
                    std::vector<std::pair<double, std::pair<int, int>>>* candidates) {
  int ends = -1, starts = seq.frame_count;
  for (int a : before) ends = std::max(ends, spans.last[a]);
  for (int b : after) starts = std::min(starts, spans.first[b]);
  const int window = static_cast<int>(options.pose_window_s * seq.rate_hz);
  const int fa = PoseFrame(seq, before, ends, window, true);
  const int fb = PoseFrame(seq, after, starts, window, false);
  const bool forward = before.size() <= after.size();
  const std::vector<int>& small = forward ? before : after;
  std::vector<int> large = forward ? after : before;
  std::sort(large.begin(), large.end());
  TurnSearch search;
  search.predicted = PredictedTurn(seq, before, after, ends, starts, fa, fb, options);
  std::vector<int> image(small.size());
  do {
    // The map of `small` onto the first of `large` (each map comes up once per order of the rest).
    std::copy(large.begin(), large.begin() + small.size(), image.begin());
    const std::vector<int>& from = forward ? small : image;
    const std::vector<int>& to = forward ? image : small;
    if (search.Offered(image) || !KeepsShape(v, options.radius_m, from, to)) continue;
    search.Offer(seq, from, to, fa, fb, image);
  } while (std::next_permutation(large.begin(), large.end()));
  const LeastTurn* least = search.Chosen(options, options.max_turn_rad);
  if (!least) return;
  for (size_t i = 0; i < small.size(); ++i) {
    const int a = small[i], b = least->map[i];
    candidates->push_back({least->best, {std::min(a, b), std::max(a, b)}});
  }
}

// Whether tracks `from` in frame `fa` and `to` in frame `fb` (from[i] becoming to[i]) are one
// rigid shape: every pair seen in both keeps its distance within `tolerance_m`, and one pair is.
bool KeepsRigidShape(const LabelledSequence& seq, const std::vector<int>& from,
                     const std::vector<int>& to, int fa, int fb, double tolerance_m) {
  int pairs = 0;
  for (size_t i = 0; i < from.size(); ++i)
    for (size_t j = i + 1; j < from.size(); ++j) {
      if (!seq.present(from[i], fa) || !seq.present(from[j], fa) || !seq.present(to[i], fb) ||
          !seq.present(to[j], fb))
        continue;
      const double before = (seq.positions[from[i]][fa] - seq.positions[from[j]][fa]).norm();
      const double after = (seq.positions[to[i]][fb] - seq.positions[to[j]][fb]).norm();
      if (std::abs(before - after) > tolerance_m) return false;
      ++pairs;
    }
  return pairs > 0;
}

// Joins the tails of a group's tracks across a gap in which none of them is seen (the bone hidden
// whole, the labelling having bridged it) by the map that turns the bone least, when that is not
// the labelling's own and is clear as MergePiecesByTurn wants it. Returns the tracks whose tails
// changed.
int RejoinAcrossHiddenGap(const TrackPieceOptions& options, const std::vector<int>& group,
                          int gap_from, int gap_to, LabelledSequence* seq) {
  const int window = static_cast<int>(options.pose_window_s * seq->rate_hz);
  const int fa = PoseFrame(*seq, group, gap_from - 1, window, true);
  const int fb = PoseFrame(*seq, group, gap_to, window, false);
  std::vector<int> tails = group;  // tails[i]: the track whose tail group[i] takes
  TurnSearch search;
  search.predicted = PredictedTurn(*seq, group, group, gap_from - 1, gap_to, fa, fb, options);
  do {
    if (search.Offered(tails) || !KeepsRigidShape(*seq, group, tails, fa, fb, options.radius_m))
      continue;
    search.Offer(*seq, group, tails, fa, fb, tails);
  } while (std::next_permutation(tails.begin(), tails.end()));
  const LeastTurn* least = search.Chosen(options, options.max_rejoin_turn_rad);
  if (!least || least->map == group) return 0;
  const std::vector<int>& best_tails = least->map;
  std::vector<std::vector<Eigen::Vector3d>> cut(group.size());
  for (size_t i = 0; i < group.size(); ++i)
    cut[i].assign(seq->positions[group[i]].begin() + gap_to, seq->positions[group[i]].end());
  int changed = 0;
  for (size_t i = 0; i < group.size(); ++i) {
    const size_t from = std::find(group.begin(), group.end(), best_tails[i]) - group.begin();
    std::copy(cut[from].begin(), cut[from].end(), seq->positions[group[i]].begin() + gap_to);
    changed += best_tails[i] != group[i];
  }
  return changed;
}

// The gaps of at least `min_frames` in which no track of `group` is seen while every one of them
// is seen before and after: [from, to) each.
std::vector<std::pair<int, int>> HiddenGaps(const LabelledSequence& seq,
                                            const std::vector<int>& group, int min_frames) {
  std::vector<std::pair<int, int>> gaps;
  std::vector<int> first(group.size(), -1), last(group.size(), -1);
  for (size_t i = 0; i < group.size(); ++i)
    for (int f = 0; f < seq.frame_count; ++f)
      if (seq.present(group[i], f)) {
        if (first[i] < 0) first[i] = f;
        last[i] = f;
      }
  const int from = *std::max_element(first.begin(), first.end());
  const int to = *std::min_element(last.begin(), last.end());
  if (*std::min_element(first.begin(), first.end()) < 0) return gaps;
  int start = -1;
  for (int f = from; f <= to; ++f) {
    bool any = false;
    for (int m : group) any = any || seq.present(m, f);
    if (!any && start < 0) start = f;
    if (any && start >= 0) {
      if (f - start >= min_frames) gaps.push_back({start, f});
      start = -1;
    }
  }
  return gaps;
}

}  // namespace

int MergePiecesByTurn(const DistanceVariation& v, double rigid_std_m,
                      const TrackPieceOptions& options, LabelledSequence* sequence) {
  const int max_gap = static_cast<int>(options.max_hidden_s * sequence->rate_hz);
  // The labelling's joins across the gaps in which a bone was hidden whole, first.
  int rejoined = 0;
  const int min_hidden = std::max(1, static_cast<int>(options.min_hidden_s * sequence->rate_hz));
  for (const auto& group :
       RigidGroups(v, rigid_std_m, SpansOf(v, options, *sequence, true), options.min_piece_frames,
                   options.max_turn_group))
    for (const auto& [from, to] : HiddenGaps(*sequence, group, min_hidden))
      if (to - from <= max_gap)
        rejoined += RejoinAcrossHiddenGap(options, group, from, to, sequence);
  const TrackSpans spans = SpansOf(v, options, *sequence, true);
  const int n = spans.n;
  const std::vector<std::vector<int>> groups =
      RigidGroups(v, rigid_std_m, spans, options.min_piece_frames, options.max_turn_group);
  std::vector<std::pair<double, std::pair<int, int>>> candidates;  // (angle, (a, b))
  for (const auto& before : groups)
    for (const auto& after : groups) {
      if (&before == &after) continue;
      bool apart = true;
      int ends = -1, starts = sequence->frame_count;
      for (int a : before)
        for (int b : after) {
          apart = apart && spans.apart[a * n + b] == 1;
          ends = std::max(ends, spans.last[a]);
          starts = std::min(starts, spans.first[b]);
        }
      if (apart && starts - ends <= max_gap)
        TurnCandidates(v, options, *sequence, spans, before, after, &candidates);
    }
  return rejoined + MergeCandidates(std::move(candidates), spans, sequence);
}

int MergePiecesByShape(const DistanceVariation& v, double rigid_std_m,
                       const TrackPieceOptions& options, LabelledSequence* sequence) {
  const TrackSpans spans = SpansOf(v, options, *sequence, true);
  const int n = spans.n;
  const std::vector<char>& apart = spans.apart;
  const std::vector<int>& seen = spans.seen;
  std::vector<std::vector<int>> partners(n);
  for (int a = 0; a < n; ++a)
    for (int p = 0; p < n; ++p)
      if (p != a && v.stddev(a, p) <= rigid_std_m) partners[a].push_back(p);
  std::vector<std::pair<double, std::pair<int, int>>> candidates;  // (misfit, (a, b))
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      if (!apart[a * n + b] || seen[a] < options.min_piece_frames ||
          seen[b] < options.min_piece_frames)
        continue;
      double best = std::numeric_limits<double>::infinity();
      for (int p : partners[a])
        for (int q : partners[a])
          for (int r : partners[b])
            for (int t : partners[b])
              if (p < q && r != t)
                best = std::min(best, UniqueMisfit(v, rigid_std_m, options.radius_m, apart, n, a,
                                                   p, q, b, r, t));
      if (std::isfinite(best)) candidates.push_back({best, {a, b}});
    }
  return MergeCandidates(std::move(candidates), spans, sequence);
}

int MergePiecesByPartner(const DistanceVariation& v, double rigid_std_m,
                         const TrackPieceOptions& options, LabelledSequence* sequence) {
  // The pieces' order does not matter here: one partner holds no correspondence to keep.
  const TrackSpans spans = SpansOf(v, options, *sequence, false);
  const int n = spans.n;
  std::vector<std::pair<double, std::pair<int, int>>> candidates;  // (misfit, (a, b))
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      if (!spans.apart[a * n + b] || spans.seen[a] < options.min_piece_frames ||
          spans.seen[b] < options.min_piece_frames)
        continue;
      // Every track rigid with both must keep one distance to both (within three standard
      // deviations of the difference, at least 2 mm, at most the radius); the worst share of
      // the tolerance is the misfit.
      int common = 0;
      double misfit = 0;
      for (int p = 0; p < n && std::isfinite(misfit); ++p) {
        const double sa = v.stddev(a, p), sb = v.stddev(b, p);
        if (p == a || p == b || !(sa <= rigid_std_m) || !(sb <= rigid_std_m)) continue;
        const double tolerance = std::clamp(3 * std::hypot(sa, sb), 0.002, options.radius_m);
        const double difference = std::abs(v.mean(a, p) - v.mean(b, p));
        misfit = difference <= tolerance ? std::max(misfit, difference / tolerance)
                                         : std::numeric_limits<double>::infinity();
        ++common;
      }
      if (common > 0 && std::isfinite(misfit)) candidates.push_back({misfit, {a, b}});
    }
  return MergeCandidates(std::move(candidates), spans, sequence);
}

int MergeTrackPiecesAcrossBones(const TrackPieceOptions& options, LabelledSequence* sequence,
                                std::vector<std::vector<int>>* clusters) {
  std::vector<char> gone(sequence->marker_count(), 0);
  int merges = 0;  // and drops
  // A marker in three pieces takes two passes (the second piece joins the merged track).
  for (int pass = 0; pass < 4; ++pass) {
    const int made = MergeOnePass(options, sequence, clusters, &gone);
    merges += made;
    if (made == 0) break;
  }
  const int min_frames = static_cast<int>(options.min_track_coverage * sequence->frame_count);
  for (int m = 0; m < sequence->marker_count(); ++m) {
    if (gone[m]) continue;
    int seen = 0;
    for (int f = 0; f < sequence->frame_count; ++f) seen += sequence->present(m, f);
    if (seen >= options.min_piece_frames && seen < min_frames) {
      gone[m] = 1;
      ++merges;
    }
  }
  if (merges > 0) RemoveTracks(gone, sequence, clusters);
  return merges;
}

void RemoveTracks(const std::vector<char>& gone, LabelledSequence* sequence,
                  std::vector<std::vector<int>>* clusters) {
  std::vector<int> renumbered(sequence->marker_count(), -1);
  std::vector<std::vector<Eigen::Vector3d>> kept;
  for (int m = 0; m < sequence->marker_count(); ++m)
    if (!gone[m]) {
      renumbered[m] = static_cast<int>(kept.size());
      kept.push_back(std::move(sequence->positions[m]));
    }
  sequence->positions = std::move(kept);
  std::vector<std::vector<int>> out;
  for (const std::vector<int>& cluster : *clusters) {
    std::vector<int> now;
    for (int m : cluster)
      if (renumbered[m] >= 0) now.push_back(renumbered[m]);
    if (!now.empty()) out.push_back(std::move(now));
  }
  *clusters = std::move(out);
}

}  // namespace mocap::calibrator
