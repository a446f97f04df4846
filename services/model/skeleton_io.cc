#include "services/model/skeleton_io.h"

#include <google/protobuf/util/json_util.h>

#include <fstream>
#include <sstream>

namespace mocap::model {

Status ReadJsonMessage(const std::filesystem::path& path, google::protobuf::Message* message) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(text.str(), message, options);
  if (!status.ok())
    return InvalidArgument(path.string() + ": not a valid " + message->GetTypeName() +
                           " in JSON: " + std::string(status.message()));
  return Status::Ok();
}

Status WriteJsonMessage(const std::filesystem::path& path,
                        const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string text;
  const auto status = google::protobuf::util::MessageToJsonString(message, &text, options);
  if (!status.ok()) return Internal(path.string() + ": " + std::string(status.message()));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Unavailable(path.string() + ": cannot write");
  out << text;
  out.close();
  if (!out) return Unavailable(path.string() + ": write failed");
  return Status::Ok();
}

std::string SkeletonNameFromPath(const std::filesystem::path& path) {
  std::string name = path.filename().string();
  const std::string suffix = ".skeleton.json";
  if (name.size() > suffix.size() && name.ends_with(suffix))
    return name.substr(0, name.size() - suffix.size());
  return path.stem().string();
}

Result<Skeleton> ReadSkeleton(const std::filesystem::path& path) {
  v1::SkeletonModel model;
  if (Status s = ReadJsonMessage(path, &model); !s.ok()) return s;
  if (model.name().empty()) model.set_name(SkeletonNameFromPath(path));
  Result<Skeleton> skeleton = Skeleton::FromProto(model);
  if (!skeleton.ok()) return skeleton.status().WithContext(path.string());
  return skeleton;
}

Status WriteSkeleton(const std::filesystem::path& path, const Skeleton& skeleton) {
  return WriteJsonMessage(path, skeleton.ToProto());
}

}  // namespace mocap::model
