#include "calibrator/marker_clustering.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "calibrator/bone_motion.h"

namespace mocap::calibrator {

DistanceVariation ComputeDistanceVariation(const LabelledSequence& sequence,
                                           int min_overlap_frames) {
  const int n = sequence.marker_count();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(n, n), sum2 = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXi count = Eigen::MatrixXi::Zero(n, n);
  std::vector<int> present;
  present.reserve(n);
  for (int f = 0; f < sequence.frame_count; ++f) {
    present.clear();
    for (int m = 0; m < n; ++m)
      if (sequence.present(m, f)) present.push_back(m);
    for (size_t x = 0; x < present.size(); ++x)
      for (size_t y = x + 1; y < present.size(); ++y) {
        const int a = present[x], b = present[y];
        const double d = (sequence.positions[a][f] - sequence.positions[b][f]).norm();
        sum(a, b) += d;
        sum2(a, b) += d * d;
        ++count(a, b);
      }
  }
  DistanceVariation v;
  v.mean = Eigen::MatrixXd::Zero(n, n);
  v.stddev = Eigen::MatrixXd::Zero(n, n);
  v.count = Eigen::MatrixXi::Zero(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const int c = count(a, b);
      v.count(a, b) = v.count(b, a) = c;
      if (c < std::max(2, min_overlap_frames)) {
        v.mean(a, b) = v.mean(b, a) = std::numeric_limits<double>::quiet_NaN();
        v.stddev(a, b) = v.stddev(b, a) = std::numeric_limits<double>::infinity();
        continue;
      }
      const double mean = sum(a, b) / c;
      v.mean(a, b) = v.mean(b, a) = mean;
      v.stddev(a, b) = v.stddev(b, a) = std::sqrt(std::max(0.0, sum2(a, b) / c - mean * mean));
    }
  return v;
}

namespace {

// Lloyd iterations from `centres` (k rows); returns the inertia and leaves the cluster of every
// row in `labels`. Ties between centres go to the first, in the order the seeding gave them.
double Lloyd(const Eigen::MatrixXd& points, Eigen::MatrixXd* centres, std::vector<int>* labels) {
  const int n = static_cast<int>(points.rows()), k = static_cast<int>(centres->rows());
  double cost = 0;
  for (int iteration = 0; iteration < 100; ++iteration) {
    bool changed = iteration == 0;
    cost = 0;
    for (int i = 0; i < n; ++i) {
      int arg = 0;
      double dmin = std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c) {
        const double d = (points.row(i) - centres->row(c)).squaredNorm();
        if (d < dmin) {
          dmin = d;
          arg = c;
        }
      }
      changed |= (*labels)[i] != arg;
      (*labels)[i] = arg;
      cost += dmin;
    }
    if (!changed) break;
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(k, points.cols());
    std::vector<int> sizes(k, 0);
    for (int i = 0; i < n; ++i) {
      sums.row((*labels)[i]) += points.row(i);
      ++sizes[(*labels)[i]];
    }
    for (int c = 0; c < k; ++c)
      if (sizes[c] > 0) centres->row(c) = sums.row(c) / sizes[c];
  }
  return cost;
}

}  // namespace

std::vector<int> KMeansPlusPlus(const Eigen::MatrixXd& points, int k, int restarts, uint64_t seed,
                                double* inertia) {
  const int n = static_cast<int>(points.rows());
  std::mt19937_64 rng(seed);
  std::vector<int> best_labels(n, 0), labels(n);
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> d2(n);
  Eigen::MatrixXd centres(k, points.cols());
  for (int run = 0; run < std::max(1, restarts); ++run) {
    // Seeding: each next centre drawn with probability proportional to D(x)^2.
    centres.row(0) = points.row(std::uniform_int_distribution<int>(0, n - 1)(rng));
    for (int i = 0; i < n; ++i) d2[i] = (points.row(i) - centres.row(0)).squaredNorm();
    for (int c = 1; c < k; ++c) {
      const double total = std::accumulate(d2.begin(), d2.end(), 0.0);
      int pick = 0;
      if (total > 0) {
        double u = std::uniform_real_distribution<double>(0, total)(rng);
        for (pick = 0; pick < n - 1 && u >= d2[pick]; ++pick) u -= d2[pick];
      } else {
        pick = std::uniform_int_distribution<int>(0, n - 1)(rng);
      }
      centres.row(c) = points.row(pick);
      for (int i = 0; i < n; ++i)
        d2[i] = std::min(d2[i], (points.row(i) - centres.row(c)).squaredNorm());
    }
    const double cost = Lloyd(points, &centres, &labels);
    if (cost < best) {
      best = cost;
      best_labels = labels;
    }
  }
  if (inertia) *inertia = best;
  return best_labels;
}

std::vector<int> CanonicalOrder(const Eigen::MatrixXd& s) {
  const int n = static_cast<int>(s.rows());
  std::vector<std::vector<double>> keys(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j)
      if (j != i) keys[i].push_back(s(i, j));
    std::sort(keys[i].begin(), keys[i].end());
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return keys[a] < keys[b]; });
  std::vector<int> rank(n);
  for (int r = 0; r < n; ++r) rank[order[r]] = r;
  return rank;
}

std::vector<int> KMeansPlusPlusInOrder(const Eigen::MatrixXd& points, const std::vector<int>& rank,
                                       int k, int restarts, uint64_t seed, double* inertia) {
  const int n = static_cast<int>(points.rows());
  std::vector<int> by_rank(n);
  for (int i = 0; i < n; ++i) by_rank[rank[i]] = i;
  // Rows and columns (one per marker) in canonical order: the D^2 sampling walks the rows in
  // that order and every sum runs in it, so the same seed draws the same markers.
  Eigen::MatrixXd ordered(n, points.cols());
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < points.cols(); ++c)
      ordered(r, c) = points(by_rank[r], points.cols() == n ? by_rank[c] : c);
  const std::vector<int> in_order = KMeansPlusPlus(ordered, k, restarts, seed, inertia);
  std::vector<int> labels(n);
  for (int r = 0; r < n; ++r) labels[by_rank[r]] = in_order[r];
  return labels;
}

namespace {

// Relabels clusters 0..k-1 in order of their smallest marker, dropping empty ones.
std::vector<std::vector<int>> Groups(const std::vector<int>& labels) {
  std::vector<std::vector<int>> groups;
  std::vector<int> map(labels.size() + 1, -1);
  for (size_t i = 0; i < labels.size(); ++i) {
    if (map[labels[i]] < 0) {
      map[labels[i]] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[map[labels[i]]].push_back(static_cast<int>(i));
  }
  return groups;
}

// Largest std between `m` and the other members of `group`. Pairs never seen together carry no
// evidence either way (two fragments of one marker never are) and are skipped.
double WorstStd(const Eigen::MatrixXd& s, const std::vector<int>& group, int m) {
  double w = 0;
  for (int j : group)
    if (j != m && std::isfinite(s(m, j))) w = std::max(w, s(m, j));
  return w;
}

}  // namespace

// Complete-linkage agglomeration on the distance std: starting from one marker per bone, merge
// the two clusters whose worst pair (largest std) is smallest. by_k[k] receives the clustering
// with k clusters. It minimises exactly what a bone must satisfy (no pair of its markers moves),
// where k-means on the embedding can fuse a marker that barely moves with the wrong neighbour.
void Agglomerate(const Eigen::MatrixXd& s, std::vector<std::vector<std::vector<int>>>* by_k) {
  const int n = static_cast<int>(s.rows());
  std::vector<std::vector<int>> groups(n);
  for (int i = 0; i < n; ++i) groups[i] = {i};
  // link(a, b): worst finite std between the clusters; +inf when no pair was seen together.
  Eigen::MatrixXd link = s;
  for (int i = 0; i < n; ++i) link(i, i) = std::numeric_limits<double>::infinity();
  std::vector<char> alive(n, 1);
  auto snapshot = [&](int k) {
    std::vector<std::vector<int>> g;
    for (int i = 0; i < n; ++i)
      if (alive[i]) g.push_back(groups[i]);
    for (auto& x : g) std::sort(x.begin(), x.end());
    std::sort(g.begin(), g.end());
    (*by_k)[k] = std::move(g);
  };
  snapshot(n);
  for (int k = n - 1; k >= 1; --k) {
    int ba = -1, bb = -1;
    double best = std::numeric_limits<double>::infinity();
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n && alive[a]; ++b)
        if (alive[b] && link(a, b) < best) {
          best = link(a, b);
          ba = a;
          bb = b;
        }
    if (ba < 0) {
      // The rest never shares a frame: merge the two smallest, they can only be one marker.
      for (int a = 0; a < n && ba < 0; ++a)
        if (alive[a]) ba = a;
      for (int b = ba + 1; b < n && bb < 0; ++b)
        if (alive[b]) bb = b;
    }
    groups[ba].insert(groups[ba].end(), groups[bb].begin(), groups[bb].end());
    alive[bb] = 0;
    for (int c = 0; c < n; ++c) {
      if (!alive[c] || c == ba) continue;
      const double x = link(ba, c), y = link(bb, c);
      const double merged = !std::isfinite(x) ? y : (!std::isfinite(y) ? x : std::max(x, y));
      link(ba, c) = link(c, ba) = merged;
    }
    snapshot(k);
  }
}

namespace {

double Rigidity(const Eigen::MatrixXd& s, const std::vector<std::vector<int>>& groups) {
  double w = 0;
  for (const auto& g : groups)
    for (int m : g) w = std::max(w, WorstStd(s, g, m));
  return w;
}

// Local search after k-means: move a marker to the cluster where its worst distance std is
// smallest, while that lowers it. k-means minimises a sum of squares; what the skeleton needs
// is that no bone holds a pair of markers that move relative to each other.
void Refine(const Eigen::MatrixXd& s, const std::vector<int>& rank,
            std::vector<std::vector<int>>* groups) {
  // Markers and groups visited in the canonical order: the moves do not hang on the row order.
  auto by_rank = [&](int a, int b) { return rank[a] < rank[b]; };
  for (auto& g : *groups) std::sort(g.begin(), g.end(), by_rank);
  std::sort(groups->begin(), groups->end(),
            [&](const auto& a, const auto& b) { return rank[a.front()] < rank[b.front()]; });
  for (int pass = 0; pass < 10; ++pass) {
    bool moved = false;
    for (size_t g = 0; g < groups->size(); ++g) {
      auto& from = (*groups)[g];
      for (size_t idx = 0; idx < from.size() && from.size() > 1; ++idx) {
        const int m = from[idx];
        const double here = WorstStd(s, from, m);
        size_t best = g;
        double best_w = here;
        for (size_t h = 0; h < groups->size(); ++h) {
          if (h == g) continue;
          const double w = WorstStd(s, (*groups)[h], m);
          if (w < best_w - 1e-6) {
            best_w = w;
            best = h;
          }
        }
        if (best == g) continue;
        from.erase(from.begin() + idx);
        (*groups)[best].push_back(m);
        moved = true;
        --idx;
      }
    }
    if (!moved) break;
  }
  for (auto& g : *groups) std::sort(g.begin(), g.end());
  std::sort(groups->begin(), groups->end());
}

}  // namespace

double PairNoiseLevel(const Eigen::MatrixXd& s, double fallback_m) {
  const int n = static_cast<int>(s.rows());
  std::vector<double> nearest;
  for (int i = 0; i < n; ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (int j = 0; j < n; ++j)
      if (j != i) best = std::min(best, s(i, j));
    if (std::isfinite(best)) nearest.push_back(best);
  }
  if (nearest.empty()) return fallback_m;
  std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
  return nearest[nearest.size() / 2];
}

Result<MarkerClusters> ClusterMarkers(const DistanceVariation& variation,
                                      const MarkerClusteringOptions& options,
                                      MarkerClusteringSummary* summary) {
  MarkerClusteringSummary local;
  MarkerClusteringSummary& sum = summary ? *summary : local;
  sum = MarkerClusteringSummary{};
  const int n = static_cast<int>(variation.stddev.rows());
  if (n == 0) return FailedPrecondition("no markers to cluster");
  const Eigen::MatrixXd& s = variation.stddev;

  // Embedding scale from the data: a few times the typical nearest-neighbour variation (the
  // noise and soft-tissue level of markers that share a bone).
  double scale = 0.01;
  const double noise = PairNoiseLevel(s, options.noise_floor_m);
  if (noise != options.noise_floor_m) scale = std::clamp(4 * noise, 0.003, 0.02);
  sum.noise_std_m = noise;
  sum.embedding_scale_m = scale;
  Eigen::MatrixXd embedding(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      embedding(i, j) = std::isfinite(s(i, j)) ? 1.0 - std::exp(-s(i, j) / scale) : 1.0;

  std::vector<std::vector<std::vector<int>>> by_k(n + 1), linkage(n + 1);
  Agglomerate(s, &linkage);
  // Without the order-free seeding the refinement still visits the markers in index order.
  std::vector<int> rank(n);
  std::iota(rank.begin(), rank.end(), 0);
  if (options.order_invariant) rank = CanonicalOrder(s);
  sum.rigidity_by_k.assign(n, 0);
  for (int k = 1; k <= n; ++k) {
    std::vector<int> labels =
        options.order_invariant
            ? KMeansPlusPlusInOrder(embedding, rank, k, options.restarts, options.seed + k, nullptr)
            : KMeansPlusPlus(embedding, k, options.restarts, options.seed + k, nullptr);
    auto groups = Groups(labels);
    Refine(s, rank, &groups);
    // Of k-means++ and the linkage, the clustering whose bones are the more rigid.
    if (static_cast<int>(groups.size()) != k || Rigidity(s, linkage[k]) < Rigidity(s, groups))
      groups = linkage[k];
    by_k[k] = std::move(groups);
    sum.rigidity_by_k[k - 1] = Rigidity(s, by_k[k]);
    // Once every cluster is rigid at the noise level more clusters cannot help.
    if (sum.rigidity_by_k[k - 1] < 1e-9) {
      sum.rigidity_by_k.resize(k);
      break;
    }
  }
  const int kmax = static_cast<int>(sum.rigidity_by_k.size());
  int chosen = -1;
  if (options.rigidity_threshold_m > 0) {
    for (int k = 1; k <= kmax && chosen < 0; ++k)
      if (sum.rigidity_by_k[k - 1] <= options.rigidity_threshold_m) chosen = k;
  } else {
    // The fewest bones that are all rigid at the noise level of the data: a marker's most rigid
    // partner is (nearly always) on its own bone, so the median of those stds is what sensor
    // noise and soft tissue do to a rigid pair.
    const double rigid = std::max(options.noise_floor_m, options.noise_ratio * noise);
    for (int k = 2; k <= kmax && chosen < 0; ++k)
      if (sum.rigidity_by_k[k - 1] <= std::min(rigid, options.max_rigid_std_m)) chosen = k;
  }
  if (chosen < 0 && options.rigidity_threshold_m <= 0) {
    // The sharpest relative drop of rigidity into the rigid range.
    double best_drop = options.min_rigidity_drop;
    double running = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= kmax; ++k) {
      const double w = sum.rigidity_by_k[k - 1];
      if (k > 1 && w <= options.max_rigid_std_m) {
        const double drop = std::max(running, options.noise_floor_m) / std::max(w, options.noise_floor_m);
        if (drop > best_drop) {
          best_drop = drop;
          chosen = k;
        }
      }
      running = std::min(running, w);
    }
    if (chosen < 0)
      for (int k = 1; k <= kmax && chosen < 0; ++k)
        if (sum.rigidity_by_k[k - 1] <= options.max_rigid_std_m) chosen = k;
  }
  if (chosen < 0) {
    chosen = kmax;
    sum.warnings.push_back("no clustering keeps the markers of every bone rigid (best: " +
                           std::to_string(sum.rigidity_by_k.back() * 1000) +
                           " mm distance std); using one marker per bone");
  }
  MarkerClusters out;
  out.markers_of_bone = by_k[chosen];
  out.bone_of_marker.assign(n, -1);
  for (int b = 0; b < out.bone_count(); ++b)
    for (int m : out.markers_of_bone[b]) out.bone_of_marker[m] = b;
  sum.bones = out.bone_count();
  sum.max_intra_std_m = sum.rigidity_by_k[chosen - 1];
  sum.min_inter_std_m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (out.bone_of_marker[i] != out.bone_of_marker[j])
        sum.min_inter_std_m = std::min(sum.min_inter_std_m, s(i, j));
  if (sum.min_inter_std_m < 2 * sum.max_intra_std_m)
    sum.warnings.push_back("bones are poorly separated: two markers on different bones keep "
                           "their distance within " +
                           std::to_string(sum.min_inter_std_m * 1000) +
                           " mm std (a joint that barely moved?)");
  return out;
}

int SplitClustersWithoutEvidence(const Eigen::MatrixXd& stddev,
                                 const std::function<bool(int, int)>& one_marker,
                                 std::vector<std::vector<int>>* markers_of_bone) {
  std::vector<std::vector<int>> out;
  int added = 0;
  for (const std::vector<int>& bone : *markers_of_bone) {
    // Connected components of the bone's tracks under "seen together" (finite std).
    std::vector<int> component(bone.size(), -1);
    int components = 0;
    for (size_t start = 0; start < bone.size(); ++start) {
      if (component[start] >= 0) continue;
      std::vector<size_t> stack = {start};
      component[start] = components;
      while (!stack.empty()) {
        const size_t i = stack.back();
        stack.pop_back();
        for (size_t j = 0; j < bone.size(); ++j)
          if (component[j] < 0 && (std::isfinite(stddev(bone[i], bone[j])) ||
                                   (one_marker && one_marker(bone[i], bone[j])))) {
            component[j] = components;
            stack.push_back(j);
          }
      }
      ++components;
    }
    for (int c = 0; c < components; ++c) {
      std::vector<int> part;
      for (size_t i = 0; i < bone.size(); ++i)
        if (component[i] == c) part.push_back(bone[i]);
      out.push_back(std::move(part));
    }
    added += components - 1;
  }
  *markers_of_bone = std::move(out);
  return added;
}

namespace {

// Frames (of the evenly spread ones) a marker must be fitted in for its residual to count.
constexpr int kMinFitFrames = 20;

// Every `stride`-th frame of the sequence: the rigid fits of the merge need the spread of poses,
// not every frame.
LabelledSequence EvenlySpreadFrames(const LabelledSequence& s, int want) {
  const int stride = std::max(1, s.frame_count / std::max(1, want));
  LabelledSequence out;
  out.rate_hz = s.rate_hz / stride;
  out.positions.resize(s.marker_count());
  for (int f = 0; f < s.frame_count; f += stride) {
    for (int m = 0; m < s.marker_count(); ++m) out.positions[m].push_back(s.positions[m][f]);
    ++out.frame_count;
  }
  return out;
}

// The largest per-marker RMS residual of a rigid fit of the markers, metres; +inf when they
// define no frame. The worst marker, not the mean: a hand marker that moves about the wrist
// stands out against four forearm markers that fit, as a bone must hold no marker that moves.
double RigidFit(const LabelledSequence& s, const std::vector<int>& markers) {
  if (markers.size() < 3) return std::numeric_limits<double>::infinity();
  const BoneMotion motion = EstimateBoneMotion(s, markers);
  if (!motion.rigid) return std::numeric_limits<double>::infinity();
  double worst = 0;
  for (size_t i = 0; i < markers.size(); ++i) {
    double sq = 0;
    int n = 0;
    for (int f = 0; f < s.frame_count; ++f)
      if (motion.valid[f] && s.present(markers[i], f)) {
        sq += (motion.world_from_local[f] * motion.shape[i] - s.positions[markers[i]][f])
                  .squaredNorm();
        ++n;
      }
    // A track seen in a handful of frames (a ghost) fits anything: it is no evidence.
    if (n < kMinFitFrames) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, std::sqrt(sq / n));
  }
  // The fit spends six degrees of freedom on the 3n coordinates of a frame, which makes the
  // residuals of few markers look small (three markers keep a third of their deviation): the
  // unbiased scale lets a union of three be compared with a bone of five.
  const double coordinates = 3.0 * static_cast<double>(markers.size());
  return worst * std::sqrt(coordinates / (coordinates - 6));
}

}  // namespace

double RigidUnionFit(const LabelledSequence& sequence, const std::vector<int>& markers,
                     int frames) {
  return RigidFit(EvenlySpreadFrames(sequence, frames), markers);
}

namespace {

// The RMS residual of `marker` in `motion`'s frames, at its mean place in them; +inf when the
// motion has no frame or the marker is seen in too few of them.
double ResidualInMotion(const LabelledSequence& s, const BoneMotion& motion, int marker) {
  if (!motion.rigid) return std::numeric_limits<double>::infinity();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int f = 0; f < s.frame_count; ++f)
    if (motion.valid[f] && s.present(marker, f)) {
      sum += motion.world_from_local[f].inverse() * s.positions[marker][f];
      ++n;
    }
  if (n < kMinFitFrames) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d local = sum / n;
  double sq = 0;
  for (int f = 0; f < s.frame_count; ++f)
    if (motion.valid[f] && s.present(marker, f))
      sq += (motion.world_from_local[f] * local - s.positions[marker][f]).squaredNorm();
  return std::sqrt(sq / n);
}

}  // namespace

std::vector<int> TracksOffTheirFrame(const LabelledSequence& sequence,
                                     const MarkerClusteringOptions& options,
                                     const std::vector<std::vector<int>>& bones,
                                     std::vector<double>* ratio) {
  std::vector<int> off;
  if (ratio) ratio->clear();
  if (options.off_frame_ratio <= 0) return off;
  const LabelledSequence s = EvenlySpreadFrames(sequence, options.union_fit_frames);
  for (const std::vector<int>& bone : bones) {
    if (bone.size() < 4) continue;  // three others must give the bone a frame
    std::vector<double> residual(bone.size()), finite;
    for (size_t i = 0; i < bone.size(); ++i) {
      std::vector<int> others = bone;
      others.erase(others.begin() + static_cast<long>(i));
      residual[i] = ResidualInMotion(s, EstimateBoneMotion(s, others), bone[i]);
      if (std::isfinite(residual[i])) finite.push_back(residual[i]);
    }
    if (finite.size() < 4) continue;
    std::nth_element(finite.begin(), finite.begin() + finite.size() / 2, finite.end());
    const double typical = finite[finite.size() / 2];
    size_t worst = bone.size();
    for (size_t i = 0; i < bone.size(); ++i)
      if (std::isfinite(residual[i]) && residual[i] > options.off_frame_ratio * typical &&
          (worst == bone.size() || residual[i] > residual[worst]))
        worst = i;
    if (worst == bone.size()) continue;
    off.push_back(bone[worst]);
    if (ratio) ratio->push_back(residual[worst] / typical);
  }
  return off;
}

namespace {

FrameFollowing FollowFrameOn(const LabelledSequence& s, const std::vector<int>& bone, int track) {
  const double inf = std::numeric_limits<double>::infinity();
  FrameFollowing out;
  out.residual_m = out.members_m = inf;
  if (bone.size() < 3) return out;
  out.residual_m = ResidualInMotion(s, EstimateBoneMotion(s, bone), track);
  // A bone of three leaves no frame of two others to measure its members in, and their residual
  // in the frame of all three is no measure of a track's there (the exact leg: a heel that is
  // on a shank of three leaves 2.4-2.6 times its members' unbiased residual in its frame).
  if (bone.size() < 4) return out;
  std::vector<double> own;
  for (size_t i = 0; i < bone.size(); ++i) {
    std::vector<int> others = bone;
    others.erase(others.begin() + static_cast<long>(i));
    if (const double r = ResidualInMotion(s, EstimateBoneMotion(s, others), bone[i]);
        std::isfinite(r))
      own.push_back(r);
  }
  if (own.size() < 3) return out;
  std::nth_element(own.begin(), own.begin() + own.size() / 2, own.end());
  out.members_m = own[own.size() / 2];
  return out;
}

}  // namespace

FrameFollowing FollowFrame(const LabelledSequence& sequence, const std::vector<int>& bone,
                           int track, int frames) {
  return FollowFrameOn(EvenlySpreadFrames(sequence, frames), bone, track);
}

std::vector<OffFrameTrack> JudgeTracksOffTheirFrame(
    const LabelledSequence& sequence, const MarkerClusteringOptions& options,
    const std::vector<std::vector<int>>& candidates_of_bone,
    const std::vector<std::vector<int>>& bones) {
  std::vector<OffFrameTrack> out;
  std::vector<double> ratio;
  const std::vector<int> off = TracksOffTheirFrame(sequence, options, bones, &ratio);
  if (off.empty()) return out;
  const LabelledSequence s = EvenlySpreadFrames(sequence, options.union_fit_frames);
  for (size_t i = 0; i < off.size(); ++i) {
    OffFrameTrack p;
    p.track = off[i];
    p.ratio_here = ratio[i];
    for (size_t b = 0; b < bones.size() && p.from_bone < 0; ++b)
      if (std::find(bones[b].begin(), bones[b].end(), p.track) != bones[b].end())
        p.from_bone = static_cast<int>(b);
    if (p.from_bone < 0 || p.from_bone >= static_cast<int>(candidates_of_bone.size())) continue;
    for (int c : candidates_of_bone[p.from_bone]) {
      if (c == p.from_bone || c < 0 || c >= static_cast<int>(bones.size())) continue;
      FrameFollowing f = FollowFrameOn(s, bones[c], p.track);
      f.bone = c;
      if (std::isfinite(f.residual_m) && std::isfinite(f.members_m) && f.members_m > 0)
        p.candidates.push_back(f);
    }
    std::sort(p.candidates.begin(), p.candidates.end(),
              [](const FrameFollowing& a, const FrameFollowing& b) { return a.ratio() < b.ratio(); });
    if (!p.candidates.empty()) {
      const FrameFollowing& best = p.candidates.front();
      const double next = p.candidates.size() > 1 ? p.candidates[1].ratio()
                                                  : std::numeric_limits<double>::infinity();
      if (best.ratio() <= options.follow_ratio &&
          best.ratio() <= options.follow_margin * std::min(next, p.ratio_here))
        p.follows_bone = best.bone;
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<std::vector<int>> BonesBelow(int bone_count,
                                         const std::vector<std::pair<int, int>>& parent_child) {
  std::vector<std::vector<int>> children(std::max(0, bone_count)), below(std::max(0, bone_count));
  for (const auto& [parent, child] : parent_child)
    if (parent >= 0 && parent < bone_count && child >= 0 && child < bone_count)
      children[parent].push_back(child);
  for (int b = 0; b < bone_count; ++b) {
    std::vector<int> stack = children[b];
    std::vector<char> seen(bone_count, 0);
    seen[b] = 1;  // a malformed edge list (a cycle) ends here
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      if (seen[c]) continue;
      seen[c] = 1;
      below[b].push_back(c);
      stack.insert(stack.end(), children[c].begin(), children[c].end());
    }
    std::sort(below[b].begin(), below[b].end());
  }
  return below;
}

namespace {

// A move of AbsorbIntoSingletons: a marker of bone `from` to the lone marker's bone `single`.
struct LoneMarkerMove {
  int single = -1, from = -1, marker = -1;
};

// The most rigid partner (std below `rigid_std`) of any lone marker not yet moved, taken from a
// bone of two when `from_pairs`, else from a bone of four or more (a bone of three keeps its
// frame).
LoneMarkerMove MostRigidPartner(const Eigen::MatrixXd& stddev, double rigid_std,
                                const std::vector<std::vector<int>>& bones,
                                const std::vector<char>& moved, bool from_pairs) {
  LoneMarkerMove move;
  double best = rigid_std;
  for (size_t x = 0; x < bones.size(); ++x) {
    if (bones[x].size() != 1 || moved[bones[x][0]]) continue;
    const int single = bones[x][0];
    for (size_t c = 0; c < bones.size(); ++c) {
      const size_t size = bones[c].size();
      if (c == x || size < 2 || size == 3 || (size == 2) != from_pairs) continue;
      for (int m : bones[c])
        if (!moved[m] && stddev(single, m) < best) {
          best = stddev(single, m);
          move = {static_cast<int>(x), static_cast<int>(c), m};
        }
    }
  }
  return move;
}

}  // namespace

void AbsorbIntoSingletons(const Eigen::MatrixXd& stddev, double rigid_std,
                          std::vector<std::vector<int>>* bones) {
  std::vector<char> moved(stddev.rows(), 0);
  for (;;) {
    // A bone of two that gives a marker is left with one, as lone as the bone it gave to: it
    // gives only when no bone of four or more holds a marker rigid with a lone one. A lone marker
    // between two joints is rigid with the markers on both joints' axes, and which of them is the
    // more rigid is chance (the 40 s gym of seed 1: the shank's RSHN, left alone, 2.83 mm std to
    // the knee's RKNE, 2.92 to the ankle's RANK); taken from a thigh of two, the knee marker left
    // a lone thigh, and neither the shank nor the foot joined the skeleton.
    LoneMarkerMove move = MostRigidPartner(stddev, rigid_std, *bones, moved, false);
    if (move.from < 0) move = MostRigidPartner(stddev, rigid_std, *bones, moved, true);
    if (move.from < 0) return;
    auto& from = (*bones)[move.from];
    from.erase(std::find(from.begin(), from.end(), move.marker));
    moved[move.marker] = moved[(*bones)[move.single][0]] = 1;
    (*bones)[move.single].push_back(move.marker);
  }
}

int MergeSoftTissueSplits(const LabelledSequence& sequence, const MarkerClusteringOptions& options,
                          std::vector<std::vector<int>>* bones, MarkerClusteringSummary* summary) {
  MarkerClusteringSummary local;
  MarkerClusteringSummary& sum = summary ? *summary : local;
  sum.bones_before_merge = static_cast<int>(bones->size());
  sum.merge_fits_m.clear();
  const LabelledSequence s = EvenlySpreadFrames(sequence, options.union_fit_frames);
  // The recording's own one-bone residual: what soft tissue and noise leave on a rigid cluster.
  std::vector<double> own;
  for (const auto& b : *bones)
    if (const double fit = RigidFit(s, b); std::isfinite(fit)) own.push_back(fit);
  if (own.empty()) return 0;
  std::nth_element(own.begin(), own.begin() + own.size() / 2, own.end());
  sum.one_bone_fit_m = std::max(own[own.size() / 2], options.noise_floor_m / 2);
  const double limit = options.union_fit_ratio * sum.one_bone_fit_m;
  auto united = [&](size_t a, size_t b) {
    std::vector<int> u = (*bones)[a];
    u.insert(u.end(), (*bones)[b].begin(), (*bones)[b].end());
    return u;
  };
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> fit(bones->size(), std::vector<double>(bones->size(), inf));
  for (size_t a = 0; a < bones->size(); ++a)
    for (size_t b = a + 1; b < bones->size(); ++b) fit[a][b] = RigidFit(s, united(a, b));
  int merges = 0;
  for (;;) {
    size_t ba = 0, bb = 0;
    double best = inf;
    for (size_t a = 0; a < bones->size(); ++a)
      for (size_t b = a + 1; b < bones->size(); ++b)
        if (fit[a][b] < best) {
          best = fit[a][b];
          ba = a;
          bb = b;
        }
    if (!(best <= limit)) break;
    (*bones)[ba] = united(ba, bb);
    std::sort((*bones)[ba].begin(), (*bones)[ba].end());
    bones->erase(bones->begin() + bb);
    fit.erase(fit.begin() + bb);
    for (auto& row : fit) row.erase(row.begin() + bb);
    for (size_t c = 0; c < bones->size(); ++c)
      if (c != ba) fit[std::min(c, ba)][std::max(c, ba)] = RigidFit(s, united(ba, c));
    sum.merge_fits_m.push_back(best);
    ++merges;
  }
  sum.bones = static_cast<int>(bones->size());
  return merges;
}

}  // namespace mocap::calibrator
