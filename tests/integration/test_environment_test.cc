// CTest hands every test the whole environment of mocap_add_test (cmake/mocap.cmake), not just
// its first variable: the recordings, the executables and the source tree.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

namespace {

std::string Env(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

TEST(TestEnvironment, EveryVariableOfMocapAddTestReachesTheTest) {
  namespace fs = std::filesystem;
  const std::string data = Env("MOCAP_DATA_DIR"), bin = Env("MOCAP_BIN_DIR"), source = Env("MOCAP_SOURCE_DIR");
  std::cout << "MOCAP_DATA_DIR=" << data << "\nMOCAP_BIN_DIR=" << bin << "\nMOCAP_SOURCE_DIR=" << source << "\n";
  EXPECT_FALSE(data.empty()) << "MOCAP_DATA_DIR not set";
  ASSERT_FALSE(bin.empty()) << "MOCAP_BIN_DIR not set";
  ASSERT_FALSE(source.empty()) << "MOCAP_SOURCE_DIR not set";
  EXPECT_TRUE(fs::is_directory(bin)) << bin;
  EXPECT_TRUE(fs::exists(fs::path(source) / "cmake" / "mocap.cmake")) << source;
  // The tests run from the repo root.
  EXPECT_TRUE(fs::equivalent(fs::current_path(), source)) << fs::current_path();
}

}  // namespace
