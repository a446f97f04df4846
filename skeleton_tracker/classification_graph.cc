#include "skeleton_tracker/classification_graph.h"

#include <algorithm>
#include <limits>

namespace mocap::tracker {
namespace {
constexpr double kNone = -std::numeric_limits<double>::infinity();
// Bonus of a satisfied edge between two chosen hypotheses: agreement of adjacent limbs is
// evidence for both.
constexpr double kEdgeBonus = 2.0;
}  // namespace

void ClassificationGraph::Prepare(const ActorModel& model, int max_hypotheses) {
  const int bones = model.skeleton.bone_count();
  width_ = max_hypotheses + 1;
  hypotheses_.resize(bones);
  for (auto& h : hypotheses_) h.reserve(max_hypotheses);
  compatible_.assign(bones, std::vector<uint8_t>(width_ * width_, 0));
  best_.assign(bones * width_, 0);
  argbest_.assign(bones * width_, 0);
  selected_.assign(bones, -1);
}

void ClassificationGraph::Clear() {
  for (auto& h : hypotheses_) h.clear();
  std::fill(selected_.begin(), selected_.end(), -1);
  total_score_ = 0;
}

bool ClassificationGraph::Compatible(const ActorModel& model, const FrameCloud& cloud,
                                     const Hypothesis& parent, const Hypothesis& child,
                                     const TrackerOptions& options) {
  const model::JointDistanceTable& joint = model.tables.joint(child.bone);
  const float tolerance = static_cast<float>(model.joint_range_tolerance[child.bone]);
  const int np = std::min(joint.parent_size(), kMaxBoneMarkers);
  const int nc = std::min(joint.child_size(), kMaxBoneMarkers);
  for (int i = 0; i < np; ++i) {
    const int p = parent.point[i];
    if (p < 0) continue;
    for (int j = 0; j < nc; ++j) {
      const int q = child.point[j];
      if (q < 0) continue;
      if (p == q || !joint.PairInRange(i, j, cloud.Distance(p, q), tolerance)) return false;
    }
  }
  // Multi-marker tables, both ways round: x on one bone, y and z on the other.
  const int pn = joint.parent_size();
  auto point_of = [&](int combined) {
    return combined < pn ? parent.point[combined] : child.point[combined - pn];
  };
  auto check = [&](int x, int y0, int y1, int z0, int z1) {
    const int px = point_of(x);
    if (px < 0) return true;
    for (int y = y0; y < y1; ++y) {
      const int py = point_of(y);
      if (py < 0) continue;
      for (int z = z0; z < z1; ++z) {
        const int pz = point_of(z);
        if (z == y || pz < 0) continue;
        const int t = joint.TripleIndex(x, y, z);
        if (t >= 0 && !joint.TripleConsistent(t, cloud.Distance(px, py), cloud.Distance(px, pz),
                                              tolerance))
          return false;
      }
    }
    return true;
  };
  for (int x = 0; x < np; ++x)
    if (!check(x, pn, pn + nc, pn, pn + nc)) return false;
  for (int x = pn; x < pn + nc; ++x)
    if (!check(x, 0, np, 0, np)) return false;
  if (parent.full_pose && child.full_pose) {
    const Eigen::Vector3d from_parent = parent.pose * model.skeleton.bone(child.bone).rest_offset;
    if ((from_parent - child.pose.translation()).norm() > options.joint_tolerance_m) return false;
  }
  return true;
}

int ClassificationGraph::Select(const ActorModel& model, const FrameCloud& cloud,
                                const TrackerOptions& options) {
  edges_tested_ = 0;
  for (auto& h : hypotheses_)
    if (static_cast<int>(h.size()) > width_ - 1) h.resize(width_ - 1);
  for (int b = 1; b < model.skeleton.bone_count(); ++b) {
    const int p = model.skeleton.bone(b).parent;
    std::vector<uint8_t>& c = compatible_[b];
    for (size_t i = 0; i < hypotheses_[p].size(); ++i)
      for (size_t j = 0; j < hypotheses_[b].size(); ++j) {
        c[(i + 1) * width_ + (j + 1)] =
            Compatible(model, cloud, hypotheses_[p][i], hypotheses_[b][j], options);
        ++edges_tested_;
      }
  }
  return Reselect(model);
}

int ClassificationGraph::Reselect(const ActorModel& model) {
  int chosen = Solve(model);
  for (int round = 0; round < 16 && ResolveSharedPoints(model); ++round) chosen = Solve(model);
  return chosen;
}

int ClassificationGraph::Solve(const ActorModel& model) {
  const model::Skeleton& s = model.skeleton;
  const int bones = s.bone_count();
  for (int b = bones - 1; b >= 0; --b) {
    const int options = static_cast<int>(hypotheses_[b].size()) + 1;
    for (int o = 0; o < options; ++o) {
      double value = 0;
      if (o > 0) {
        const Hypothesis& h = hypotheses_[b][o - 1];
        value = h.excluded ? kNone : h.score;
      }
      for (int c : s.bone(b).children) {
        if (value == kNone) break;
        const int child_options = static_cast<int>(hypotheses_[c].size()) + 1;
        double best_child = kNone;
        int arg = 0;
        for (int oc = 0; oc < child_options; ++oc) {
          double v = best_[c * width_ + oc];
          if (v == kNone) continue;
          if (o > 0 && oc > 0) {
            if (!compatible_[c][o * width_ + oc]) continue;
            v += kEdgeBonus;
          }
          if (v > best_child) {
            best_child = v;
            arg = oc;
          }
        }
        value += best_child;  // "none" is always possible, so best_child is finite
        argbest_[c * width_ + o] = arg;
      }
      best_[b * width_ + o] = value;
    }
  }
  // The root's best option, then down the tree.
  const int root_options = static_cast<int>(hypotheses_[0].size()) + 1;
  int root = 0;
  for (int o = 1; o < root_options; ++o)
    if (best_[o] > best_[root]) root = o;
  total_score_ = best_[root];
  int chosen = 0;
  selected_[0] = root - 1;
  for (int b = 0; b < bones; ++b) {
    if (b > 0) selected_[b] = argbest_[b * width_ + selected_[s.bone(b).parent] + 1] - 1;
    chosen += selected_[b] >= 0 ? 1 : 0;
  }
  return chosen;
}

bool ClassificationGraph::ResolveSharedPoints(const ActorModel& model) {
  const int bones = model.skeleton.bone_count();
  for (int a = 0; a < bones; ++a) {
    const Hypothesis* ha = selection(a);
    if (!ha) continue;
    for (int b = a + 1; b < bones; ++b) {
      const Hypothesis* hb = selection(b);
      if (!hb) continue;
      for (int i = 0; i < kMaxBoneMarkers; ++i) {
        if (ha->point[i] < 0) continue;
        for (int j = 0; j < kMaxBoneMarkers; ++j) {
          if (ha->point[i] != hb->point[j]) continue;
          Hypothesis& weaker = ha->score < hb->score ? hypotheses_[a][selected_[a]]
                                                     : hypotheses_[b][selected_[b]];
          weaker.excluded = true;
          return true;
        }
      }
    }
  }
  return false;
}

}  // namespace mocap::tracker
