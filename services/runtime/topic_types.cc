#include "services/runtime/topic_types.h"

#include <mutex>

#include "mocap/v1/camera.pb.h"
#include "mocap/v1/markers.pb.h"
#include "mocap/v1/pose.pb.h"
#include "mocap/v1/status.pb.h"

namespace mocap::runtime {

namespace {

struct Entry {
  std::string pattern;
  const google::protobuf::Descriptor* type;
};

struct Registry {
  std::mutex mutex;
  std::vector<Entry> entries;
  Registry() {
    entries = {
        {"cam.*.blobs", mocap::v1::BlobFrame::descriptor()},
        {"cam.*.image", mocap::v1::CameraImage::descriptor()},
        {"markers*", mocap::v1::MarkerFrame::descriptor()},
        {"pose.*", mocap::v1::SkeletonPose::descriptor()},
        {"status.*", mocap::v1::ServiceStatus::descriptor()},
    };
  }
};

Registry& TheRegistry() {
  static Registry* registry = new Registry();
  return *registry;
}

}  // namespace

bool TopicMatches(std::string_view pattern, std::string_view topic) {
  // Iterative glob with backtracking to the last '*'.
  size_t p = 0, t = 0, star = std::string_view::npos, resume = 0;
  while (t < topic.size()) {
    if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = t;
    } else if (p < pattern.size() && pattern[p] == topic[t]) {
      ++p;
      ++t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

const google::protobuf::Descriptor* MessageTypeForTopic(std::string_view topic) {
  Registry& r = TheRegistry();
  std::lock_guard lock(r.mutex);
  for (const Entry& e : r.entries)
    if (TopicMatches(e.pattern, topic)) return e.type;
  return nullptr;
}

void RegisterTopicType(std::string pattern, const google::protobuf::Descriptor* type) {
  Registry& r = TheRegistry();
  std::lock_guard lock(r.mutex);
  r.entries.insert(r.entries.begin(), Entry{std::move(pattern), type});
}

std::vector<std::string> DescribeTopicTypes() {
  Registry& r = TheRegistry();
  std::lock_guard lock(r.mutex);
  std::vector<std::string> lines;
  for (const Entry& e : r.entries) lines.push_back(e.pattern + " -> " + e.type->full_name());
  return lines;
}

Result<std::unique_ptr<google::protobuf::Message>> NewMessageForTopic(std::string_view topic) {
  const google::protobuf::Descriptor* type = MessageTypeForTopic(topic);
  if (type == nullptr) {
    std::string known;
    for (const std::string& line : DescribeTopicTypes()) known += (known.empty() ? "" : "; ") + line;
    return NotFound("no message type registered for topic '" + std::string(topic) +
                    "' (known: " + known + ")");
  }
  const google::protobuf::Message* prototype =
      google::protobuf::MessageFactory::generated_factory()->GetPrototype(type);
  return std::unique_ptr<google::protobuf::Message>(prototype->New());
}

}  // namespace mocap::runtime
