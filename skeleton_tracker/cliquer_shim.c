/* C bridge to libcliquer, whose headers do not compile as C++ (they use `new` as a name and rely
 * on implicit void* conversions). One call: the maximum clique of a graph given as an adjacency
 * matrix. */
#include <cliquer/cliquer.h>

#include "skeleton_tracker/cliquer_shim.h"

int MocapCliquerMaxClique(int n, const unsigned char* adjacency, int* clique) {
  if (n <= 0) return 0;
  graph_t* g = graph_new(n);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      if (adjacency[a * n + b]) GRAPH_ADD_EDGE(g, a, b);
  clique_options options = {0};
  /* Cliquer's own default for unweighted graphs, without its progress printing. */
  options.reorder_function = reorder_by_greedy_coloring;
  set_t s = clique_unweighted_find_single(g, 0, 0, FALSE, &options);
  int size = 0;
  if (s != NULL) {
    for (int a = 0; a < n; ++a)
      if (SET_CONTAINS(s, a)) clique[size++] = a;
    set_free(s);
  }
  graph_free(g);
  return size;
}
