/* C bridge to libcliquer (see cliquer_shim.c). */
#ifndef MOCAP_SKELETON_TRACKER_CLIQUER_SHIM_H
#define MOCAP_SKELETON_TRACKER_CLIQUER_SHIM_H

#ifdef __cplusplus
extern "C" {
#endif

/* Size of a maximum clique of the graph on n vertices with row-major adjacency matrix
 * `adjacency` (n*n bytes, nonzero = edge); its vertices, ascending, into `clique` (n ints).
 * Not thread-safe: libcliquer keeps its search state in static variables. */
int MocapCliquerMaxClique(int n, const unsigned char* adjacency, int* clique);

#ifdef __cplusplus
}
#endif

#endif
