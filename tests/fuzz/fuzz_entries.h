// The entry functions of the file-format fuzz targets. Each takes arbitrary bytes, runs them
// through a parser and, when the parser accepts them, checks what a good parse promises: the
// result is self-consistent, it can be written, and writing what was read a second time gives
// the same bytes. A returned non-empty string names the broken promise; the fuzzers abort on it,
// the regression test (fuzz_regression_test.cc) fails on it. A crash is a crash in both.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace mocap::fuzz {

std::string CheckC3d(const uint8_t* data, size_t size);
std::string CheckTrc(const uint8_t* data, size_t size);
std::string CheckBvh(const uint8_t* data, size_t size);

}  // namespace mocap::fuzz
