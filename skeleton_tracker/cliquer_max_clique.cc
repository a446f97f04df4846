#include "skeleton_tracker/cliquer_max_clique.h"

#include <mutex>

#include "skeleton_tracker/cliquer_shim.h"

namespace mocap::tracker {
namespace {
std::mutex& CliquerMutex() {
  static std::mutex m;
  return m;
}
}  // namespace

struct CliquerMaxClique::Impl {
  std::vector<int> vertex_of;  // cliquer vertex -> graph vertex
  std::vector<unsigned char> adjacency;
  std::vector<int> result;
};

CliquerMaxClique::CliquerMaxClique() : impl_(new Impl) {}

CliquerMaxClique::~CliquerMaxClique() { delete impl_; }

int CliquerMaxClique::Solve(const CliqueGraph& graph, const VertexSet& allowed) {
  clique_.clear();
  impl_->vertex_of.clear();
  for (int v = 0; v < graph.size(); ++v)
    if (allowed.Contains(v)) impl_->vertex_of.push_back(v);
  const int n = static_cast<int>(impl_->vertex_of.size());
  if (n == 0) return 0;
  impl_->adjacency.assign(static_cast<size_t>(n) * n, 0);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      if (graph.Adjacent(impl_->vertex_of[a], impl_->vertex_of[b])) impl_->adjacency[a * n + b] = 1;
  impl_->result.resize(n);
  int size;
  {
    std::lock_guard<std::mutex> lock(CliquerMutex());
    size = MocapCliquerMaxClique(n, impl_->adjacency.data(), impl_->result.data());
  }
  for (int k = 0; k < size; ++k) clique_.push_back(impl_->vertex_of[impl_->result[k]]);
  return size;
}

}  // namespace mocap::tracker
