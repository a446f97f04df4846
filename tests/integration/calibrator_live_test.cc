// `mocap-calibrator skeleton --live`: the gym motion recorded from the `markers` topic of a real
// `mocap-sim --live` process over loopback, then calibrated like a file.
#include <gtest/gtest.h>

#include <regex>

#include "services/model/skeleton_io.h"
#include "tests/integration/tracker_test_support.h"

namespace mocap::testing {
namespace {

TEST(CalibratorLive, CalibratesTheGymMotionRecordedFromTheBus) {
  // Four times real time: the studio's whole 20 s gym motion in 5 s of recording, stamped (as a
  // camera would) with the wall clock, so at 480 Hz.
  StartedService sim = StartService(
      "mocap-sim", {"gym", "--live", "--speed", "4", "--loop", "--seed", "3", "--bus-pub",
                    "tcp://127.0.0.1:*", "--control", "none"});
  ASSERT_FALSE(sim.bus.empty());
  const std::filesystem::path dir = ScratchDir() / "calibrator_live";
  std::filesystem::create_directories(dir);
  const RunResult r = mocap::testing::Run(Binary("mocap-calibrator"),
                          {"skeleton", "--live", sim.bus, "--seconds", "5", "-o",
                           (dir / "live.skeleton.json").string(), "--report",
                           (dir / "report.json").string()},
                          std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The recording: 5 s at 4 x 120 Hz, every frame numbered by the studio accounted for.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m,
                                std::regex(R"((\d+) frames received, (\d+) missing, ([\d.]+) Hz)")))
      << r.err;
  const int received = std::stoi(m[1]), missing = std::stoi(m[2]);
  EXPECT_NEAR(std::stod(m[3]), 480.0, 4.8);
  EXPECT_NEAR(received + missing, 5 * 480, 48);
  EXPECT_LE(missing, received / 20) << "more than 5 % of the frames lost on loopback";
  Result<model::Skeleton> skeleton = model::ReadSkeleton(dir / "live.skeleton.json");
  ASSERT_TRUE(skeleton.ok()) << skeleton.status().message();
  // The studio's actor wears the 41-marker set; a skeleton with its bones joined came out (the
  // accuracy of calibration is measured on files, where the truth is at hand).
  EXPECT_GE(skeleton->bone_count(), 5);
  EXPECT_GE(skeleton->marker_count(), 30);
  EXPECT_TRUE(std::filesystem::exists(dir / "report.json"));
}

TEST(CalibratorLive, NamesTheEndpointWhenNothingIsPublished) {
  const std::string nobody = FreeLoopbackEndpoint();
  const RunResult r = mocap::testing::Run(Binary("mocap-calibrator"),
                          {"skeleton", "--live", nobody, "--seconds", "1", "-o",
                           (ScratchDir() / "never.skeleton.json").string()},
                          std::chrono::seconds(60));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(nobody), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no frame"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(ScratchDir() / "never.skeleton.json"));
}

TEST(CalibratorLive, AsksForFilesOrTheLiveTopic) {
  const RunResult r = mocap::testing::Run(Binary("mocap-calibrator"),
                          {"skeleton", "-o", (ScratchDir() / "none.skeleton.json").string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--live"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace mocap::testing
