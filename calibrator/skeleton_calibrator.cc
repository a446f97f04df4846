#include "calibrator/skeleton_calibrator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>

#include "calibrator/bone_motion.h"
#include "calibrator/marker_spread.h"
#include "calibrator/pair_stats.h"
#include "calibrator/track_pieces.h"

namespace mocap::calibrator {
namespace {

void Report(CalibrationProgress progress, void* context, const std::string& step, double f) {
  if (progress) progress(step, f, context);
}

// Largest displacement of any marker from its first position: zero for a sequence without
// motion.
double LargestMotion(const LabelledSequence& s) {
  double largest = 0;
  for (const auto& trajectory : s.positions) {
    const Eigen::Vector3d* first = nullptr;
    for (const auto& p : trajectory) {
      if (!IsPresent(p)) continue;
      if (!first) first = &p;
      largest = std::max(largest, (p - *first).norm());
    }
  }
  return largest;
}

// The value of a trajectory at the frame nearest to `frame` where it is present, at most
// `within` frames away (-1: anywhere).
bool Nearest(const std::vector<Eigen::Vector3d>& t, int frame, Eigen::Vector3d* out,
             int within = -1) {
  const int n = static_cast<int>(t.size());
  for (int d = 0; d < (within >= 0 ? std::min(n, within + 1) : n); ++d)
    for (int f : {frame - d, frame + d})
      if (f >= 0 && f < n && IsPresent(t[f])) {
        *out = t[f];
        return true;
      }
  return false;
}

// Joint-to-joint distance std over the frames where both joints are known.
double LengthStd(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  PairStats length;
  for (size_t f = 0; f < a.size(); ++f)
    if (IsPresent(a[f]) && IsPresent(b[f])) length.Add((a[f] - b[f]).norm());
  return length.n < 2 ? 0 : length.stddev();
}

// Soft tissue can make the markers of one bone look less rigid than the clustering's noise
// level; the bone is then split in two joined by a joint that never turns, or one that a rigid
// fit of both bones together explains nearly as well (`union_ratio` times the joint's cost; the
// trunk of a jump, whose spine bends a little everywhere and nowhere much). Such joints are
// undone: the child's markers go to the parent. Returns whether any was.
bool MergeStillJoints(const LabelledSequence& seq, const GrownStructure& grown,
                      double min_rotation_rad, double union_ratio, int fit_frames,
                      std::vector<std::vector<int>>* markers_of_bone) {
  std::vector<int> into(markers_of_bone->size(), -1);
  bool merged = false;
  for (const auto& j : grown.joints) {
    bool still = j.rotation_rad >= 0 && j.rotation_rad < min_rotation_rad;
    // A joint never determined (infinite cost) is no evidence for a rigid union.
    if (!still && union_ratio > 0 && std::isfinite(j.cost_m)) {
      std::vector<int> u = (*markers_of_bone)[j.bone_a];
      u.insert(u.end(), (*markers_of_bone)[j.bone_b].begin(), (*markers_of_bone)[j.bone_b].end());
      still = RigidUnionFit(seq, u, fit_frames) <= union_ratio * j.cost_m;
    }
    if (still) {
      int parent = j.bone_a;
      while (into[parent] >= 0) parent = into[parent];
      into[j.bone_b] = parent;
      merged = true;
    }
  }
  if (!merged) return false;
  std::vector<std::vector<int>> out;
  for (size_t b = 0; b < into.size(); ++b) {
    int root = static_cast<int>(b);
    while (into[root] >= 0) root = into[root];
    if (root != static_cast<int>(b)) {
      auto& target = (*markers_of_bone)[root];
      target.insert(target.end(), (*markers_of_bone)[b].begin(), (*markers_of_bone)[b].end());
      (*markers_of_bone)[b].clear();
    }
  }
  for (auto& bone : *markers_of_bone)
    if (!bone.empty()) out.push_back(std::move(bone));
  *markers_of_bone = std::move(out);
  return true;
}

// A bone that joins the tree nowhere may hold a marker of a neighbouring bone whose joint barely
// turned in the distances the clustering saw (the hand's one marker on a forearm): it drags the
// bone's rigid fit, and every joint of the bone fails. Its markers are given a bone of their own
// in turn, the least rigid with the rest (largest mean distance std) first; the first split that
// leaves fewer bones out is kept.
void SplitUnattachedBones(const LabelledSequence& seq, const Eigen::MatrixXd& stddev,
                          const JointEstimationOptions& options, double max_cost,
                          std::vector<std::vector<int>>* clustered, GrownStructure* grown) {
  const std::vector<int> unattached = grown->unattached;
  for (int b : unattached) {
    const std::vector<int>& bone = (*clustered)[b];
    if (bone.size() < 4) continue;  // the rest must keep a frame of three
    // Each marker's looseness is summed over the bone as it stands, before the sort: summed over
    // the vector being sorted, it changed as the sort moved elements, and an inconsistent
    // comparator let std::sort run past the vector's end.
    std::vector<std::pair<double, int>> by_looseness;
    for (int m : bone) {
      double sum = 0;
      for (int x : bone)
        if (x != m && std::isfinite(stddev(m, x))) sum += stddev(m, x);
      by_looseness.emplace_back(-sum, m);
    }
    std::sort(by_looseness.begin(), by_looseness.end());
    for (const auto& entry : by_looseness) {
      const int m = entry.second;
      std::vector<std::vector<int>> trial = *clustered;
      std::erase(trial[b], m);
      trial.push_back({m});
      std::vector<BoneMotion> bones;
      for (const auto& t : trial) bones.push_back(EstimateBoneMotion(seq, t));
      GrownStructure g = GrowStructure(seq, bones, options, max_cost);
      if (g.unattached.size() >= grown->unattached.size()) continue;
      // Appending a bone keeps the indices of the others, so the loop goes on with them.
      *clustered = std::move(trial);
      *grown = std::move(g);
      break;
    }
  }
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  auto nth = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), nth, v.end());
  return *nth;
}

// The bones of the tree that `bone` could hang from, the cheapest first, at most `count`.
std::vector<int> CheapestParents(const GrownStructure& grown, int bone, size_t count) {
  const int n = static_cast<int>(grown.cost.size());
  std::vector<char> in_tree(n, 0);
  if (grown.root >= 0) in_tree[grown.root] = 1;
  for (const auto& j : grown.joints) in_tree[j.bone_b] = 1;
  std::vector<std::pair<double, int>> by_cost;
  for (int a = 0; a < n; ++a)
    if (in_tree[a] && std::isfinite(grown.cost[a][bone]))
      by_cost.push_back({grown.cost[a][bone], a});
  std::sort(by_cost.begin(), by_cost.end());
  std::vector<int> parents;
  for (size_t i = 0; i < by_cost.size() && i < count; ++i) parents.push_back(by_cost[i].second);
  return parents;
}

// A sequence with the tree's joint centres added as virtual markers, each on both its bones, so
// that a bone of one or two markers still has a frame.
struct WithJointMarkers {
  LabelledSequence seq;
  std::vector<std::vector<int>> bones;
};

WithJointMarkers AddJointMarkers(const LabelledSequence& seq,
                                 const std::vector<std::vector<int>>& clustered,
                                 const GrownStructure& grown) {
  WithJointMarkers w{seq, clustered};
  for (const auto& j : grown.joints) {
    w.seq.positions.push_back(j.world);
    w.bones[j.bone_a].push_back(w.seq.marker_count() - 1);
    w.bones[j.bone_b].push_back(w.seq.marker_count() - 1);
  }
  return w;
}

// Each sample's distance from a joint centre fixed in the parent's frame, and per marker the
// median of those distances (its radius) and their robust spread.
class DistancesToJoint {
 public:
  DistancesToJoint(const LabelledSequence& seq, const std::vector<int>& markers,
                   const BoneMotion& parent, const std::vector<int>& frames)
      : seq_(seq), markers_(markers), parent_(parent), frames_(frames),
        distance_(markers.size(), std::vector<double>(seq.frame_count, -1)),
        radius_(markers.size(), 0), spread_(markers.size(), 0) {}

  void Measure(const JointEstimate& j) {
    for (size_t i = 0; i < markers_.size(); ++i) {
      const int m = markers_[i];
      std::vector<double> d;
      for (int f : frames_)
        if (seq_.present(m, f)) {
          const Eigen::Vector3d centre = parent_.world_from_local[f] * j.centre_in_a;
          distance_[i][f] = (centre - seq_.positions[m][f]).norm();
          d.push_back(distance_[i][f]);
        }
      radius_[i] = Median(d);
      for (double& x : d) x = std::abs(x - radius_[i]);
      spread_[i] = 1.4826 * Median(d);
    }
  }

  // RMS over the markers seen in frame f of their distance off their radius.
  double Residual(int f) const {
    double sq = 0;
    int k = 0;
    for (size_t i = 0; i < markers_.size(); ++i)
      if (distance_[i][f] >= 0) {
        sq += (distance_[i][f] - radius_[i]) * (distance_[i][f] - radius_[i]);
        ++k;
      }
    return k ? std::sqrt(sq / k) : 0.0;
  }

  double Cost(const std::vector<int>& frames) const {
    double sq = 0;
    for (int f : frames) sq += Residual(f) * Residual(f);
    return frames.empty() ? 0 : std::sqrt(sq / frames.size());
  }

  // The (track, frame) samples off their radius by more than `radius_m` or five robust spreads;
  // `samples` counts every sample measured.
  std::vector<std::pair<int, int>> Off(double radius_m, int* samples) const {
    std::vector<std::pair<int, int>> off;
    *samples = 0;
    for (size_t i = 0; i < markers_.size(); ++i)
      for (int f : frames_) {
        if (distance_[i][f] < 0) continue;
        ++*samples;
        if (std::abs(distance_[i][f] - radius_[i]) > std::max(radius_m, 5 * spread_[i]))
          off.push_back({markers_[i], f});
      }
    return off;
  }

 private:
  const LabelledSequence& seq_;
  const std::vector<int>& markers_;
  const BoneMotion& parent_;
  const std::vector<int>& frames_;
  std::vector<std::vector<double>> distance_;
  std::vector<double> radius_, spread_;
};

// The joint solved on `sample`, then twice more without the frames whose residual is above three
// times the median; `sample` keeps the frames of the last solve.
JointEstimate SolveTrimmed(const LabelledSequence& work, const BoneMotion& parent,
                           const BoneMotion& child, const JointEstimationOptions& options,
                           DistancesToJoint* distances, std::vector<int>* sample) {
  JointEstimate j = SolveJoint(work, parent, child, *sample, options);
  for (int pass = 0; pass < 2 && j.feasible; ++pass) {
    distances->Measure(j);
    std::vector<double> r;
    for (int f : *sample) r.push_back(distances->Residual(f));
    const double limit = 3 * Median(r);
    std::vector<int> kept;
    for (int f : *sample)
      if (distances->Residual(f) <= limit) kept.push_back(f);
    if (kept.size() < 30) break;
    *sample = std::move(kept);
    j = SolveJoint(work, parent, child, *sample, options, &j);
  }
  if (j.feasible) distances->Measure(j);
  return j;
}

// A track that holds another marker's samples for a while (the labelling followed the left
// elbow's track onto the right elbow for 44 frames of the studio's seed-3 gym, the right elbow's
// onto the left one for 25 frames after the left arm's tracks ended in its upper-body gym) is far
// from its joint in those frames, and the frames chosen to span a joint's motion are just those:
// every joint of the bone fails, and the bones beyond it have no parent. Against each bone of the
// tree with a frame (its markers and its joint centres), the cheapest first, the joint is solved
// on frames spread over the take and solved again without the frames that fit worst (three times
// the median residual), twice; when it then costs at most `max_cost`, the samples of `bone`'s
// tracks whose distance to that joint is off their median by more than `radius_m` (markers sit
// centimetres apart: a sample that far off is of another marker), or five robust standard
// deviations where soft tissue moves it more, are left out of `cleaned`, as long as they are at
// most 5 % of the bone's samples. Returns how many.
int DropSamplesOffTheirJoint(const LabelledSequence& seq,
                             const std::vector<std::vector<int>>& clustered,
                             const GrownStructure& grown, int bone,
                             const JointEstimationOptions& options, double max_cost,
                             double radius_m, LabelledSequence* cleaned) {
  const std::vector<int>& markers = clustered[bone];
  const WithJointMarkers work = AddJointMarkers(seq, clustered, grown);
  const BoneMotion child = EstimateBoneMotion(work.seq, markers);
  for (int a : CheapestParents(grown, bone, 3)) {
    const BoneMotion parent = EstimateBoneMotion(work.seq, work.bones[a]);
    if (!parent.rigid) continue;
    std::vector<int> usable;
    for (int f = 0; f < seq.frame_count; ++f) {
      bool seen = false;
      for (int m : markers) seen = seen || seq.present(m, f);
      if (seen && parent.valid[f]) usable.push_back(f);
    }
    if (usable.size() < 30) continue;
    std::vector<int> sample;
    const size_t want = std::min<size_t>(240, usable.size());
    for (size_t i = 0; i < want; ++i) sample.push_back(usable[i * usable.size() / want]);
    DistancesToJoint distances(seq, markers, parent, usable);
    const JointEstimate j = SolveTrimmed(work.seq, parent, child, options, &distances, &sample);
    if (!j.feasible || distances.Cost(sample) > max_cost) continue;
    int samples = 0;
    const std::vector<std::pair<int, int>> off = distances.Off(radius_m, &samples);
    // A track that mostly follows its marker loses a few of its samples; a joint that fits only
    // once a large share of them is gone is no joint of this bone (the trimmed solve of a forearm
    // against the trunk fits a fifth of the frames).
    if (off.size() * 20 > static_cast<size_t>(samples)) continue;
    for (const auto& [m, f] : off) cleaned->positions[m][f] = MissingPoint();
    return static_cast<int>(off.size());
  }
  return 0;
}

// Standard deviation of the distance between tracks a and b over the frames where `while` is
// seen too; 0 when they share fewer than two.
double DistanceStdWhileSeen(const LabelledSequence& seq, int a, int b, int while_seen) {
  PairStats distance;
  for (int f = 0; f < seq.frame_count; ++f)
    if (seq.present(a, f) && seq.present(b, f) && seq.present(while_seen, f))
      distance.Add((seq.positions[a][f] - seq.positions[b][f]).norm());
  return distance.n < 2 ? 0 : distance.stddev();
}

// Moves a marker of a child bone to its parent when it is rigid with every marker of both (it
// sits on the joint's axis), as long as the child keeps a marker. Being rigid with both is
// evidence of the axis only when the joint turned while the marker was seen: a track that holds
// none of the frames in which its limb moved (a foot marker lost through the leg's own exercise)
// is rigid with every bone of the limb, and moved to the shank it keeps the foot's frames out of
// every fit of the shank and its joints. So some other marker of the child must move against
// the parent's (distance std over the marker's frames above the rigid level).
bool MoveJointMarkersToParents(const LabelledSequence& seq, const Eigen::MatrixXd& stddev,
                               double rigid_std, const GrownStructure& grown,
                               std::vector<std::vector<int>>* markers_of_bone) {
  auto rigid_with = [&](int m, const std::vector<int>& bone) {
    int partners = 0;
    for (int x : bone) {
      if (x == m || !std::isfinite(stddev(m, x))) continue;
      if (stddev(m, x) > rigid_std) return false;
      ++partners;
    }
    return partners > 0;
  };
  auto turned_while_seen = [&](int m, const std::vector<int>& parent,
                               const std::vector<int>& child) {
    for (int x : child)
      for (int p : parent)
        if (x != m && DistanceStdWhileSeen(seq, x, p, m) > rigid_std) return true;
    return false;
  };
  bool moved = false;
  for (const auto& j : grown.joints) {
    auto& parent = (*markers_of_bone)[j.bone_a];
    auto& child = (*markers_of_bone)[j.bone_b];
    for (size_t k = 0; k < child.size() && child.size() > 1; ++k) {
      const int m = child[k];
      if (!rigid_with(m, parent) || !rigid_with(m, child) ||
          !turned_while_seen(m, parent, child))
        continue;
      parent.push_back(m);
      child.erase(child.begin() + k);
      --k;
      moved = true;
    }
  }
  return moved;
}

// A track that holds none of the frames in which its limb moved (a foot marker lost through the
// leg's own exercise) keeps its distances to every bone of the limb and to the pelvis alike, and
// the clustering may put it on any of them; on a bone of four or more its bone's frame tells
// (TracksOffTheirFrame: the pelvis's frame swings it by centimetres). Among the other bones that
// it is rigid with (every marker within `rigid_std`), the distances hold no evidence, but marker
// sets put the markers of one bone near each other (a foot's within a foot's length, a metre from
// the pelvis's): it goes to the bone with the marker nearest to it (mean distance), when that is
// nearer than every marker of its own bone.
void MoveTracksOffTheirFrameToNearest(const LabelledSequence& seq, const DistanceVariation& v,
                                      const MarkerClusteringOptions& options, double rigid_std,
                                      std::vector<std::vector<int>>* clustered) {
  for (int t : TracksOffTheirFrame(seq, options, *clustered, nullptr)) {
    auto nearest_of = [&](const std::vector<int>& bone, bool all_rigid) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int m : bone) {
        if (m == t) continue;
        if (all_rigid && !(v.stddev(t, m) <= rigid_std))
          return std::numeric_limits<double>::infinity();
        nearest = std::min(nearest, v.mean(t, m));
      }
      return nearest;
    };
    int from = -1, best = -1;
    for (size_t b = 0; b < clustered->size(); ++b)
      if (std::count((*clustered)[b].begin(), (*clustered)[b].end(), t)) from = b;
    if (from < 0) continue;
    double nearest = nearest_of((*clustered)[from], false);
    for (size_t b = 0; b < clustered->size(); ++b) {
      if (static_cast<int>(b) == from || (*clustered)[b].empty()) continue;
      const double d = nearest_of((*clustered)[b], true);
      if (d < nearest) {
        nearest = d;
        best = b;
      }
    }
    if (best < 0) continue;
    auto& own = (*clustered)[from];
    own.erase(std::find(own.begin(), own.end(), t));
    (*clustered)[best].push_back(t);
  }
}

// A track seen in a handful of frames (a ghost the labelling kept, a marker seen once) has no
// distance variation with any other and fits any joint (8 frames of RBAC-1 in 01_01 fitted a
// forearm's at 0.6 mm): it is no evidence of a bone. The bones made only of such tracks are
// removed from `bones` and their tracks listed in `rare`.
void SetAsideRareTracks(const LabelledSequence& seq, int min_frames,
                        std::vector<std::vector<int>>* bones, std::vector<int>* rare) {
  auto frames_seen = [&](int m) {
    int n = 0;
    for (int f = 0; f < seq.frame_count; ++f) n += seq.present(m, f);
    return n;
  };
  std::vector<std::vector<int>> kept;
  for (auto& bone : *bones) {
    bool all_rare = true;
    for (int m : bone) all_rare = all_rare && frames_seen(m) < min_frames;
    if (all_rare)
      rare->insert(rare->end(), bone.begin(), bone.end());
    else
      kept.push_back(std::move(bone));
  }
  *bones = std::move(kept);
}
Status CheckDuration(int frames, double rate_hz, const std::string& source,
                     const SkeletonCalibrationOptions& options) {
  const double rate = rate_hz > 0 ? rate_hz : 120.0;
  if (frames >= options.min_duration_s * rate) return Status::Ok();
  return FailedPrecondition(source + ": " + std::to_string(frames) + " frames (" +
                            std::to_string(frames / rate) +
                            " s) are too few: a calibration needs at least " +
                            std::to_string(options.min_duration_s) + " s of motion");
}

bool SeenTogether(const LabelledSequence& seq, int a, int b) {
  for (int f = 0; f < seq.frame_count; ++f)
    if (seq.present(a, f) && seq.present(b, f)) return true;
  return false;
}

// A marker the labelling did not follow through an occlusion comes out as two tracks that are
// never seen together yet sit at one place on their bone. Merges such tracks (the later into the
// earlier), removes the emptied ones and renumbers `clusters`. Returns the merges made.
// Two tracks that make a cluster on their own and never share a frame have no bone frame to
// compare places in; they are one marker lost for a moment when one starts shortly after the
// other ended, near where it ended: within `radius_m` plus what a limb moves meanwhile.
bool ContinuesAfterGap(const LabelledSequence& seq, int a, int b, double radius_m) {
  // A short occlusion, and the speed of a kicking foot or a punching hand (m/s).
  constexpr double kMaxGapS = 0.5, kMaxSpeed = 10.0;
  auto span = [&](int m, int* first, int* last) {
    *first = *last = -1;
    for (int f = 0; f < seq.frame_count; ++f)
      if (seq.present(m, f)) {
        if (*first < 0) *first = f;
        *last = f;
      }
  };
  int fa, la, fb, lb;
  span(a, &fa, &la);
  span(b, &fb, &lb);
  if (fa < 0 || fb < 0) return false;
  if (fb < fa) {
    std::swap(a, b);
    std::swap(fa, fb);
    std::swap(la, lb);
  }
  const double gap_s = (fb - la) / (seq.rate_hz > 0 ? seq.rate_hz : 120.0);
  if (fb <= la || gap_s > kMaxGapS) return false;
  return (seq.positions[b][fb] - seq.positions[a][la]).norm() <= radius_m + kMaxSpeed * gap_s;
}

int MergeSplitTracks(double radius_m, LabelledSequence* seq,
                     std::vector<std::vector<int>>* clusters) {
  std::vector<char> gone(seq->marker_count(), 0);
  int merges = 0;
  auto merge = [&](int into_marker, int from_marker) {
    auto& into = seq->positions[into_marker];
    const auto& from = seq->positions[from_marker];
    for (int f = 0; f < seq->frame_count; ++f)
      if (IsPresent(from[f])) into[f] = from[f];
    gone[from_marker] = 1;
    ++merges;
  };
  for (std::vector<int>& bone : *clusters) {
    if (bone.size() == 2 && !SeenTogether(*seq, bone[0], bone[1]) &&
        ContinuesAfterGap(*seq, bone[0], bone[1], radius_m)) {
      merge(bone[0], bone[1]);
      continue;
    }
    if (bone.size() == 1 && !gone[bone[0]]) {
      // A track alone in its cluster: the one other track that it continues (or that continues
      // it) across a short gap, never seen with it, is the rest of its marker.
      int other = -1, candidates = 0;
      for (int t = 0; t < seq->marker_count(); ++t)
        if (t != bone[0] && !gone[t] && !SeenTogether(*seq, bone[0], t) &&
            ContinuesAfterGap(*seq, bone[0], t, radius_m)) {
          other = t;
          ++candidates;
        }
      if (candidates == 1) merge(other, bone[0]);
      continue;
    }
    if (bone.size() < 4) continue;  // three others must give the bone a frame
    const BoneMotion motion = EstimateBoneMotion(*seq, bone);
    if (!motion.rigid) continue;
    for (size_t i = 0; i < bone.size(); ++i) {
      if (gone[bone[i]]) continue;
      for (size_t j = i + 1; j < bone.size(); ++j) {
        if (gone[bone[j]] || (motion.shape[i] - motion.shape[j]).norm() > radius_m ||
            SeenTogether(*seq, bone[i], bone[j]))
          continue;
        merge(bone[i], bone[j]);
      }
    }
  }
  if (merges > 0) RemoveTracks(gone, seq, clusters);
  return merges;
}

// A marker that the clustering left as a bone of its own and the structure hung somewhere as a
// leaf (a shoulder marker sliding on the trunk) can keep a humanoid from matching the template:
// no template bone takes a second child there. When the template matches without such leaves,
// their markers go to the bone each is most rigid with (the smallest worst distance std to that
// bone's markers) and their joints are dropped. All one-marker leaves are left out first; those
// that make the template's match better are then put back, the cheapest joint first, so that a
// real one-marker hand stays a hand.
template <typename Build, typename Kept>
void FoldStrayLeafMarkers(const Eigen::MatrixXd& stddev, const Build& build,
                          std::vector<char>* keep, std::vector<std::vector<int>>* clustered,
                          std::vector<JointEstimate>* solved, Kept* kept, TemplateMatch* naming,
                          std::vector<std::string>* warnings) {
  const int bones = static_cast<int>(clustered->size());
  std::vector<std::pair<double, int>> leaves;  // (joint cost, bone)
  for (int b = 0; b < bones; ++b) {
    if (!(*keep)[b] || (*clustered)[b].size() != 1) continue;
    int joint = -1, uses = 0;
    for (size_t j = 0; j < solved->size(); ++j)
      if ((*solved)[j].bone_a == b || (*solved)[j].bone_b == b) {
        joint = static_cast<int>(j);
        ++uses;
      }
    if (uses == 1) leaves.push_back({(*solved)[joint].cost_m, b});
  }
  if (leaves.empty()) return;
  std::sort(leaves.begin(), leaves.end());
  auto match_without = [&](const std::vector<char>& out, std::vector<char>* trial_keep,
                           std::vector<JointEstimate>* trial_joints) {
    *trial_keep = *keep;
    trial_joints->clear();
    for (int b = 0; b < bones; ++b)
      if (out[b]) (*trial_keep)[b] = 0;
    for (const auto& j : *solved)
      if (!out[j.bone_a] && !out[j.bone_b]) trial_joints->push_back(j);
    const auto trial = build(*trial_keep, *trial_joints);
    const TemplateMatch m =
        MatchHumanoidTemplate(static_cast<int>(trial.markers_of_bone.size()), trial.geometry);
    return m.matched ? m.score : -std::numeric_limits<double>::infinity();
  };
  std::vector<char> out(bones, 0);
  for (const auto& [cost, b] : leaves) out[b] = 1;
  std::vector<char> trial_keep;
  std::vector<JointEstimate> trial_joints;
  double score = match_without(out, &trial_keep, &trial_joints);
  if (!std::isfinite(score)) return;
  // A leaf is put back when the match is better with it: a leaf that fits adds its bone, one
  // that fits nowhere makes the match rename others (a head marker's leaf sends the head to an
  // arm) and costs more than it adds.
  for (const auto& [cost, b] : leaves) {
    out[b] = 0;
    const double with = match_without(out, &trial_keep, &trial_joints);
    if (with > score) score = with;
    else out[b] = 1;
  }
  match_without(out, &trial_keep, &trial_joints);  // the bones and joints of the final `out`
  std::vector<std::pair<int, double>> target_of(bones, {-1, 0.0});  // (bone, worst std)
  for (int b = 0; b < bones; ++b) {
    if (!out[b]) continue;
    const int marker = (*clustered)[b][0];
    double best = std::numeric_limits<double>::infinity();
    for (int t = 0; t < bones; ++t) {
      if (t == b || !trial_keep[t] || (*clustered)[t].empty()) continue;
      double worst = 0;
      for (int m : (*clustered)[t])
        if (std::isfinite(stddev(marker, m))) worst = std::max(worst, stddev(marker, m));
      if (worst < best) {
        best = worst;
        target_of[b] = {t, worst};
      }
    }
    if (target_of[b].first < 0) return;
  }
  for (int b = 0; b < bones; ++b) {
    if (!out[b]) continue;
    const int marker = (*clustered)[b][0];
    (*clustered)[target_of[b].first].push_back(marker);
    (*clustered)[b].clear();
    warnings->push_back("marker " + std::to_string(marker) +
                        " was a bone of its own that no template bone takes; it goes to the bone "
                        "it is most rigid with (distance std up to " +
                        std::to_string(target_of[b].second * 1000) + " mm)");
  }
  *keep = std::move(trial_keep);
  *solved = std::move(trial_joints);
  *kept = build(*keep, *solved);
  *naming = MatchHumanoidTemplate(static_cast<int>(kept->markers_of_bone.size()), kept->geometry);
}

// Names the joints the one-axis rule measured after the skeleton's bones (by a marker of each
// side, `markers` in the order of `one_axis->joints`) and warns of each one it placed.
void NameOneAxisJoints(const SkeletonCalibration& out,
                       const std::vector<std::pair<int, int>>& markers,
                       OneAxisJointsSummary* one_axis, std::vector<std::string>* warnings) {
  auto name_of = [&](int marker) -> std::string {
    if (marker < 0 || marker >= static_cast<int>(out.bone_of_marker.size())) return {};
    const int bone = out.bone_of_marker[marker];
    return bone >= 0 ? out.skeleton.bone(bone).name : std::string();
  };
  for (size_t i = 0; i < one_axis->joints.size() && i < markers.size(); ++i) {
    OneAxisJoint& j = one_axis->joints[i];
    j.parent = name_of(markers[i].first);
    j.bone = name_of(markers[i].second);
    if (j.one_axis && !j.bone.empty() && !j.parent.empty() && j.bone != j.parent)
      warnings->push_back(OneAxisWarning(j, j.bone + " to " + j.parent));
  }
}


// A sequence without motion moves no joint: there is nothing to calibrate, and every step after
// would fit noise.
Status CheckMotion(const LabelledSequence& seq, const std::string& source,
                   const SkeletonCalibrationOptions& options) {
  const double motion = LargestMotion(seq);
  if (motion < options.min_motion_m)
    return FailedPrecondition(source + ": no motion (markers moved at most " +
                              std::to_string(motion * 1000) +
                              " mm): the calibration needs the joints moved through their range");
  return Status::Ok();
}

// The bones kept in the skeleton, renumbered 0..k-1, and their geometry at the rest frame: what
// the humanoid template is matched against.
struct KeptBones {
  std::vector<int> new_index;
  std::vector<std::vector<int>> markers_of_bone;
  std::vector<int> unused;
  TreeGeometry geometry;
  bool undetermined_joint = false;
};

// The bones of `clustered` marked in `kept_bones` with the `joints` between them, at the `rest`
// frame; the markers of the other bones are unused. Made again for every trial of the naming
// (FoldStrayLeafMarkers), so it depends on nothing but its arguments.
KeptBones KeepBones(const LabelledSequence& seq, int rest,
                    const std::vector<std::vector<int>>& clustered,
                    const std::vector<char>& kept_bones, const std::vector<JointEstimate>& joints) {
  const int bone_count = static_cast<int>(clustered.size());
  KeptBones out;
  out.new_index.assign(bone_count, -1);
  for (int b = 0; b < bone_count; ++b)
    if (kept_bones[b]) {
      out.new_index[b] = static_cast<int>(out.markers_of_bone.size());
      out.markers_of_bone.push_back(clustered[b]);
    } else {
      for (int m : clustered[b]) out.unused.push_back(m);
    }
  const int n = static_cast<int>(out.markers_of_bone.size());
  TreeGeometry& geometry = out.geometry;
  geometry.markers_at_rest.resize(n);
  std::vector<Eigen::Vector3d> all_rest;
  // A bone's markers near the rest frame: a track seen only long before or after it (a piece
  // of a marker the labelling lost) sits where the bone was then, and its place taken as the
  // rest pose's sent the foot's forward direction, and with it every side, astray (the
  // synthetic gym's seed 5, a foot hidden whole twice). Far tracks only for a bone with none.
  const int near = static_cast<int>(0.5 * (seq.rate_hz > 0 ? seq.rate_hz : 120.0));
  for (int b = 0; b < n; ++b)
    for (int within : {near, -1}) {
      for (int m : out.markers_of_bone[b]) {
        Eigen::Vector3d p;
        if (Nearest(seq.positions[m], rest, &p, within)) {
          geometry.markers_at_rest[b].push_back(p);
          all_rest.push_back(p);
        }
      }
      if (!geometry.markers_at_rest[b].empty()) break;
    }
  for (const auto& j : joints) {
    geometry.joints.push_back({out.new_index[j.bone_a], out.new_index[j.bone_b]});
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    if (!Nearest(j.world, rest, &p)) out.undetermined_joint = true;
    geometry.joint_at_rest.push_back(p);
  }
  double size = 0;
  for (size_t a = 0; a < all_rest.size(); ++a)
    for (size_t b = a + 1; b < all_rest.size(); ++b)
      size = std::max(size, (all_rest[a] - all_rest[b]).norm());
  geometry.size_m = size > 0.3 ? size : 1.7;
  return out;
}

// The tree of the `k` kept bones hung from the root the naming chose: the parameters are
// measured parent to child.
BoneTree RootTree(const TemplateMatch& naming, const TreeGeometry& geometry, int k) {
  BoneTree bt;
  bt.parent.assign(k, -1);
  bt.joint_of.assign(k, -1);
  bt.names = naming.names;
  std::vector<char> seen(k, 0);
  bt.order.push_back(naming.root);
  seen[naming.root] = 1;
  for (size_t q = 0; q < bt.order.size(); ++q) {
    const int u = bt.order[q];
    // Children in name order so that the file is stable.
    std::vector<std::pair<std::string, std::pair<int, int>>> kids;
    for (size_t j = 0; j < geometry.joints.size(); ++j) {
      const auto [a, b] = geometry.joints[j];
      const int v = a == u ? b : (b == u ? a : -1);
      if (v >= 0 && !seen[v]) kids.push_back({bt.names[v], {v, static_cast<int>(j)}});
    }
    std::sort(kids.begin(), kids.end());
    for (const auto& [name, vj] : kids) {
      seen[vj.first] = 1;
      bt.parent[vj.first] = u;
      bt.joint_of[vj.first] = vj.second;
      bt.order.push_back(vj.first);
    }
  }
  return bt;
}

// The calibration of labelled trajectories, step by step (CalibrateTrajectories runs them in
// order): what one step finds and a later one uses. `seq` is `out.labelled`, which the steps
// mend as they go (tracks merged, samples left out); a step that refuses returns its Status and
// leaves `sum` as it was then, for the report.
struct TrajectoryCalibration {
  TrajectoryCalibration(const SkeletonCalibrationOptions& options, const std::string& source,
                        SkeletonCalibration* out)
      : options(options), source(source), out(*out), sum(out->summary), seq(out->labelled) {}

  // Step 2: the markers that keep their distances to each other are one bone. A bone hidden
  // whole comes back as new tracks that the clustering would take for another bone: its pieces
  // are joined first.
  Status ClusterIntoBones();
  // The clusters as the evidence has them: a bone that soft tissue split is one, a track never
  // seen with its cluster is apart, and the pieces of one marker are one track (the merged
  // tracks are clustered afresh).
  Status MendClusters();
  // A track seen in a handful of frames fits any joint: no evidence of a bone, set aside.
  void LeaveOutRareTracks();
  // A bone of one marker has no frame to carry a joint: it takes a marker rigid with it.
  void GiveLoneMarkersAFrame();
  // Step 3, the structure: the lowest-cost tree of the bones, grown again while the rounds
  // change the bones (still joints merged, markers on a joint's axis moved to the parent).
  void GrowTree();
  // A bone the tree left out is often one bad track rather than a body part missing: it is
  // cleaned of another marker's samples, or split, and the tree grown again.
  void AttachBonesLeftOut();
  // A track whose bone is a guess is named in the warnings.
  void WarnTracksOffTheirFrame();
  // The joints of the tree over all frames, re-solved in local frames where a bone is not quite
  // rigid (one-axis joints placed there too).
  void SolveJoints();
  // A tree that leaves body parts out is no skeleton of the actor: refused, every bone left out
  // named.
  Status CheckTreeFits();
  // Step 5 comes before step 4 (the tree's root decides the bone frames): the bones of the tree
  // at the rest frame, then their names (the humanoid template's or generic) and the root.
  KeptBones KeepTreeBones();
  void NameBones(KeptBones* kept);
  // Step 4: marker offsets, bone lengths, joint types and ranges.
  Status BuildParameters(const KeptBones& kept, const BoneTree& bt);
  // The joints of the output and the score CalibrateBest chooses among sequences by (joint cost
  // and bone-length inconsistency).
  void ScoreSkeleton(const KeptBones& kept, const BoneTree& bt);
  // The report: the warnings of every step in one list.
  void CollectWarnings();

  const SkeletonCalibrationOptions& options;
  const std::string& source;
  SkeletonCalibration& out;
  SkeletonCalibrationSummary& sum;
  const LabelledSequence& seq;
  DistanceVariation variation;
  // The distance std of a rigid pair before clustering (the piece merges' noise level), and the
  // clustering's own.
  double pair_rigid_std = 0;
  double rigid_std = 0;
  // Tracks merged by their partner before clustering (counted with the split tracks).
  int by_partner = 0;
  // The markers of each bone; indices into `grown` are indices into it.
  std::vector<std::vector<int>> clustered;
  double max_cost = 0;
  GrownStructure grown;
  // The bones in the tree, and its joints solved over all frames.
  std::vector<char> keep;
  std::vector<JointEstimate> solved;
  // A marker of each bone of every joint measured for a one-axis motion, to name it at the end.
  std::vector<std::pair<int, int>> one_axis_markers;
  int rest = -1;
};

Status TrajectoryCalibration::ClusterIntoBones() {
  variation = ComputeDistanceVariation(seq, options.clustering.min_overlap_frames);
  // A bone hidden whole comes back as new tracks for all its markers: join them by its shape.
  pair_rigid_std = std::max(options.clustering.noise_floor_m,
                            options.clustering.noise_ratio * PairNoiseLevel(variation.stddev, 0));
  sum.merged_shape_pieces = MergePiecesByShape(variation, pair_rigid_std,
                                               {options.split_track_radius_m}, &out.labelled);
  if (sum.merged_shape_pieces > 0)
    variation = ComputeDistanceVariation(seq, options.clustering.min_overlap_frames);
  // A bone of two markers that lost one: its pieces keep one distance to the other.
  by_partner = MergePiecesByPartner(variation, pair_rigid_std, {options.split_track_radius_m},
                                    &out.labelled);
  if (by_partner > 0)
    variation = ComputeDistanceVariation(seq, options.clustering.min_overlap_frames);
  // A bone hidden whole whose shape is symmetric: its pieces by the map that turns it least.
  const int by_turn = MergePiecesByTurn(variation, pair_rigid_std,
                                        {options.split_track_radius_m}, &out.labelled);
  if (by_turn > 0) {
    sum.merged_shape_pieces += by_turn;
    variation = ComputeDistanceVariation(seq, options.clustering.min_overlap_frames);
  }
  Result<MarkerClusters> clusters = ClusterMarkers(variation, options.clustering, &sum.clustering);
  if (!clusters.ok()) return clusters.status().WithContext(source);
  const int nb = clusters->bone_count();
  if (nb < 2)
    return FailedPrecondition(source + ": all markers move as one rigid body; no joint "
                                       "can be calibrated");
  clustered = clusters->markers_of_bone;
  return Status::Ok();
}

Status TrajectoryCalibration::MendClusters() {
  MergeSoftTissueSplits(seq, options.clustering, &clustered, &sum.clustering);
  // Tracks never seen with the rest of their cluster are on it by no evidence: apart, unless
  // one continues another where it ended (pieces of one marker, which MergeSplitTracks joins).
  auto continues = [&](int a, int b) {
    return !SeenTogether(seq, a, b) && ContinuesAfterGap(seq, a, b, options.split_track_radius_m);
  };
  SplitClustersWithoutEvidence(variation.stddev, continues, &clustered);
  sum.merged_split_tracks =
      MergeSplitTracks(options.split_track_radius_m, &out.labelled, &clustered);
  sum.merged_split_tracks +=
      MergeTrackPiecesAcrossBones({options.split_track_radius_m}, &out.labelled, &clustered);
  if (sum.merged_split_tracks > 0) {
    // The pieces of a marker split the noise level and the clusters as two markers: cluster the
    // merged tracks afresh.
    variation = ComputeDistanceVariation(seq, options.clustering.min_overlap_frames);
    // A two-marker bone whose markers were both lost, at different times: the partner merge
    // finds the pieces of one once the other's pieces are one track.
    const int again_by_partner = MergePiecesByPartner(
        variation, pair_rigid_std, {options.split_track_radius_m}, &out.labelled);
    if (again_by_partner > 0) {
      sum.merged_split_tracks += again_by_partner;
      variation = ComputeDistanceVariation(seq, options.clustering.min_overlap_frames);
    }
    MarkerClusteringSummary again;
    Result<MarkerClusters> merged = ClusterMarkers(variation, options.clustering, &again);
    // The partner merge renumbered the tracks: the clusters of before no longer name them.
    if (again_by_partner > 0 && (!merged.ok() || merged->bone_count() < 2))
      return FailedPrecondition(source + ": the tracks merged by their partner cluster "
                                         "into fewer than two bones");
    if (merged.ok() && merged->bone_count() >= 2) {
      sum.clustering = std::move(again);
      clustered = merged->markers_of_bone;
      MergeSoftTissueSplits(seq, options.clustering, &clustered, &sum.clustering);
    }
  }
  // Counted with the split tracks (one marker seen in turns), though merged before clustering.
  sum.merged_split_tracks += by_partner;
  return Status::Ok();
}

void TrajectoryCalibration::LeaveOutRareTracks() {
  SetAsideRareTracks(seq, options.clustering.min_overlap_frames, &clustered, &sum.rare_tracks);
  if (!sum.rare_tracks.empty())
    sum.warnings.push_back(std::to_string(sum.rare_tracks.size()) +
                           " tracks are seen in too few frames (fewer than " +
                           std::to_string(options.clustering.min_overlap_frames) +
                           ") to tell which bone they move with; they are left out");
}

void TrajectoryCalibration::GiveLoneMarkersAFrame() {
  rigid_std = std::max(options.clustering.noise_floor_m,
                       options.clustering.noise_ratio * sum.clustering.noise_std_m);
  // A track off its bone's frame, rigid with other bones too, goes to the nearest of them before
  // a lone marker takes it for a frame (the studio's seed-2 RMT5 from the pelvis to the thigh).
  MoveTracksOffTheirFrameToNearest(seq, variation, options.clustering, rigid_std, &clustered);
  // A partner whose distance varies no more than the markers of one bone move on it (the
  // recording's one-bone residual) is rigid enough to give a single marker a frame.
  AbsorbIntoSingletons(variation.stddev, std::max(rigid_std, sum.clustering.one_bone_fit_m),
                       &clustered);
}

void TrajectoryCalibration::GrowTree() {
  max_cost = std::max(options.max_joint_cost_m,
                      options.max_joint_cost_per_bone_fit * sum.clustering.one_bone_fit_m);
  // The last structure grown is the one of the final bones: a round that changes them grows
  // again (indices into `grown` are indices into `clustered`).
  constexpr int kRounds = 3;
  for (int round = 0;; ++round) {
    std::vector<BoneMotion> bones;
    for (const auto& markers : clustered) bones.push_back(EstimateBoneMotion(seq, markers));
    grown = GrowStructure(seq, bones, options.joints, max_cost);
    if (round == kRounds) break;
    // A marker on a joint's axis (the lateral knee marker) keeps its distances to both bones;
    // it goes to the parent, the convention of marker sets (and anatomy: the epicondyle).
    if (MergeStillJoints(seq, grown, options.min_joint_rotation_rad,
                         options.still_joint_union_ratio, options.clustering.union_fit_frames,
                         &clustered))
      continue;
    if (!MoveJointMarkersToParents(seq, variation.stddev, rigid_std, grown, &clustered)) break;
  }
}

void TrajectoryCalibration::AttachBonesLeftOut() {
  // The bones left out are cleaned of samples far from their cheapest joint with the tree, and
  // the structure is grown again; the bones beyond one that joins then (a forearm whose upper arm
  // was out) are cleaned against it in the next pass.
  for (size_t pass = 0, passes = grown.unattached.size(); pass < passes; ++pass) {
    LabelledSequence cleaned = seq;
    int dropped = 0;
    for (int b : grown.unattached)
      dropped += DropSamplesOffTheirJoint(seq, clustered, grown, b, options.joints, max_cost,
                                          options.split_track_radius_m, &cleaned);
    if (dropped == 0) break;
    std::vector<BoneMotion> bones;
    for (const auto& markers : clustered) bones.push_back(EstimateBoneMotion(cleaned, markers));
    GrownStructure g = GrowStructure(cleaned, bones, options.joints, max_cost);
    if (g.unattached.size() >= grown.unattached.size()) break;
    sum.samples_off_their_joint += dropped;
    out.labelled = std::move(cleaned);
    grown = std::move(g);
  }
  if (sum.samples_off_their_joint > 0)
    sum.warnings.push_back(std::to_string(sum.samples_off_their_joint) +
                           " samples of the tracks of bones that joined the skeleton nowhere are "
                           "left out: they lie far from the bone's joint (a track that held "
                           "another marker's samples)");
  SplitUnattachedBones(seq, variation.stddev, options.joints, max_cost, &clustered, &grown);
}

void TrajectoryCalibration::WarnTracksOffTheirFrame() {
  // The distances cannot tell a track far down a limb whose joints barely turned from the bone at
  // its root (a foot marker on the pelvis); the bone's frame can. One still off its frame here
  // (MoveTracksOffTheirFrameToNearest found no nearer bone it is rigid with) is left where the
  // clustering put it (taking it out, or into the frame it follows, made the studio's gym worse:
  // that frame was a foot fused with its shank), but named, with the bone below whose frame it
  // follows.
  std::vector<std::pair<int, int>> edges;
  for (const auto& j : grown.joints) edges.push_back({j.bone_a, j.bone_b});
  for (const OffFrameTrack& p : JudgeTracksOffTheirFrame(
           seq, options.clustering, BonesBelow(static_cast<int>(clustered.size()), edges),
           clustered)) {
    char ratio[96];
    std::snprintf(ratio, sizeof ratio, "%.1f times their residual there", p.ratio_here);
    if (p.follows_bone >= 0)  // named by a track of that bone: the bones are renumbered below
      std::snprintf(ratio + std::strlen(ratio), sizeof ratio - std::strlen(ratio),
                    "; in the frame of track %d's bone below it %.1f",
                    clustered[p.follows_bone].front(), p.candidates[0].ratio());
    sum.warnings.push_back("track " + std::to_string(p.track) +
                           " keeps its distances to the markers of its bone but does not follow "
                           "its frame (" + ratio + "): its bone is a guess");
  }
}

void TrajectoryCalibration::SolveJoints() {
  const int bone_count = static_cast<int>(clustered.size());
  keep.assign(bone_count, 0);
  if (grown.root >= 0) keep[grown.root] = 1;
  for (const auto& j : grown.joints) keep[j.bone_b] = 1;
  solved = grown.joints;
  SolveJointsInLocalFrames(seq, variation.stddev, clustered, options.joints, options.local_frames,
                           &solved, &sum.local_frames);
  // A marker of each bone of every joint measured for a one-axis motion, to name it at the end:
  // the clusters are renumbered below.
  for (const OneAxisJoint& j : sum.local_frames.one_axis.joints)
    one_axis_markers.push_back({clustered[j.bone_a].empty() ? -1 : clustered[j.bone_a][0],
                                clustered[j.bone_b].empty() ? -1 : clustered[j.bone_b][0]});
  sum.sample_costs = grown.sample_costs;
}

Status TrajectoryCalibration::CheckTreeFits() {
  const int bone_count = static_cast<int>(clustered.size());
  // Every bone left out, for the refusal: the last one alone may be the leaf of another.
  std::string nowhere;
  for (int b : grown.unattached) {
    std::string markers;
    for (int m : clustered[b]) markers += " " + std::to_string(m);
    double cheapest = std::numeric_limits<double>::infinity();
    for (int a = 0; a < bone_count; ++a)
      if (keep[a]) cheapest = std::min(cheapest, grown.cost[a][b]);
    // An infinite cost is no solver failure: no joint with a bone of the tree is possible (its
    // centre would lie more than an arm's length from the markers, or the bones share too few
    // frames), typically because the bone that would carry it stayed out itself.
    const std::string why =
        std::isfinite(cheapest)
            ? "its cheapest joint costs " + std::to_string(cheapest * 1000) + " mm, more than " +
                  std::to_string(max_cost * 1000) + " mm"
            : "no bone of the tree can carry it (every joint centre fitted lies out of reach of "
              "its markers, or they share too few frames)";
    sum.warnings.push_back("a bone of " + std::to_string(clustered[b].size()) +
                           " markers (labelled" + markers + ") joins the skeleton nowhere: " + why);
    nowhere += (nowhere.empty() ? "" : "; ") + sum.warnings.back();
  }
  if (solved.empty())
    return FailedPrecondition(source + ": no two bones share a joint (joint costs above " +
                              std::to_string(max_cost * 1000) + " mm)");
  // A lone marker that joins nowhere is one bad track (labelling joined another marker's
  // samples onto it), not a tree that does not fit: it is left out, warned about and listed as
  // unused, as long as few are. A bone of several markers left out is a body part missing.
  int lone_out = 0;
  for (int b : grown.unattached) lone_out += clustered[b].size() == 1;
  const bool tree_fits = lone_out == static_cast<int>(grown.unattached.size()) &&
                         lone_out * 10 <= seq.marker_count();
  if (!tree_fits && !options.allow_unattached_bones)
    return FailedPrecondition(source + ": the skeleton's tree does not fit: " +
                              std::to_string(grown.unattached.size()) + " of " +
                              std::to_string(bone_count) + " bones join it nowhere (" + nowhere +
                              "); a trial too short or too still to move those bones' "
                              "joints gives this: calibrate on one that moves every joint");
  return Status::Ok();
}

KeptBones TrajectoryCalibration::KeepTreeBones() {
  rest = ChooseRestFrame(seq);
  return KeepBones(seq, rest, clustered, keep, solved);
}

void TrajectoryCalibration::NameBones(KeptBones* kept) {
  if (options.use_template) {
    sum.naming = MatchHumanoidTemplate(static_cast<int>(kept->markers_of_bone.size()),
                                       kept->geometry);
    auto build = [&](const std::vector<char>& kept_bones,
                     const std::vector<JointEstimate>& joints) {
      return KeepBones(seq, rest, clustered, kept_bones, joints);
    };
    if (!sum.naming.matched)
      FoldStrayLeafMarkers(variation.stddev, build, &keep, &clustered, &solved, kept,
                           &sum.naming, &sum.warnings);
  }
  sum.unused_markers.insert(sum.unused_markers.end(), kept->unused.begin(), kept->unused.end());
  sum.unused_markers.insert(sum.unused_markers.end(), sum.rare_tracks.begin(),
                            sum.rare_tracks.end());
  if (kept->undetermined_joint) sum.warnings.push_back("a joint is never determined");
  const int k = static_cast<int>(kept->markers_of_bone.size());
  if (!options.use_template) {
    sum.naming = TemplateMatch{};
    for (int b = 0; b < k; ++b) sum.naming.names.push_back("bone_" + std::to_string(b));
    sum.naming.root = CentralBone(k, kept->geometry);
  }
}

Status TrajectoryCalibration::BuildParameters(const KeptBones& kept, const BoneTree& bt) {
  std::vector<std::vector<Eigen::Vector3d>> joint_world;
  for (const auto& j : solved) joint_world.push_back(j.world);
  SkeletonParametersOptions parameters = options.parameters;
  Result<model::Skeleton> skeleton =
      BuildSkeleton(seq, kept.markers_of_bone, bt, joint_world, parameters, &sum.parameters,
                    &out.model_marker_of);
  if (!skeleton.ok()) return skeleton.status().WithContext(source);
  out.skeleton = std::move(skeleton.value());
  return Status::Ok();
}

void TrajectoryCalibration::ScoreSkeleton(const KeptBones& kept, const BoneTree& bt) {
  const std::vector<std::vector<int>>& markers_of_bone = kept.markers_of_bone;
  const int k = static_cast<int>(markers_of_bone.size());
  out.bone_of_marker.assign(seq.marker_count(), -1);
  for (int b = 0; b < k; ++b)
    for (int m : markers_of_bone[b]) out.bone_of_marker[m] = out.skeleton.FindBone(bt.names[b]);
  double cost = 0, inconsistency = 0;
  int lengths = 0;
  for (int b : bt.order) {
    if (bt.parent[b] < 0) continue;
    const JointEstimate& j = solved[bt.joint_of[b]];
    out.joints.push_back({bt.names[b], bt.names[bt.parent[b]], j.world, j.cost_m});
    cost += j.cost_m;
    const int p = bt.parent[b];
    if (bt.parent[p] >= 0) {
      inconsistency += LengthStd(j.world, solved[bt.joint_of[p]].world);
      ++lengths;
    }
  }
  MeasureMarkerSpread(out.labelled, out.model_marker_of, out.joints, {}, &out.skeleton);
  sum.joint_cost_m = out.joints.empty() ? 0 : cost / out.joints.size();
  sum.length_inconsistency_m = lengths ? inconsistency / lengths : 0;
  sum.score = 1000 * (sum.joint_cost_m + sum.length_inconsistency_m) +
              5.0 * sum.unused_markers.size();
}

void TrajectoryCalibration::CollectWarnings() {
  // Collect the warnings of every step.
  for (const auto* w : {&sum.clustering.warnings, &sum.parameters.warnings})
    sum.warnings.insert(sum.warnings.end(), w->begin(), w->end());
  NameOneAxisJoints(out, one_axis_markers, &sum.local_frames.one_axis, &sum.warnings);
  if (!sum.unused_markers.empty())
    sum.warnings.push_back(std::to_string(sum.unused_markers.size()) +
                           " markers are on no bone of the skeleton");
  if (!sum.naming.matched && options.use_template)
    sum.warnings.push_back("bones not named after the humanoid template: " +
                           (sum.naming.notes.empty() ? std::string() : sum.naming.notes.back()));
  for (size_t b = 0; b < sum.naming.covers.size(); ++b) {
    if (sum.naming.covers[b].empty()) continue;
    std::string chain;
    for (const auto& name : sum.naming.covers[b]) chain += ", " + name;
    sum.warnings.push_back("a coarser humanoid: " + sum.naming.names[b] + " also stands for" +
                           chain.substr(1) +
                           " (the motion did not bend the trunk enough to tell them apart)");
  }
}

}  // namespace

Result<SkeletonCalibration> CalibrateSkeleton(const PointCloudSequence& clouds,
                                              const SkeletonCalibrationOptions& options,
                                              CalibrationProgress progress, void* context,
                                              SkeletonCalibrationSummary* refused) {
  const auto started = std::chrono::steady_clock::now();
  if (refused) {
    *refused = SkeletonCalibrationSummary{};
    refused->source = clouds.source;
  }
  if (Status s = CheckDuration(clouds.frame_count(), clouds.rate_hz, clouds.source, options);
      !s.ok())
    return s;

  // Step 1: labelling.
  Report(progress, context, "labelling markers", 0.0);
  MarkerLabellingSummary labelling;
  Result<LabelledSequence> labelled = LabelMarkers(clouds, options.labelling, &labelling);
  if (!labelled.ok()) {
    if (refused) refused->labelling = std::move(labelling);
    return labelled.status();
  }
  Result<SkeletonCalibration> out = CalibrateTrajectories(
      std::move(labelled.value()), clouds.source, options, progress, context, refused);
  if (!out.ok()) {
    if (refused) {
      refused->labelling = std::move(labelling);
      refused->warnings.insert(refused->warnings.begin(), refused->labelling.warnings.begin(),
                               refused->labelling.warnings.end());
    }
    return out.status();
  }
  if (refused) *refused = SkeletonCalibrationSummary{};
  out->summary.labelling = std::move(labelling);
  auto& warnings = out->summary.warnings;
  warnings.insert(warnings.begin(), out->summary.labelling.warnings.begin(),
                  out->summary.labelling.warnings.end());
  out->summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return out;
}

Result<SkeletonCalibration> CalibrateTrajectories(LabelledSequence trajectories,
                                                  const std::string& source,
                                                  const SkeletonCalibrationOptions& options,
                                                  CalibrationProgress progress, void* context,
                                                  SkeletonCalibrationSummary* refused) {
  const auto started = std::chrono::steady_clock::now();
  SkeletonCalibration out;
  SkeletonCalibrationSummary& sum = out.summary;
  sum.source = source;
  // What was found up to a refusal goes to `refused`, for the report.
  auto refuse = [&](Status status) -> Status {
    if (refused) *refused = sum;
    return status;
  };
  if (Status s = CheckDuration(trajectories.frame_count, trajectories.rate_hz, source, options);
      !s.ok())
    return refuse(s);
  out.labelled = std::move(trajectories);
  if (Status s = CheckMotion(out.labelled, source, options); !s.ok()) return refuse(s);
  TrajectoryCalibration steps(options, source, &out);

  // Step 2: clustering.
  Report(progress, context, "clustering markers into bones", 0.25);
  if (Status s = steps.ClusterIntoBones(); !s.ok()) return refuse(s);

  // Step 3: structure and joints.
  Report(progress, context, "finding the skeleton structure", 0.35);
  if (Status s = steps.MendClusters(); !s.ok()) return refuse(s);
  steps.LeaveOutRareTracks();
  steps.GiveLoneMarkersAFrame();
  steps.GrowTree();
  steps.AttachBonesLeftOut();
  steps.WarnTracksOffTheirFrame();
  steps.SolveJoints();
  if (Status s = steps.CheckTreeFits(); !s.ok()) return refuse(s);
  Report(progress, context, "solved joint centres over all frames", 0.85);

  // Bones kept, renumbered 0..k-1, and their geometry at the rest frame (step 5 comes first:
  // the tree's root decides the bone frames).
  KeptBones kept = steps.KeepTreeBones();
  Report(progress, context, "naming bones", 0.87);
  steps.NameBones(&kept);
  // Root the tree.
  const BoneTree bt =
      RootTree(sum.naming, kept.geometry, static_cast<int>(kept.markers_of_bone.size()));

  // Step 4: parameters.
  Report(progress, context, "computing skeleton parameters", 0.9);
  if (Status s = steps.BuildParameters(kept, bt); !s.ok()) return refuse(s);
  steps.ScoreSkeleton(kept, bt);

  // The report.
  steps.CollectWarnings();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  Report(progress, context, "done", 1.0);
  return out;
}

MultiCalibration CalibrateBest(const std::vector<PointCloudSequence>& sequences,
                               const SkeletonCalibrationOptions& options, int choose,
                               CalibrationProgress progress, void* context) {
  MultiCalibration out;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < sequences.size(); ++i) {
    out.refused.emplace_back();
    out.results.push_back(
        CalibrateSkeleton(sequences[i], options, progress, context, &out.refused.back()));
    const auto& r = out.results.back();
    if (r.ok() && r->summary.score < best) {
      best = r->summary.score;
      out.chosen = static_cast<int>(i);
    }
  }
  if (choose >= 0 && choose < static_cast<int>(sequences.size()) && out.results[choose].ok())
    out.chosen = choose;
  return out;
}

}  // namespace mocap::calibrator
