// libFuzzer target: bvh bytes through CheckBvh (see fuzz_entries.h). Aborts on a broken promise.
#include <cstdio>
#include <cstdlib>

#include "tests/fuzz/fuzz_entries.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string problem = mocap::fuzz::CheckBvh(data, size);
  if (!problem.empty()) {
    std::fprintf(stderr, "bvh fuzz: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
