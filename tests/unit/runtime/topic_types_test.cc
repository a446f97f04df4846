#include "services/runtime/topic_types.h"

#include <gtest/gtest.h>

#include "mocap/v1/camera.pb.h"
#include "mocap/v1/geometry.pb.h"
#include "mocap/v1/markers.pb.h"
#include "mocap/v1/pose.pb.h"
#include "mocap/v1/status.pb.h"

namespace mocap::runtime {
namespace {

TEST(RuntimeTopicTypes, Glob) {
  EXPECT_TRUE(TopicMatches("cam.*.blobs", "cam.3.blobs"));
  EXPECT_TRUE(TopicMatches("cam.*.blobs", "cam.left.12.blobs"));
  EXPECT_FALSE(TopicMatches("cam.*.blobs", "cam.3.image"));
  EXPECT_TRUE(TopicMatches("*", ""));
  EXPECT_TRUE(TopicMatches("markers", "markers"));
  EXPECT_FALSE(TopicMatches("markers", "markers2"));
  EXPECT_TRUE(TopicMatches("a*b*c", "axxbyyc"));
  EXPECT_FALSE(TopicMatches("a*b*c", "axxbyy"));
}

TEST(RuntimeTopicTypes, BuiltInRegistry) {
  EXPECT_EQ(MessageTypeForTopic("cam.0.blobs"), mocap::v1::BlobFrame::descriptor());
  EXPECT_EQ(MessageTypeForTopic("cam.0.image"), mocap::v1::CameraImage::descriptor());
  EXPECT_EQ(MessageTypeForTopic("markers"), mocap::v1::MarkerFrame::descriptor());
  EXPECT_EQ(MessageTypeForTopic("pose.alice"), mocap::v1::SkeletonPose::descriptor());
  EXPECT_EQ(MessageTypeForTopic("status.tracker"), mocap::v1::ServiceStatus::descriptor());
  EXPECT_EQ(MessageTypeForTopic("weather"), nullptr);
  const auto unknown = NewMessageForTopic("weather");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("'weather'"), std::string::npos);
  EXPECT_NE(unknown.status().message().find("pose.*"), std::string::npos);
  auto made = NewMessageForTopic("pose.bob");
  ASSERT_TRUE(made.ok());
  EXPECT_EQ(made.value()->GetDescriptor()->full_name(), "mocap.v1.SkeletonPose");
}

TEST(RuntimeTopicTypes, RegisteredPatternsComeFirst) {
  RegisterTopicType("pose.rigid.*", mocap::v1::MarkerFrame::descriptor());
  EXPECT_EQ(MessageTypeForTopic("pose.rigid.wand"), mocap::v1::MarkerFrame::descriptor());
  EXPECT_EQ(MessageTypeForTopic("pose.alice"), mocap::v1::SkeletonPose::descriptor());
}

}  // namespace
}  // namespace mocap::runtime
