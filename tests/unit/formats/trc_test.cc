// TRC: the real MOTEK files read (41 markers), and write → read → write is exact.
#include <gtest/gtest.h>

#include "services/formats/trc.h"
#include "tests/util/test_paths.h"

namespace mocap::formats {
namespace {

TEST(FormatsTrc, ReadsTheReferenceTPose) {
  MOCAP_REQUIRE_REAL_DATA(path, "trc/btk_MOTEK_41marker/T.trc");
  auto trc = ReadTrc(path);
  ASSERT_TRUE(trc.ok()) << trc.status().message();
  EXPECT_EQ(trc->marker_count(), 41);
  EXPECT_EQ(trc->frame_count(), 89);
  EXPECT_EQ(trc->labels.front(), "RFHD");
  EXPECT_EQ(trc->data_rate_hz, 30.0);
  EXPECT_EQ(trc->units, "mm");
  EXPECT_EQ(trc->frame_numbers.front(), 1);
  EXPECT_EQ(trc->times_s.front(), 0.0);
  ASSERT_TRUE(trc->Position(0, 0).has_value());
  EXPECT_NEAR(trc->Position(0, 0)->x(), -336.42437, 1e-9);
  EXPECT_NEAR(trc->Position(0, 0)->y(), 1639.63722, 1e-9);  // this file is Y up: head height
  EXPECT_NEAR(trc->Position(0, 0)->z(), -22.06800, 1e-9);
}

TEST(FormatsTrc, RealFilesSurviveARoundTrip) {
  for (const char* relative : {"trc/btk_MOTEK_41marker/T.trc", "trc/btk_MOTEK_41marker/ballet_reduced.trc"}) {
    MOCAP_REQUIRE_REAL_DATA(path, relative);
    auto trc = ReadTrc(path);
    ASSERT_TRUE(trc.ok()) << trc.status().message();
    EXPECT_EQ(trc->marker_count(), 41) << relative;
    auto text = SerializeTrc(trc.value());
    ASSERT_TRUE(text.ok()) << text.status().message();
    auto again = ParseTrc(text.value(), "again");
    ASSERT_TRUE(again.ok()) << again.status().message();
    EXPECT_EQ(again->labels, trc->labels);
    EXPECT_EQ(again->frame_numbers, trc->frame_numbers);
    ASSERT_EQ(again->positions.size(), trc->positions.size());
    for (size_t i = 0; i < trc->positions.size(); ++i) {
      ASSERT_EQ(again->positions[i].has_value(), trc->positions[i].has_value());
      if (trc->positions[i]) {
        ASSERT_EQ(*again->positions[i], *trc->positions[i]) << i;  // 5 decimals in, 5 out
      }
    }
    EXPECT_EQ(SerializeTrc(again.value()).value(), text.value());
  }
  MOCAP_REQUIRE_REAL_DATA(ballet, "trc/btk_MOTEK_41marker/ballet_reduced.trc");
  EXPECT_EQ(ReadTrc(ballet)->frame_count(), 100);
}

TEST(FormatsTrc, FromC3dKeepsMissingSamplesEmpty) {
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames = {
      {Eigen::Vector3d(0.1, 0.2, 0.3), std::nullopt}, {Eigen::Vector3d(0.1, 0.2, 0.4), Eigen::Vector3d(1, 2, 3)}};
  const TrcFile trc = TrcFromC3d(MakeMarkerC3d({"LASI", "RASI"}, 120.0, frames));
  auto text = SerializeTrc(trc);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->rfind("PathFileType\t4\t(X/Y/Z)\t", 0), 0u);
  EXPECT_NE(text->find("Frame#\tTime\tLASI\t\t\tRASI\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"), std::string::npos) << text.value();
  EXPECT_NE(text->find("\n1\t0.00000\t100.00000\t200.00000\t300.00000\t\t\t\n"), std::string::npos) << text.value();
  auto back = ParseTrc(text.value());
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_FALSE(back->Position(0, 1).has_value());
  EXPECT_NEAR(back->Position(1, 1)->z(), 3000.0, 1e-3);
  EXPECT_NEAR(back->times_s[1], 1.0 / 120, 1e-5);
  EXPECT_EQ(back->data_rate_hz, 120.0);
  TrcFile big = trc;
  big.positions[0] = Eigen::Vector3d(1e200, -3e150, 2);
  auto big_back = ParseTrc(SerializeTrc(big).value());
  ASSERT_TRUE(big_back.ok());
  EXPECT_EQ(big_back->Position(0, 0)->x(), 1e200);
  EXPECT_EQ(big_back->Position(0, 0)->y(), -3e150);
}

TEST(FormatsTrc, BadTextNamesTheLine) {
  EXPECT_NE(ParseTrc("hello\n", "x.trc").status().message().find("x.trc"), std::string::npos);
  const std::string header =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "100\t100\t1\t1\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n";
  EXPECT_TRUE(ParseTrc(header + "1\t0\t1\t2\t3\n").ok());
  const auto bad = ParseTrc(header + "1\t0\t1\tabc\t3\n", "x.trc");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("x.trc: line 7: marker A: column 4 'abc'"), std::string::npos)
      << bad.status().message();
  const auto mismatch = ParseTrc(
      "PathFileType\t4\nDataRate\tNumMarkers\n100\t2\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n", "y.trc");
  EXPECT_FALSE(mismatch.ok());
}

}  // namespace
}  // namespace mocap::formats
