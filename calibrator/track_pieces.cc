#include "calibrator/track_pieces.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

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
          worst, std::abs((seq.positions[piece][f] - seq.positions[partners[i]][f]).norm() - keeps[i]));
    }
    if (seen < 2) continue;
    out.closest_m = std::min(out.closest_m, worst);
    out.frames += worst <= radius_m;
  }
  return out;
}

// One pass: every pair (piece, track of a cluster of three or more) that qualifies, the nearest
// first, each track in at most one merge. Returns the merges.
int MergeOnePass(const TrackPieceOptions& options, LabelledSequence* seq,
                 std::vector<std::vector<int>>* clusters, std::vector<char>* gone) {
  std::vector<int> cluster_of(seq->marker_count(), -1);
  for (size_t c = 0; c < clusters->size(); ++c)
    for (int m : (*clusters)[c]) cluster_of[m] = static_cast<int>(c);
  std::vector<int> frames_seen(seq->marker_count(), 0);
  for (int m = 0; m < seq->marker_count(); ++m)
    for (int f = 0; f < seq->frame_count; ++f) frames_seen[m] += seq->present(m, f);
  std::vector<std::tuple<double, int, int>> candidates;  // (closest, piece, track)
  for (const std::vector<int>& cluster : *clusters) {
    if (cluster.size() < 3) continue;
    for (int track : cluster) {
      if ((*gone)[track]) continue;
      std::vector<int> partners;
      for (int p : cluster)
        if (p != track && !(*gone)[p]) partners.push_back(p);
      if (partners.size() < 2) continue;
      for (int piece = 0; piece < seq->marker_count(); ++piece) {
        if ((*gone)[piece] || piece == track || cluster_of[piece] < 0 ||
            frames_seen[piece] < options.min_piece_frames)
          continue;
        if (!RarelyTogether(*seq, piece, track, options.max_shared_fraction)) continue;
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

}  // namespace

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
