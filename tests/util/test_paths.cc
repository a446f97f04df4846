#include "tests/util/test_paths.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <vector>

namespace mocap::testing {
namespace fs = std::filesystem;

namespace {
std::string Env(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

// Removes the scratch directories when the test binary exits.
struct ScratchRegistry {
  std::vector<fs::path> dirs;
  ~ScratchRegistry() {
    if (!Env("MOCAP_KEEP_SCRATCH").empty()) return;
    std::error_code ignored;
    for (const auto& d : dirs) fs::remove_all(d, ignored);
  }
};
ScratchRegistry& Registry() {
  static ScratchRegistry registry;
  return registry;
}
}  // namespace

fs::path DataDir() {
  fs::path dir = Env("MOCAP_DATA_DIR");
  if (dir.empty() || !fs::is_directory(dir)) return {};
  return dir;
}

fs::path RealData(const std::string& relative) {
  const fs::path dir = DataDir();
  if (dir.empty()) return {};
  const fs::path path = dir / relative;
  EXPECT_TRUE(fs::exists(path)) << "recording missing from " << dir << ": " << relative;
  return path;
}

fs::path Binary(const std::string& name) {
  fs::path dir = Env("MOCAP_BIN_DIR");
  if (dir.empty()) dir = "build/bin";
  return dir / name;
}

fs::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "mocap";
  for (char& c : name)
    if (c == '/') c = '_';
  fs::path dir = fs::temp_directory_path() /
                 ("mocap-test-" + std::to_string(::getpid()) + "-" + name);
  for (const auto& known : Registry().dirs)
    if (known == dir) return dir;  // the same test asks again: keep what it wrote
  fs::remove_all(dir);
  fs::create_directories(dir);
  Registry().dirs.push_back(dir);
  return dir;
}

}  // namespace mocap::testing
