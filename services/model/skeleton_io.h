// Reading and writing `*.skeleton.json`: a mocap.v1.SkeletonModel in protobuf's JSON mapping, so
// the file and the bus speak one schema. Also the generic helpers for any message as JSON
// (rig.json uses them too).
#pragma once

#include <filesystem>
#include <string>

#include <google/protobuf/message.h>

#include "services/base/status.h"
#include "services/model/skeleton.h"

namespace mocap::model {

// Parses `path` into `message`; unknown fields are an error (a typo must not pass silently).
Status ReadJsonMessage(const std::filesystem::path& path, google::protobuf::Message* message);
// Writes `message` as indented JSON with every field, even the defaults.
Status WriteJsonMessage(const std::filesystem::path& path, const google::protobuf::Message& message);

// Reads and validates a skeleton file. The skeleton's name is the file name without
// `.skeleton.json` when the file names none.
Result<Skeleton> ReadSkeleton(const std::filesystem::path& path);
Status WriteSkeleton(const std::filesystem::path& path, const Skeleton& skeleton);

// "walk/actor1.skeleton.json" -> "actor1".
std::string SkeletonNameFromPath(const std::filesystem::path& path);

}  // namespace mocap::model
