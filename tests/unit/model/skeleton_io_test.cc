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
