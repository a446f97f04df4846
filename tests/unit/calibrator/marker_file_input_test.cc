// The calibrator's input files: C3D and TRC read to the same unordered clouds in metres, and a
// TRC file it cannot place in time or space refused with the file named.
#include "calibrator/marker_file_input.h"

#include <gtest/gtest.h>

#include <fstream>

#include "calibrator/skeleton_calibrator.h"
#include "services/formats/c3d.h"
#include "services/formats/trc.h"
#include "tests/util/test_paths.h"

namespace mocap::calibrator {
namespace {

std::filesystem::path WriteText(const std::string& name, const std::string& text) {
  const std::filesystem::path path = testing::ScratchDir() / name;
  std::ofstream(path) << text;
  return path;
}

// Two markers over three frames, B missing in the second; `units` and `rate` as given.
std::string SmallTrc(const std::string& units, const std::string& rate) {
  return "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
         "OrigDataStartFrame\tOrigNumFrames\n" +
         rate + "\t" + rate + "\t3\t2\t" + units + "\t" + rate + "\t1\t3\n" +
         "Frame#\tTime\tA\t\t\tB\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
         "\n"
         "1\t0.00\t1\t2\t3\t4\t5\t6\n"
         "2\t0.01\t1.5\t2\t3\t\t\t\n"
         "3\t0.02\t2\t2\t3\t4\t5\t7\n";
}

TEST(MarkerFileInput, TrcCellsBecomeCloudsInMetresWithoutTheMissingOnes) {
  Result<PointCloudSequence> clouds =
      ReadPointClouds(WriteText("walk.TRC", SmallTrc("cm", "100")));  // any case of .trc
  ASSERT_TRUE(clouds.ok()) << clouds.status().message();
  EXPECT_EQ(clouds->source, "walk.TRC");
  EXPECT_DOUBLE_EQ(clouds->rate_hz, 100.0);
  EXPECT_EQ(clouds->declared_points, 2);
  ASSERT_EQ(clouds->frame_count(), 3);
  EXPECT_EQ(clouds->frames[0].size(), 2u);
  EXPECT_EQ(clouds->frames[1].size(), 1u);
  ASSERT_EQ(clouds->frames[2].size(), 2u);
  EXPECT_TRUE(clouds->frames[1][0].isApprox(Eigen::Vector3d(0.015, 0.02, 0.03)));
  EXPECT_TRUE(clouds->frames[2][1].isApprox(Eigen::Vector3d(0.04, 0.05, 0.07)));
}

TEST(MarkerFileInput, RefusesATrcWithoutARateOrWithAnUnknownUnit) {
  const auto inches = WriteText("inches.trc", SmallTrc("in", "100"));
  Result<PointCloudSequence> a = ReadPointClouds(inches);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find(inches.string()), std::string::npos) << a.status().message();
  EXPECT_NE(a.status().message().find("\"in\""), std::string::npos) << a.status().message();
  const auto still = WriteText("no_rate.trc", SmallTrc("mm", "0"));
  Result<PointCloudSequence> b = ReadPointClouds(still);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find(still.string()), std::string::npos) << b.status().message();
  EXPECT_NE(b.status().message().find("DataRate"), std::string::npos) << b.status().message();
}

TEST(MarkerFileInput, AFileThatIsNeitherNamesItself) {
  const auto path = WriteText("notes.c3d", "not a motion capture file\n");
  Result<PointCloudSequence> clouds = ReadPointClouds(path);
  ASSERT_FALSE(clouds.ok());
  // Named once: the command line prints the message as it is.
  const std::string& m = clouds.status().message();
  const size_t first = m.find(path.string());
  ASSERT_NE(first, std::string::npos) << m;
  EXPECT_EQ(m.find(path.string(), first + 1), std::string::npos) << m;
}

// CMU 85_12 written as TRC (5 decimals of a millimetre) gives the C3D file's clouds and the same
// calibrated skeleton.
TEST(MarkerFileInput, Cmu8512AsTrcCalibratesAsTheC3dFileDoes) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject85_gapfilled/85_12.c3d");
  Result<formats::C3dFile> c3d = formats::ReadC3d(path);
  ASSERT_TRUE(c3d.ok()) << c3d.status().message();
  const std::filesystem::path trc_path = testing::ScratchDir() / "85_12.trc";
  ASSERT_TRUE(formats::WriteTrc(trc_path, formats::TrcFromC3d(c3d.value())).ok());
  Result<PointCloudSequence> from_c3d = ReadPointClouds(path);
  Result<PointCloudSequence> from_trc = ReadPointClouds(trc_path);
  ASSERT_TRUE(from_c3d.ok()) << from_c3d.status().message();
  ASSERT_TRUE(from_trc.ok()) << from_trc.status().message();
  EXPECT_DOUBLE_EQ(from_trc->rate_hz, from_c3d->rate_hz);
  ASSERT_EQ(from_trc->frame_count(), from_c3d->frame_count());
  double worst = 0;
  for (int f = 0; f < from_c3d->frame_count(); ++f) {
    ASSERT_EQ(from_trc->frames[f].size(), from_c3d->frames[f].size()) << "frame " << f;
    for (size_t i = 0; i < from_c3d->frames[f].size(); ++i)
      worst = std::max(worst, (from_trc->frames[f][i] - from_c3d->frames[f][i]).norm());
  }
  EXPECT_LT(worst, 1e-7);
  Result<SkeletonCalibration> a = CalibrateSkeleton(from_c3d.value(), {});
  Result<SkeletonCalibration> b = CalibrateSkeleton(from_trc.value(), {});
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_TRUE(b.ok()) << b.status().message();
  ASSERT_EQ(b->skeleton.bone_count(), a->skeleton.bone_count());
  EXPECT_EQ(b->skeleton.marker_count(), a->skeleton.marker_count());
  for (int i = 0; i < a->skeleton.bone_count(); ++i) {
    EXPECT_EQ(b->skeleton.bone(i).name, a->skeleton.bone(i).name);
    EXPECT_NEAR(b->skeleton.bone(i).rest_offset.norm(), a->skeleton.bone(i).rest_offset.norm(),
                1e-4)
        << a->skeleton.bone(i).name;
  }
}

// MOTEK's reference T-pose of the 41-marker set (30 Hz): nothing moves, so no skeleton.
TEST(MarkerFileInput, MotekTPoseTrcIsRefusedForWantOfMotion) {
  MOCAP_REQUIRE_REAL_DATA(path, "trc/btk_MOTEK_41marker/T.trc");
  Result<PointCloudSequence> clouds = ReadPointClouds(path);
  ASSERT_TRUE(clouds.ok()) << clouds.status().message();
  EXPECT_DOUBLE_EQ(clouds->rate_hz, 30.0);
  EXPECT_EQ(clouds->declared_points, 41);
  Result<SkeletonCalibration> c = CalibrateSkeleton(clouds.value(), {});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("T.trc"), std::string::npos) << c.status().message();
  EXPECT_NE(c.status().message().find("no motion"), std::string::npos) << c.status().message();
}

}  // namespace
}  // namespace mocap::calibrator
