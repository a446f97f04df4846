// Where tests find the real recordings, the built executables and a scratch directory.
#pragma once

#include <filesystem>
#include <string>

namespace mocap::testing {

// The directory of real recordings (MOCAP_DATA_DIR); empty when it is not there.
std::filesystem::path DataDir();

// A file under DataDir(); the calling test is skipped with a message naming the file when the
// recordings are absent, and fails when the directory is there but the file is not.
// Use as: auto path = RealData("cmu/subject01/01_01.c3d"); if (path.empty()) return;
std::filesystem::path RealData(const std::string& relative);

// An executable in build/bin (MOCAP_BIN_DIR).
std::filesystem::path Binary(const std::string& name);

// The calling test's scratch directory: empty at its first call in a test, the same directory at
// later calls in that test, removed when the test process exits (unless MOCAP_KEEP_SCRATCH is set).
std::filesystem::path ScratchDir();

}  // namespace mocap::testing

// Skips the current test when the recordings are absent.
#define MOCAP_REQUIRE_REAL_DATA(var, relative)          \
  const auto var = ::mocap::testing::RealData(relative); \
  if (var.empty()) GTEST_SKIP() << "real recordings absent: " << (relative)
