// Which protobuf message type each topic carries.
//
// The wire contract is exactly [topic, payload], with no type name on the wire, so tools that
// decode messages they were not compiled for (mocap-bus echo, recorders writing MCAP schemas, the
// web viewer bridge) look the type up here by topic pattern. `*` in a pattern matches any run of
// characters; the first registered pattern that matches wins. Built in:
//
//   cam.*.blobs -> mocap.v1.BlobFrame      cam.*.image -> mocap.v1.CameraImage
//   markers*    -> mocap.v1.MarkerFrame    pose.*      -> mocap.v1.SkeletonPose
//   status.*    -> mocap.v1.ServiceStatus
//
//   const google::protobuf::Descriptor* type = MessageTypeForTopic("cam.3.blobs");  // BlobFrame
//   RegisterTopicType("rigid.*", mocap::v1::Pose::descriptor());   // a module's own topic
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "services/base/status.h"

namespace mocap::runtime {

// The message type of `topic`, or nullptr when no pattern matches.
const google::protobuf::Descriptor* MessageTypeForTopic(std::string_view topic);

// Adds a pattern (checked before the built-in ones, so a module can refine them). Thread-safe.
void RegisterTopicType(std::string pattern, const google::protobuf::Descriptor* type);

// "pattern -> type" lines of every registered pattern, for error messages and --help.
std::vector<std::string> DescribeTopicTypes();

// True when `topic` matches `pattern` (`*` matches any run of characters, including none).
bool TopicMatches(std::string_view pattern, std::string_view topic);

// A fresh message of the topic's type, or NotFound naming the topic and the known patterns.
Result<std::unique_ptr<google::protobuf::Message>> NewMessageForTopic(std::string_view topic);

}  // namespace mocap::runtime
