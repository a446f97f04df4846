#include "skeleton_tracker/rigid_clique_search.h"

#include <algorithm>
#include <cmath>

#include "skeleton_tracker/rigid_alignment.h"

namespace mocap::tracker {
namespace {
// Score weights of a hypothesis: each matched marker is worth this much against the squared
// alignment error in units of sigma and the squared prediction distance in half-gates.
constexpr double kMarkerWeight = 3.0;
constexpr int kMaxAlternatives = 4;
}  // namespace

void RigidCliqueSearch::BuildGraph(const ActorModel& model, int bone, const FrameCloud& cloud,
                                   const BonePrior* prior, const TrackerOptions& options,
                                   int threshold_size) {
  const model::BoneDef& def = model.skeleton.bone(bone);
  const model::BoneDistanceTable& table = model.tables.bone(bone);
  const int n = std::min<int>(static_cast<int>(def.markers.size()), kMaxBoneMarkers);
  // Correlation scores and their accumulation (paper 5.3): row sums of the score matrix.
  const int c = static_cast<int>(candidates_.size());
  accumulated_.assign(c, 0.f);
  for (int a = 0; a < c; ++a)
    for (int b = a + 1; b < c; ++b) {
      const float s = table.Score(cloud.Distance(candidates_[a], candidates_[b]));
      accumulated_[a] += s;
      accumulated_[b] += s;
    }
  const float threshold = static_cast<float>(
      options.accumulated_score_t * (std::min(n, threshold_size) - 1));
  order_.clear();
  for (int a = 0; a < c; ++a)
    if (accumulated_[a] >= threshold) order_.push_back(a);
  // Best-supported candidates first, so a graph cut at kMaxCliqueVertices keeps them.
  std::sort(order_.begin(), order_.end(),
            [&](int a, int b) { return accumulated_[a] > accumulated_[b]; });
  statistics_.kept = static_cast<int>(order_.size());

  vertex_marker_.clear();
  vertex_point_.clear();
  const double gate2 = prior ? prior->gate_m * prior->gate_m : 0;
  for (int a : order_) {
    const int p = candidates_[a];
    for (int i = 0; i < n; ++i) {
      if (static_cast<int>(vertex_point_.size()) >= kMaxCliqueVertices) break;
      if (prior && (cloud.point(p) - prior->markers[def.markers[i]]).squaredNorm() > gate2) continue;
      vertex_marker_.push_back(i);
      vertex_point_.push_back(p);
    }
  }
  const int v = static_cast<int>(vertex_point_.size());
  graph_.Reset(v);
  statistics_.vertices = v;
  statistics_.edges = 0;
  const double epsilon = options.epsilon_sigmas * table.sigma_m;
  for (int a = 0; a < v; ++a)
    for (int b = a + 1; b < v; ++b) {
      if (vertex_marker_[a] == vertex_marker_[b] || vertex_point_[a] == vertex_point_[b]) continue;
      const double d = cloud.Distance(vertex_point_[a], vertex_point_[b]);
      if (std::abs(d - table.Distance(vertex_marker_[a], vertex_marker_[b])) < epsilon) {
        graph_.AddEdge(a, b);
        ++statistics_.edges;
      }
    }
}

bool RigidCliqueSearch::MakeHypothesis(const ActorModel& model, int bone, const FrameCloud& cloud,
                                       std::span<const int> vertices, const BonePrior* prior,
                                       const TrackerOptions& options, Hypothesis* h) const {
  const model::BoneDef& def = model.skeleton.bone(bone);
  h->bone = bone;
  h->count = static_cast<int>(vertices.size());
  h->point.fill(-1);
  h->excluded = false;
  std::array<Eigen::Vector3d, kMaxBoneMarkers> model_points, observed;
  double prediction = 0;
  for (int k = 0; k < h->count; ++k) {
    const int i = vertex_marker_[vertices[k]], p = vertex_point_[vertices[k]];
    h->point[i] = p;
    model_points[k] = model.skeleton.marker(def.markers[i]).offset;
    observed[k] = cloud.point(p);
    if (prior) prediction += (observed[k] - prior->markers[def.markers[i]]).squaredNorm();
  }
  const RigidAlignment a = AlignRigid(model_points.data(), observed.data(), h->count);
  h->pose = a.transform;
  h->full_pose = a.full_pose;
  h->alignment_rms_m = a.rms_m;
  h->prediction_rms_m = prior ? std::sqrt(prediction / h->count) : 0;
  if (a.rms_m > model.bone_alignment_rms[bone]) return false;
  // Pruning against the predicted pose (paper 5.1 step 3): a limb turned too far, and away from
  // where its markers were expected, is not it. Turned alone is not enough: a prediction stuck in
  // the mirror image of the true pose about two markers would otherwise prune the truth forever.
  if (prior && a.full_pose && h->prediction_rms_m > 0.5 * prior->gate_m) {
    const Eigen::Quaterniond turn(prior->bone.linear().transpose() * a.transform.linear());
    if (2 * std::acos(std::min(1.0, std::abs(turn.w()))) > prior->max_rotation_rad) return false;
  }
  const double e = a.rms_m / model.bone_sigma[bone];
  const double g = prior ? h->prediction_rms_m / (0.5 * prior->gate_m) : 0;
  h->score = kMarkerWeight * h->count - e * e - g * g;
  return true;
}

void RigidCliqueSearch::Alternatives(std::span<const int> clique_points, const VertexSet& allowed,
                                     int depth, int max_results) {
  if (static_cast<int>(alternatives_.size()) >= max_results) return;
  if (depth == static_cast<int>(clique_points.size())) {
    alternatives_.push_back(chosen_);
    return;
  }
  for (int k = 0; k < point_vertex_count_[depth]; ++k) {
    const int v = point_vertices_[depth][k];
    if (!allowed.Contains(v)) continue;
    bool fits = true;
    for (int d = 0; d < depth && fits; ++d) fits = graph_.Adjacent(chosen_[d], v);
    if (!fits) continue;
    chosen_[depth] = v;
    Alternatives(clique_points, allowed, depth + 1, max_results);
  }
}

void RigidCliqueSearch::Search(const ActorModel& model, int bone, const FrameCloud& cloud,
                               std::span<const int> pool, const BonePrior* prior,
                               const TrackerOptions& options, int max_hypotheses,
                               int min_markers, std::vector<Hypothesis>* out) {
  statistics_ = {};
  const model::BoneDef& def = model.skeleton.bone(bone);
  const int n = std::min<int>(static_cast<int>(def.markers.size()), kMaxBoneMarkers);
  const int min_size = std::max(2, min_markers);
  if (n < min_size) return;
  candidates_.clear();
  const double gate2 = prior ? prior->gate_m * prior->gate_m : 0;
  for (int p : pool) {
    bool near = prior == nullptr;
    for (int i = 0; i < n && !near; ++i)
      near = (cloud.point(p) - prior->markers[def.markers[i]]).squaredNorm() <= gate2;
    if (near) candidates_.push_back(p);
  }
  statistics_.candidates = static_cast<int>(candidates_.size());
  if (candidates_.size() < 2) return;
  // A candidate of a clique of k markers has k - 1 partners, and T_n asks for the support of
  // threshold_markers. A three-marker foot seen by two has one partner, whose score is below 1
  // as soon as the distance is off by noise, so T_3 cuts the pair: a bone that yields nothing
  // is searched again with the threshold of the smallest clique asked for. What that finds is
  // weak evidence (a pair of points can be a ghost pair, or the bone's pair swapped), so only
  // cliques where the prediction puts the markers are kept; without a prediction the caller
  // asked for pairs knowingly and checks them itself.
  const int threshold_size = std::min(n, options.threshold_markers);
  BuildGraph(model, bone, cloud, prior, options, threshold_size);
  const size_t first = out->size();
  const int made = Collect(model, bone, cloud, prior, options, max_hypotheses, min_size, out);
  if (made > 0 || min_size >= threshold_size) return;
  BuildGraph(model, bone, cloud, prior, options, min_size);
  Collect(model, bone, cloud, prior, options, max_hypotheses, min_size, out);
  if (!prior) return;
  out->erase(std::remove_if(out->begin() + first, out->end(),
                            [&](const Hypothesis& h) {
                              return h.prediction_rms_m > options.stale_prediction_m;
                            }),
             out->end());
}

int RigidCliqueSearch::Collect(const ActorModel& model, int bone, const FrameCloud& cloud,
                               const BonePrior* prior, const TrackerOptions& options,
                               int max_hypotheses, int min_size, std::vector<Hypothesis>* out) {
  const model::BoneDef& def = model.skeleton.bone(bone);
  const int n = std::min<int>(static_cast<int>(def.markers.size()), kMaxBoneMarkers);
  VertexSet allowed = graph_.AllVertices();
  std::array<int, kMaxBoneMarkers> points{}, markers{};
  int made = 0;
  for (int round = 0; round < max_hypotheses && made < max_hypotheses; ++round) {
    const int size = solver_.Solve(graph_, allowed, n);
    if (size < min_size) break;
    const std::span<const int> clique = solver_.clique();
    for (int k = 0; k < size; ++k) {
      points[k] = vertex_point_[clique[k]];
      markers[k] = vertex_marker_[clique[k]];
    }
    // Every labelling of these points that is a clique too.
    for (int k = 0; k < size; ++k) {
      point_vertex_count_[k] = 0;
      for (int v = 0; v < graph_.size(); ++v)
        if (vertex_point_[v] == points[k] && point_vertex_count_[k] < kMaxBoneMarkers)
          point_vertices_[k][point_vertex_count_[k]++] = v;
    }
    alternatives_.clear();
    Alternatives(std::span<const int>(points.data(), size), allowed, 0, kMaxAlternatives);
    for (const auto& alternative : alternatives_) {
      if (made >= max_hypotheses) break;
      Hypothesis h;
      if (MakeHypothesis(model, bone, cloud, std::span<const int>(alternative.data(), size), prior,
                         options, &h)) {
        out->push_back(h);
        ++made;
      }
    }
    // The cliques that share all but one point with this one: a ghost that happens to match the
    // bone's distances makes a clique as large as the true one, the solver may return either,
    // and removing every point of the first would lose the other (a two-marker bone whose true
    // pair shares its first marker with the ghost's). While tracking, the scores against the
    // prediction choose between them; a point close to where its marker is predicted is no
    // ghost (those lie 2 cm and more from any marker), so only the others are left out in turn.
    const double stale2 = options.stale_prediction_m * options.stale_prediction_m;
    if (prior)
      for (int k = 0; k < size && made < max_hypotheses; ++k) {
        if ((cloud.point(points[k]) - prior->markers[def.markers[markers[k]]]).squaredNorm() <= stale2)
          continue;
        VertexSet without = allowed;
        for (int v = 0; v < graph_.size(); ++v)
          if (vertex_point_[v] == points[k]) without.Remove(v);
        const int other = solver_.Solve(graph_, without, n);
        if (other < std::max(min_size, size - 1)) continue;
        const std::span<const int> variant = solver_.clique();
        // One disjoint from this clique is for the next round to find.
        bool shares = false;
        for (int j = 0; j < other && !shares; ++j)
          shares = std::find(points.begin(), points.begin() + size, vertex_point_[variant[j]]) !=
                   points.begin() + size;
        Hypothesis h;
        if (shares && MakeHypothesis(model, bone, cloud, variant, prior, options, &h)) {
          out->push_back(h);
          ++made;
        }
      }
    for (int v = 0; v < graph_.size(); ++v)
      for (int k = 0; k < size; ++k)
        if (vertex_point_[v] == points[k]) allowed.Remove(v);
  }
  return made;
}

}  // namespace mocap::tracker
