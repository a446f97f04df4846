// The same maximum clique search through libcliquer (Niskanen and Östergård's reference
// implementation of Östergård 2002), for comparison with MaxCliqueSolver on identical graphs
// (bench_tracker's BM_MaxClique/cliquer) and as a cross-check in the tests.
//
// libcliquer keeps its search state in static variables, so calls are serialised by a mutex, and
// converting the graph allocates; the tracker itself uses MaxCliqueSolver.
#pragma once

#include <vector>

#include "skeleton_tracker/max_clique.h"

namespace mocap::tracker {

class CliquerMaxClique {
 public:
  CliquerMaxClique();
  ~CliquerMaxClique();
  CliquerMaxClique(const CliquerMaxClique&) = delete;
  CliquerMaxClique& operator=(const CliquerMaxClique&) = delete;

  // Size of a maximum clique of `graph` restricted to `allowed`; its vertices (in `graph`'s
  // numbering, ascending) in clique().
  int Solve(const CliqueGraph& graph, const VertexSet& allowed);
  const std::vector<int>& clique() const { return clique_; }

 private:
  struct Impl;
  Impl* impl_;
  std::vector<int> clique_;
};

}  // namespace mocap::tracker
