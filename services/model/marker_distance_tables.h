// Marker distance tables of a skeleton: what the tracker (and the calibrator, to check a result)
// knows a priori about the distances between model markers, computed once when a skeleton loads.
//
// Three kinds, following section 5.3-5.4 of the paper (Full Body Motion Capture):
//  - per bone (a rigid clique): the model distance of every marker pair on the bone and a 1-D
//    look-up table of correlation scores, score(d) = max over the pairs of
//    exp(-(d - D_ij)^2 / (2 sigma^2)), sigma the tracker's accuracy (section 5.3, Figure 4);
//  - per pair of markers on adjacent bones (parent and child): the range [d_min, d_max] their
//    distance takes over the joint's range of motion (Figure 5), found by sampling the joint;
//  - per triple (x on one bone, y and z on the adjacent bone): for d(x, y) discretised in steps of
//    a few millimetres, the range of d(x, z) (Figure 6, the multi-marker tables).
//
//   Result<MarkerDistanceTables> tables = MarkerDistanceTables::Build(skeleton, {});
//   float s = tables->bone(b).Score(0.112f);          // correlation score of a 112 mm distance
//   bool ok = tables->joint(j).PairInRange(x, y, d);    // d between markers x and y plausible?
#pragma once

#include <cstdint>
#include <vector>

#include "services/base/status.h"
#include "services/model/skeleton.h"

namespace mocap::model {

struct MarkerDistanceTableOptions {
  // Standard deviation of a measured distance, metres: the tracker's accuracy plus the marker
  // noise. Sets the width of the correlation scores.
  double sigma_m = 0.003;
  // Bin width of the correlation-score look-up table, metres.
  double score_bin_m = 0.0005;
  // Joint poses sampled per joint to find the distance ranges of adjacent-bone markers.
  int joint_samples = 16384;
  // Bin width of d(x, y) in the multi-marker tables, metres (the paper: "multiple millimetres").
  double multi_marker_bin_m = 0.005;
  // A bone the calibrator measured as less rigid than sigma_m allows gets its own, wider sigma:
  // max(sigma_m, fit_rms_sigmas * BoneDef::fit_rms_m). 0 keeps sigma_m for every bone.
  double fit_rms_sigmas = 0;
};

// The rigid clique of one bone: its markers and their model distances.
struct BoneDistanceTable {
  int bone = -1;
  // Model marker indices on this bone (BoneDef::markers).
  std::vector<int> markers;
  // Model distance between markers[i] and markers[j], row-major markers.size() squared.
  std::vector<double> distance;
  // Correlation scores by distance bin (bin width score_bin_m); distances past the end score 0.
  std::vector<float> scores;
  double bin_m = 0.0005;
  // The sigma of this bone's scores, metres (see MarkerDistanceTableOptions::fit_rms_sigmas).
  double sigma_m = 0.003;

  int size() const { return static_cast<int>(markers.size()); }
  double Distance(int i, int j) const { return distance[i * markers.size() + j]; }
  // The correlation score of an observed distance, in [0, 1]: one table look-up.
  float Score(float d) const {
    const int bin = static_cast<int>(d / static_cast<float>(bin_m) + 0.5f);
    return bin >= 0 && bin < static_cast<int>(scores.size()) ? scores[bin] : 0.f;
  }
};

// The distance ranges across one joint: markers of the parent bone against markers of the child.
struct JointDistanceTable {
  // The child bone (the joint is named after it) and its parent.
  int bone = -1;
  int parent = -1;
  // Model markers on parent and child (BoneDef::markers of each).
  std::vector<int> parent_markers;
  std::vector<int> child_markers;
  // [d_min, d_max] per (parent marker i, child marker j), row-major by i.
  std::vector<float> d_min, d_max;
  // Multi-marker tables. For an ordered triple (x, y, z): x on one bone, y and z (y != z) on the
  // other; bins of d(x, y) starting at d_min(x, y); each bin holds [lo, hi] of d(x, z). Indexed
  // through TripleIndex; empty bins were filled from their neighbours.
  struct Triple {
    float start = 0;
    int bins = 0;
    int offset = 0;  // into lo/hi
  };
  std::vector<Triple> triples;
  std::vector<float> lo, hi;
  double bin_m = 0.005;

  int parent_size() const { return static_cast<int>(parent_markers.size()); }
  int child_size() const { return static_cast<int>(child_markers.size()); }
  // Position of a marker in the joint's combined list: parent markers first, then the child's.
  int combined_size() const { return parent_size() + child_size(); }

  // d between parent marker i (local index) and child marker j within the sampled range widened
  // by `tolerance` metres.
  bool PairInRange(int i, int j, float d, float tolerance) const {
    const int k = i * child_size() + j;
    return d >= d_min[k] - tolerance && d <= d_max[k] + tolerance;
  }
  // Index into `triples` of (x, y, z) given as combined indices (x on one bone, y and z on the
  // other, y != z); -1 when the triple does not span the joint that way.
  int TripleIndex(int x, int y, int z) const;
  // d(x, z) consistent with d(x, y) within `tolerance` (combined indices; see TripleIndex).
  bool TripleConsistent(int triple, float d_xy, float d_xz, float tolerance) const;
};

class MarkerDistanceTables {
 public:
  // Builds every table of `skeleton`. Deterministic (fixed sampling sequence).
  static Result<MarkerDistanceTables> Build(const Skeleton& skeleton,
                                            const MarkerDistanceTableOptions& options);

  const BoneDistanceTable& bone(int b) const { return bones_[b]; }
  // The table of the joint that moves bone `b` (b > 0; index 0, the root, is empty).
  const JointDistanceTable& joint(int b) const { return joints_[b]; }
  const MarkerDistanceTableOptions& options() const { return options_; }
  // Recomputes the rigid-clique table of bone `b` from the skeleton's current marker offsets (the
  // tracker follows markers re-placed on the bone). Keeps sigma; allocates nothing unless the
  // bone's longest distance grew by more than 10 cm (then the score table grows once).
  void UpdateBone(const Skeleton& skeleton, int b);

 private:
  MarkerDistanceTableOptions options_;
  std::vector<BoneDistanceTable> bones_;
  std::vector<JointDistanceTable> joints_;
};

// Joint parameters sampled over the joint's range of motion (its limits, or every rotation when
// unlimited): the k-th of `count` samples, written into params[bone.first_parameter...].
// Deterministic; used for the distance ranges and by anyone who needs the same sampling.
void SampleJointRange(const BoneDef& bone, int k, int count, double* params);

}  // namespace mocap::model
