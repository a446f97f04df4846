// `mocap-calibrator skeleton --live`: the gym motion recorded from the `markers` topic of a real
// `mocap-sim --live` process over loopback, then calibrated like a file.
#include <gtest/gtest.h>

#include <regex>

#include "services/model/skeleton_io.h"
#include "tests/integration/tracker_test_support.h"

namespace mocap::testing {
namespace {

TEST(CalibratorLive, CalibratesTheGymMotionRecordedFromTheBus) {
  // The studio waits for the calibrator, then plays its whole 20 s gym motion (T-pose first) at
  // twice real time, stamped with the wall clock as a camera would: 10 s at 240 Hz. The
  // recording asks for 12 s and ends when the studio falls silent. Seed 2 is a take the
  // calibrator also calibrates from its file (`mocap-sim gym --seed 2 --out DIR`); the accuracy
  // of calibration is measured on files, where the truth is at hand.
  const std::string bus = UnusedEndpoint();
  const std::filesystem::path dir = ScratchDir() / "calibrator_live";
  std::filesystem::create_directories(dir);
  ChildProcess calibrator(Binary("mocap-calibrator"),
                          {"skeleton", "--live", bus, "--seconds", "12", "-o",
                           (dir / "live.skeleton.json").string(), "--report",
                           (dir / "report.json").string()});
  ASSERT_TRUE(calibrator.WaitForOutput("recording", std::chrono::seconds(10)))
      << calibrator.Stderr();
  ChildProcess sim(Binary("mocap-sim"), {"gym", "--live", "--speed", "2", "--seed", "2",
                                         "--wait-subscriber", "30", "--bus-pub", bus,
                                         "--control", "none"});
  const std::optional<int> exit_code = calibrator.Wait(std::chrono::seconds(120));
  const std::string err = calibrator.Stderr();
  ASSERT_TRUE(exit_code.has_value()) << err;
  ASSERT_EQ(*exit_code, 0) << err;
  // The recording: every frame the studio numbered accounted for, at 2 x 120 Hz.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(err, m,
                                std::regex(R"((\d+) frames received, (\d+) missing, ([\d.]+) Hz)")))
      << err;
  const int received = std::stoi(m[1]), missing = std::stoi(m[2]);
  EXPECT_NEAR(std::stod(m[3]), 240.0, 2.4);
  EXPECT_EQ(received + missing, 20 * 120);
  EXPECT_LE(missing, received / 20) << "more than 5 % of the frames lost on loopback";
  EXPECT_NE(err.find("fell silent"), std::string::npos) << err;
  Result<model::Skeleton> skeleton = model::ReadSkeleton(dir / "live.skeleton.json");
  ASSERT_TRUE(skeleton.ok()) << skeleton.status().message();
  // The studio's actor wears the 41-marker set; a skeleton with its bones joined came out.
  EXPECT_GE(skeleton->bone_count(), 5);
  EXPECT_GE(skeleton->marker_count(), 30);
  EXPECT_TRUE(std::filesystem::exists(dir / "report.json"));
}

TEST(CalibratorLive, NamesTheEndpointWhenNothingIsPublished) {
  const std::string nobody = UnusedEndpoint();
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
