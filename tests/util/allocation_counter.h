// Counts every allocation of a test binary, so that a test can show that a hot path (tracking a
// frame) allocates nothing once its buffers have met input as large. The global operator new and
// delete are replaced here: include this header in exactly one file of a test binary. (The
// replacement pairs malloc with free, which GCC cannot see through once inlined.)
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace mocap::testing {
inline std::atomic<int64_t> allocations{0};
}  // namespace mocap::testing

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  ++mocap::testing::allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
