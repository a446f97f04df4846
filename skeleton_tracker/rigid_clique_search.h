// Rigid clique search of one bone (paper 5.3): which observed points could be the bone's markers.
//
// 1. Candidates: the free points near the predicted markers (while tracking), or every free point
//    (initialising: no prior, the actor may be anywhere in the volume).
// 2. Correlation score matrix: each candidate pair's distance looked up in the bone's score
//    table; the accumulated score of a candidate (its row sum) must reach T_n = t (n - 1), which
//    eliminates most candidates in quadratic time before anything combinatorial happens.
// 3. Association graph: a vertex per (model marker, candidate point) pairing, an edge where the
//    observed distance equals the model distance within epsilon; its maximum clique
//    (MaxCliqueSolver) is the largest consistent labelling of the bone.
// 4. Hypotheses: the maximum clique, the other labellings of the same points that are cliques as
//    well (symmetric marker layouts), then again without those points (the same bone of another
//    actor, a ghost configuration), each rigidly aligned to the model (its model alignment error).
#pragma once

#include <span>
#include <vector>

#include "skeleton_tracker/actor_model.h"
#include "skeleton_tracker/frame_cloud.h"
#include "skeleton_tracker/max_clique.h"
#include "skeleton_tracker/tracker_options.h"

namespace mocap::tracker {

// The prediction for one bone; absent while initialising.
struct BonePrior {
  // Predicted world positions of every model marker of the skeleton (marker order).
  const Eigen::Vector3d* markers = nullptr;
  // Predicted world_from_bone of the bone searched.
  Eigen::Isometry3d bone = Eigen::Isometry3d::Identity();
  // Search radius around each predicted marker, metres.
  double gate_m = 0.05;
  // A full-pose hypothesis turned further than this from the predicted bone is pruned, radians
  // (no pruning for a bone unseen lately: its predicted orientation is stale).
  double max_rotation_rad = 0.9;
};

class RigidCliqueSearch {
 public:
  struct Statistics {
    int candidates = 0;  // before the accumulated-score threshold
    int kept = 0;        // after it
    int vertices = 0;    // of the association graph
    int edges = 0;
  };

  // Appends to `out` at most `max_hypotheses` hypotheses for `bone` built from points of `pool`,
  // each matching at least `min_markers` markers (at least 2: bones with fewer than two markers
  // have no rigid clique and get none).
  void Search(const ActorModel& model, int bone, const FrameCloud& cloud, std::span<const int> pool,
              const BonePrior* prior, const TrackerOptions& options, int max_hypotheses,
              int min_markers, std::vector<Hypothesis>* out);

  const Statistics& statistics() const { return statistics_; }
  // The association graph of the last search (the benchmark replays it through both solvers).
  const CliqueGraph& graph() const { return graph_; }

 private:
  void BuildGraph(const ActorModel& model, int bone, const FrameCloud& cloud,
                  const BonePrior* prior, const TrackerOptions& options, int threshold_size);
  // Hypotheses from the graph built last, round by round; returns how many were appended.
  int Collect(const ActorModel& model, int bone, const FrameCloud& cloud, const BonePrior* prior,
              const TrackerOptions& options, int max_hypotheses, int min_size,
              std::vector<Hypothesis>* out);
  bool MakeHypothesis(const ActorModel& model, int bone, const FrameCloud& cloud,
                      std::span<const int> vertices, const BonePrior* prior,
                      const TrackerOptions& options, Hypothesis* h) const;
  void Alternatives(std::span<const int> clique_points, const VertexSet& allowed, int depth,
                    int max_results);

  Statistics statistics_;
  std::vector<int> candidates_;
  std::vector<float> accumulated_;
  std::vector<int> order_;
  std::vector<int> vertex_marker_, vertex_point_;
  CliqueGraph graph_;
  MaxCliqueSolver solver_;
  // Alternative labellings of one point set: depth-first search state.
  std::array<int, kMaxBoneMarkers> chosen_{};
  std::vector<std::array<int, kMaxBoneMarkers>> alternatives_;
  std::array<std::array<int, 4 * kMaxBoneMarkers>, kMaxBoneMarkers> point_vertices_{};
  std::array<int, kMaxBoneMarkers> point_vertex_count_{};
};

}  // namespace mocap::tracker
