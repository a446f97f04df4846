#include "services/model/skeleton_io.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/unit/model/test_skeletons.h"
#include "tests/util/test_paths.h"

namespace mocap::model {
namespace {

TEST(ModelSkeletonIo, WriteReadRoundTrip) {
  const auto dir = mocap::testing::ScratchDir();
  const Skeleton s = Skeleton::FromProto(testing::PlanarArm()).value();
  ASSERT_TRUE(WriteSkeleton(dir / "arm.skeleton.json", s).ok());
  auto back = ReadSkeleton(dir / "arm.skeleton.json");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->ToProto().SerializeAsString(), s.ToProto().SerializeAsString());
}

// The calibrator's non-rigidity measures travel through the file; a file without them (older
// skeletons, the simulator's) reads them as 0, unknown.
TEST(ModelSkeletonIo, SpreadsRoundTripAndDefaultToUnknown) {
  const auto dir = mocap::testing::ScratchDir();
  Skeleton s = Skeleton::FromProto(testing::PlanarArm()).value();
  EXPECT_EQ(s.bone(1).fit_rms_m, 0);
  EXPECT_EQ(s.marker(0).spread_m, 0);
  s.set_bone_fit_rms(1, 0.0125);
  s.set_marker_spread(0, 0.0031);
  s.set_marker_spread(1, -1);  // not a spread: unknown
  ASSERT_TRUE(WriteSkeleton(dir / "arm.skeleton.json", s).ok());
  auto back = ReadSkeleton(dir / "arm.skeleton.json");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_DOUBLE_EQ(back->bone(1).fit_rms_m, 0.0125);
  EXPECT_DOUBLE_EQ(back->marker(0).spread_m, 0.0031);
  EXPECT_EQ(back->marker(1).spread_m, 0);

  v1::SkeletonModel bad = testing::PlanarArm();
  bad.mutable_markers(0)->set_spread_m(-0.01);
  auto refused = Skeleton::FromProto(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("spread_m"), std::string::npos);
  EXPECT_NE(refused.status().message().find(bad.markers(0).name()), std::string::npos);
}

TEST(ModelSkeletonIo, NameComesFromTheFileWhenAbsent) {
  const auto dir = mocap::testing::ScratchDir();
  v1::SkeletonModel m = testing::PlanarArm();
  m.clear_name();
  ASSERT_TRUE(WriteJsonMessage(dir / "actor7.skeleton.json", m).ok());
  auto back = ReadSkeleton(dir / "actor7.skeleton.json");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->name(), "actor7");
  EXPECT_EQ(SkeletonNameFromPath("a/b/walk.skeleton.json"), "walk");
}

TEST(ModelSkeletonIo, BadFilesNameTheFileAndTheProblem) {
  const auto dir = mocap::testing::ScratchDir();
  auto missing = ReadSkeleton(dir / "none.skeleton.json");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  {
    std::ofstream(dir / "typo.skeleton.json") << R"({"name": "x", "bonez": []})";
  }
  auto typo = ReadSkeleton(dir / "typo.skeleton.json");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.status().message().find("typo.skeleton.json"), std::string::npos);
  {
    std::ofstream(dir / "cut.skeleton.json") << R"({"name": "x", "bones": [{"name": )";
  }
  EXPECT_FALSE(ReadSkeleton(dir / "cut.skeleton.json").ok());
  {
    std::ofstream(dir / "orphan.skeleton.json")
        << R"({"bones": [{"name": "a"}, {"name": "b", "parent": "c"}]})";
  }
  auto orphan = ReadSkeleton(dir / "orphan.skeleton.json");
  ASSERT_FALSE(orphan.ok());
  EXPECT_NE(orphan.status().message().find("parent 'c'"), std::string::npos);
}

}  // namespace
}  // namespace mocap::model
