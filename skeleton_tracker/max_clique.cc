#include "skeleton_tracker/max_clique.h"

#include <algorithm>

namespace mocap::tracker {

void CliqueGraph::Reset(int vertices) {
  const int old = size_;
  size_ = std::clamp(vertices, 0, kMaxCliqueVertices);
  // Only the rows that were in use can hold edges.
  for (int v = 0; v < std::max(old, size_); ++v) adjacency_[v].Clear();
}

VertexSet CliqueGraph::AllVertices() const {
  VertexSet all;
  for (int v = 0; v < size_; ++v) all.Add(v);
  return all;
}

int MaxCliqueSolver::Solve(const CliqueGraph& graph, const VertexSet& allowed, int size_limit) {
  best_size_ = 0;
  size_limit_ = size_limit;
  const int n = graph.size();
  // Östergård: for i = n-1 down to 0, the largest clique containing i among {i..n-1}.
  for (int i = n - 1; i >= 0; --i) {
    c_[i] = best_size_;
    if (!allowed.Contains(i)) continue;
    found_ = false;
    current_[0] = i;
    VertexSet later = graph.Neighbours(i) & allowed;
    for (int v = 0; v <= i; ++v) later.Remove(v);  // only vertices after i
    Expand(graph, later, 1);
    c_[i] = best_size_;
    if (size_limit_ > 0 && best_size_ >= size_limit_) break;
  }
  return best_size_;
}

// Returns true when a new best was found (Östergård's "found" flag ends the level).
bool MaxCliqueSolver::Expand(const CliqueGraph& graph, VertexSet candidates, int size) {
  if (candidates.Empty()) {
    if (size > best_size_) {
      best_size_ = size;
      std::copy(current_.begin(), current_.begin() + size, best_.begin());
      return true;
    }
    return false;
  }
  while (!candidates.Empty()) {
    if (size + candidates.Count() <= best_size_) return false;
    const int v = candidates.First();
    if (size + c_[v] <= best_size_) return false;
    candidates.Remove(v);
    current_[size] = v;
    if (Expand(graph, candidates & graph.Neighbours(v), size + 1)) return true;
    if (size_limit_ > 0 && best_size_ >= size_limit_) return false;
  }
  return false;
}

}  // namespace mocap::tracker
