// Maximum clique of the small association graphs of the rigid clique search (paper section 5.3).
//
// A vertex of such a graph is a pairing (model marker i, observed point p) of one bone; an edge
// joins two pairings whose observed distance matches the model distance. A maximum clique is the
// largest mutually consistent labelling of the bone. These graphs are small (a few markers times
// a few candidate points, at most kMaxCliqueVertices vertices), so the graph is a fixed array of
// bitsets and the search allocates nothing.
//
// The search is Östergård's algorithm ("A fast algorithm for the maximum clique problem",
// Discrete Applied Mathematics 120, 2002), the one libcliquer implements: vertices are taken from
// the last to the first, c[i] is the size of the largest clique among vertices i..n-1, and a branch
// is cut when size + c[first candidate] cannot beat the best so far.
//
//   CliqueGraph graph;
//   graph.Reset(6);
//   graph.AddEdge(0, 1); graph.AddEdge(1, 2); graph.AddEdge(0, 2);
//   MaxCliqueSolver solver;
//   int size = solver.Solve(graph, graph.AllVertices(), /*size_limit=*/0);  // 3
//   solver.clique();   // {0, 1, 2}
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <span>

namespace mocap::tracker {

inline constexpr int kMaxCliqueVertices = 256;

// A set of vertices of a CliqueGraph.
struct VertexSet {
  static constexpr int kWords = kMaxCliqueVertices / 64;
  std::array<uint64_t, kWords> words{};

  void Clear() { words.fill(0); }
  void Add(int v) { words[v >> 6] |= uint64_t{1} << (v & 63); }
  void Remove(int v) { words[v >> 6] &= ~(uint64_t{1} << (v & 63)); }
  bool Contains(int v) const { return (words[v >> 6] >> (v & 63)) & 1; }
  int Count() const {
    int n = 0;
    for (uint64_t w : words) n += std::popcount(w);
    return n;
  }
  bool Empty() const {
    for (uint64_t w : words)
      if (w) return false;
    return true;
  }
  // Lowest vertex in the set, -1 when empty.
  int First() const {
    for (int k = 0; k < kWords; ++k)
      if (words[k]) return k * 64 + std::countr_zero(words[k]);
    return -1;
  }
  VertexSet operator&(const VertexSet& o) const {
    VertexSet r;
    for (int k = 0; k < kWords; ++k) r.words[k] = words[k] & o.words[k];
    return r;
  }
};

// An undirected graph on at most kMaxCliqueVertices vertices as adjacency bitsets.
class CliqueGraph {
 public:
  // Empties the graph and gives it `vertices` isolated vertices (clamped to the maximum).
  void Reset(int vertices);
  int size() const { return size_; }
  void AddEdge(int a, int b) {
    adjacency_[a].Add(b);
    adjacency_[b].Add(a);
  }
  bool Adjacent(int a, int b) const { return adjacency_[a].Contains(b); }
  const VertexSet& Neighbours(int v) const { return adjacency_[v]; }
  VertexSet AllVertices() const;

 private:
  int size_ = 0;
  std::array<VertexSet, kMaxCliqueVertices> adjacency_;
};

// Östergård's maximum clique search over bitsets; reusable, allocation-free.
class MaxCliqueSolver {
 public:
  // Size of a maximum clique of `graph` restricted to `allowed`; the clique itself is clique().
  // `size_limit` > 0 stops the search as soon as a clique of that size is found (the association
  // graph of a bone with n markers has no clique larger than n).
  int Solve(const CliqueGraph& graph, const VertexSet& allowed, int size_limit);
  std::span<const int> clique() const { return {best_.data(), static_cast<size_t>(best_size_)}; }

 private:
  bool Expand(const CliqueGraph& graph, VertexSet candidates, int size);

  std::array<int, kMaxCliqueVertices> c_{};
  std::array<int, kMaxCliqueVertices> current_{};
  std::array<int, kMaxCliqueVertices> best_{};
  int best_size_ = 0;
  int size_limit_ = 0;
  bool found_ = false;
};

}  // namespace mocap::tracker
