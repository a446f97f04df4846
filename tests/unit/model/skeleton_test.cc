#include "services/model/skeleton.h"

#include <gtest/gtest.h>

#include "tests/unit/model/test_skeletons.h"

namespace mocap::model {
namespace {

TEST(ModelSkeleton, IndexesBonesMarkersAndParameters) {
  auto s = Skeleton::FromProto(testing::PlanarArm());
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->bone_count(), 3);
  EXPECT_EQ(s->marker_count(), 2);
  EXPECT_EQ(s->bone(0).joint, v1::JOINT_TYPE_FREE);  // the root is always free
  EXPECT_EQ(s->bone(2).parent, 1);
  EXPECT_EQ(s->bone(1).children, std::vector<int>{2});
  EXPECT_EQ(s->bone(2).markers, std::vector<int>{1});
  EXPECT_EQ(s->parameter_count(), 6 + 3 + 1);
  EXPECT_EQ(s->bone(2).first_parameter, 9);
  EXPECT_EQ(s->FindBone("Lower"), 2);
  EXPECT_EQ(s->FindMarker("wrist"), 1);
  EXPECT_EQ(s->FindBone("Nope"), -1);
}

TEST(ModelSkeleton, ProtoRoundTrip) {
  auto s = Skeleton::FromProto(testing::PlanarArm());
  ASSERT_TRUE(s.ok());
  auto again = Skeleton::FromProto(s->ToProto());
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->ToProto().SerializeAsString(), s->ToProto().SerializeAsString());
}

struct BadModel {
  const char* what;
  void (*mutate)(v1::SkeletonModel*);
  const char* expected;
};

class ModelSkeletonErrors : public ::testing::TestWithParam<BadModel> {};

TEST_P(ModelSkeletonErrors, NameTheOffendingPart) {
  v1::SkeletonModel m = testing::PlanarArm();
  GetParam().mutate(&m);
  auto s = Skeleton::FromProto(m);
  ASSERT_FALSE(s.ok()) << GetParam().what;
  EXPECT_NE(s.status().message().find(GetParam().expected), std::string::npos)
      << s.status().message();
}

INSTANTIATE_TEST_SUITE_P(
    All, ModelSkeletonErrors,
    ::testing::Values(
        BadModel{"NoBones", [](v1::SkeletonModel* m) { m->clear_bones(); }, "no bones"},
        BadModel{"DuplicateBone", [](v1::SkeletonModel* m) { m->mutable_bones(2)->set_name("Upper"); },
                 "duplicate bone name"},
        BadModel{"UnknownParent",
                 [](v1::SkeletonModel* m) { m->mutable_bones(2)->set_parent("Forearm"); },
                 "parent 'Forearm'"},
        BadModel{"HingeWithoutAxis", [](v1::SkeletonModel* m) { m->mutable_bones(2)->clear_axes(); },
                 "needs 1 axes"},
        BadModel{"MarkerOnUnknownBone",
                 [](v1::SkeletonModel* m) { m->mutable_markers(0)->set_bone("Tail"); },
                 "unknown bone 'Tail'"},
        BadModel{"NanOffset",
                 [](v1::SkeletonModel* m) { m->mutable_markers(1)->mutable_offset()->set_y(NAN); },
                 "marker 1 'wrist': offset is not finite"},
        BadModel{"SecondRoot", [](v1::SkeletonModel* m) { m->mutable_bones(1)->clear_parent(); },
                 "only bones[0] may be the root"}),
    [](const ::testing::TestParamInfo<BadModel>& info) { return std::string(info.param.what); });

}  // namespace
}  // namespace mocap::model
