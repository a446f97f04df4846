// The real mocap-c3d binary on real and written files: JSON keys of the batch-tool contract,
// the human-readable form, and errors for files that are not C3D.
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "services/formats/c3d.h"
#include "tests/util/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::formats {
namespace {

using mocap::testing::Binary;

// A directory of this test's own: the scratch directory is reused by the child-process runner.
std::filesystem::path OwnDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("mocap-c3d-tool-test-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::create_directories(dir);
  return dir;
}

// Runs mocap-c3d with `args`.
mocap::testing::RunResult Tool(const std::vector<std::string>& args) {
  return mocap::testing::Run(Binary("mocap-c3d"), args);
}

nlohmann::json InfoJson(const std::filesystem::path& file) {
  const auto result = Tool({"info", file.string(), "--json"});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return nlohmann::json::parse(result.out);
}

TEST(FormatsMocapC3dTool, JsonOfCmu0101) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject01/01_01.c3d");
  const auto j = InfoJson(path);
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items()) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  EXPECT_EQ(keys, (std::vector<std::string>{"analog_channels", "first_frame", "frames", "labels", "markers",
                                            "missing_fraction", "rate", "units"}));
  EXPECT_EQ(j["markers"], 42);
  EXPECT_EQ(j["labels"].size(), 42u);
  EXPECT_EQ(j["labels"][0], "LBWT");
  EXPECT_EQ(j["labels"][41], "RBAC-1");
  EXPECT_EQ(j["frames"], 2751);
  EXPECT_EQ(j["rate"], 120.0);
  EXPECT_EQ(j["first_frame"], 40);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_NEAR(j["missing_fraction"].get<double>(), 0.024, 0.0005);
  EXPECT_EQ(j["analog_channels"], 0);
}

TEST(FormatsMocapC3dTool, JsonOfAnalogAndDecFiles) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/btk_functional/FunctionalStatic.c3d");
  const auto j = InfoJson(path);
  EXPECT_EQ(j["markers"], 116);
  EXPECT_EQ(j["frames"], 655);
  EXPECT_EQ(j["analog_channels"], 36);
  EXPECT_EQ(j["first_frame"], 16);
  MOCAP_REQUIRE_REAL_DATA(optitrack, "other_systems/optitrack/mocap36.c3d");
  const auto result = Tool({"info", optitrack.string(), "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto o = nlohmann::json::parse(result.out);
  EXPECT_EQ(o["markers"], 36);
  EXPECT_EQ(o["frames"], 1380);
  EXPECT_NEAR(o["missing_fraction"].get<double>(), 0.17, 0.01);
  EXPECT_NE(result.err.find("warning: "), std::string::npos);  // the malformed LABELS is reported
}

TEST(FormatsMocapC3dTool, JsonOfAWrittenFileMatchesItsContent) {
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames(
      30, {Eigen::Vector3d(0.1, 0.2, 1.0), std::nullopt, Eigen::Vector3d(1, 1, 1)});
  MarkerC3dOptions options;
  options.first_frame = 7;
  const auto path = OwnDir("written") / "three.c3d";
  ASSERT_TRUE(WriteC3d(path, MakeMarkerC3d({"A", "B", "C"}, 240.0, frames, options)).ok());
  const auto j = InfoJson(path);
  EXPECT_EQ(j["markers"], 3);
  EXPECT_EQ(j["labels"], (std::vector<std::string>{"A", "B", "C"}));
  EXPECT_EQ(j["frames"], 30);
  EXPECT_EQ(j["rate"], 240.0);
  EXPECT_EQ(j["first_frame"], 7);
  EXPECT_NEAR(j["missing_fraction"].get<double>(), 1.0 / 3.0, 1e-12);
  std::filesystem::remove_all(path.parent_path());
}

TEST(FormatsMocapC3dTool, HumanReadableForm) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject01/01_01.c3d");
  const auto result = Tool({"info", path.string()});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  for (const char* needle : {"markers           42", "frames            2751 (22.925 s)", "first frame       40",
                             "rate              120 Hz", "units             mm", "missing           2.40 %",
                             "analog channels   0", "float, Intel processor", " RBAC-1"})
    EXPECT_NE(result.out.find(needle), std::string::npos) << needle << "\n" << result.out;
}

TEST(FormatsMocapC3dTool, NotAC3dFileFailsWithTheReason) {
  const auto path = OwnDir("not_c3d") / "notes.c3d";
  std::ofstream(path) << "this is not a c3d file\n";
  const auto result = Tool({"info", path.string(), "--json"});
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.err.find("notes.c3d"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("512-byte header"), std::string::npos) << result.err;
  const auto missing = Tool({"info", "no-such-file.c3d"});
  EXPECT_NE(missing.exit_code, 0);
  const auto no_command = Tool({});
  EXPECT_NE(no_command.exit_code, 0);
  std::filesystem::remove_all(path.parent_path());
}

}  // namespace
}  // namespace mocap::formats
