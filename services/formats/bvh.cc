// BVH text: a recursive writer of the hierarchy, a token parser that keeps line numbers, and
// the ZXY Euler conversions.
#include "services/formats/bvh.h"
#include "services/formats/text_file.h"

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace mocap::formats {
namespace {

constexpr double kDegrees = 180.0 / M_PI;

std::optional<BvhChannel> ChannelFromName(std::string_view name) {
  for (BvhChannel c : {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition,
                       BvhChannel::kXrotation, BvhChannel::kYrotation, BvhChannel::kZrotation})
    if (name == BvhChannelName(c)) return c;
  return std::nullopt;
}

std::string Number(double v) {
  char buffer[512];  // %.6f of the largest double takes 316 characters
  std::snprintf(buffer, sizeof buffer, "%.6f", v);
  return buffer;
}

std::string Vector(const Eigen::Vector3d& v) { return Number(v.x()) + " " + Number(v.y()) + " " + Number(v.z()); }

// The joints' children, each list in index order.
std::vector<std::vector<int>> Children(const BvhFile& bvh) {
  std::vector<std::vector<int>> children(bvh.joints.size());
  for (size_t j = 0; j < bvh.joints.size(); ++j)
    if (bvh.joints[j].parent >= 0) children[bvh.joints[j].parent].push_back(static_cast<int>(j));
  return children;
}

Status ValidateHierarchy(const BvhFile& bvh) {
  if (bvh.joints.empty()) return InvalidArgument("BVH: no joints");
  if (bvh.joints[0].parent != -1) return InvalidArgument("BVH: joint 0 must be the root");
  for (size_t j = 1; j < bvh.joints.size(); ++j) {
    const int parent = bvh.joints[j].parent;
    if (parent < 0 || parent >= static_cast<int>(j))
      return InvalidArgument("BVH: joint " + bvh.joints[j].name + " has parent " + std::to_string(parent) +
                             "; parents must come first and only joint 0 is a root");
  }
  // Depth-first order: walking the tree from the root visits 0, 1, 2 ...
  const auto children = Children(bvh);
  std::vector<int> stack = {0}, order;
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    for (auto it = children[j].rbegin(); it != children[j].rend(); ++it) stack.push_back(*it);
  }
  for (size_t i = 0; i < order.size(); ++i)
    if (order[i] != static_cast<int>(i))
      return InvalidArgument("BVH: joints are not in depth-first order (joint " + bvh.joints[order[i]].name +
                             " comes at index " + std::to_string(order[i]) + ", the walk reaches it " +
                             std::to_string(i) + "th)");
  for (const auto& joint : bvh.joints)
    if (joint.name.empty() || joint.name.find_first_of(" \t\r\n{}") != std::string::npos)
      return InvalidArgument("BVH: joint name '" + joint.name + "' is empty or holds blanks or braces");
  return Status::Ok();
}

void WriteJoint(const BvhFile& bvh, const std::vector<std::vector<int>>& children, int j, int depth,
                std::string* out) {
  const BvhJoint& joint = bvh.joints[j];
  const std::string indent(depth, '\t');
  *out += indent + (j == 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + indent + "{\n";
  *out += indent + "\tOFFSET " + Vector(joint.offset) + "\n";
  *out += indent + "\tCHANNELS " + std::to_string(joint.channels.size());
  for (BvhChannel c : joint.channels) *out += std::string(" ") + BvhChannelName(c);
  *out += "\n";
  for (int child : children[j]) WriteJoint(bvh, children, child, depth + 1, out);
  if (joint.end_site || children[j].empty()) {
    const Eigen::Vector3d end = joint.end_site.value_or(Eigen::Vector3d::Zero());
    *out += indent + "\tEnd Site\n" + indent + "\t{\n" + indent + "\t\tOFFSET " + Vector(end) + "\n" + indent + "\t}\n";
  }
  *out += indent + "}\n";
}

// Whitespace-separated tokens with the line each is on.
class Tokens {
 public:
  Tokens(std::string_view text, std::string source) : text_(text), source_(std::move(source)) {}
  bool Next(std::string_view* token) {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    *token = text_.substr(start, pos_ - start);
    return true;
  }
  Status Error(const std::string& what) const {
    return DataLoss(source_ + ": line " + std::to_string(line_) + ": " + what);
  }
  Status Expect(std::string_view expected) {
    std::string_view token;
    if (!Next(&token)) return Error("expected '" + std::string(expected) + "', found the end of the file");
    if (token != expected) return Error("expected '" + std::string(expected) + "', found '" + std::string(token) + "'");
    return Status::Ok();
  }
  Status Number(double* value) {
    std::string_view token;
    if (!Next(&token)) return Error("expected a number, found the end of the file");
    const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), *value);
    if (error != std::errc() || end != token.data() + token.size() || !std::isfinite(*value))
      return Error("expected a number, found '" + std::string(token) + "'");
    return Status::Ok();
  }

 private:
  std::string_view text_;
  std::string source_;
  size_t pos_ = 0;
  int line_ = 1;
};

Status ParseVector(Tokens& t, Eigen::Vector3d* v) {
  for (int k = 0; k < 3; ++k)
    if (Status s = t.Number(&(*v)[k]); !s.ok()) return s;
  return Status::Ok();
}

// After "ROOT name" or "JOINT name": the block in braces, children recursively.
Status ParseJoint(Tokens& t, std::string_view name, int parent, BvhFile* bvh, int depth) {
  if (depth > 256) return t.Error("hierarchy deeper than 256 joints");
  const int index = static_cast<int>(bvh->joints.size());
  BvhJoint joint;
  joint.name = std::string(name);
  joint.parent = parent;
  if (Status s = t.Expect("{"); !s.ok()) return s;
  if (Status s = t.Expect("OFFSET"); !s.ok()) return s;
  if (Status s = ParseVector(t, &joint.offset); !s.ok()) return s;
  if (Status s = t.Expect("CHANNELS"); !s.ok()) return s;
  double count = 0;
  if (Status s = t.Number(&count); !s.ok()) return s;
  if (count < 0 || count > 6 || count != std::floor(count)) return t.Error("a joint has 0 to 6 channels");
  for (int c = 0; c < static_cast<int>(count); ++c) {
    std::string_view token;
    if (!t.Next(&token)) return t.Error("expected a channel name");
    const auto channel = ChannelFromName(token);
    if (!channel) return t.Error("unknown channel '" + std::string(token) + "'");
    joint.channels.push_back(*channel);
  }
  bvh->joints.push_back(std::move(joint));
  while (true) {
    std::string_view token;
    if (!t.Next(&token)) return t.Error("the block of joint " + std::string(name) + " is not closed");
    if (token == "}") return Status::Ok();
    if (token == "JOINT") {
      std::string_view child;
      if (!t.Next(&child)) return t.Error("expected a joint name");
      if (Status s = ParseJoint(t, child, index, bvh, depth + 1); !s.ok()) return s;
    } else if (token == "End") {
      Eigen::Vector3d end;
      if (Status s = t.Expect("Site"); !s.ok()) return s;
      if (Status s = t.Expect("{"); !s.ok()) return s;
      if (Status s = t.Expect("OFFSET"); !s.ok()) return s;
      if (Status s = ParseVector(t, &end); !s.ok()) return s;
      if (Status s = t.Expect("}"); !s.ok()) return s;
      bvh->joints[index].end_site = end;
    } else {
      return t.Error("expected JOINT, End Site or '}', found '" + std::string(token) + "'");
    }
  }
}

}  // namespace

const char* BvhChannelName(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::kXposition: return "Xposition";
    case BvhChannel::kYposition: return "Yposition";
    case BvhChannel::kZposition: return "Zposition";
    case BvhChannel::kXrotation: return "Xrotation";
    case BvhChannel::kYrotation: return "Yrotation";
    case BvhChannel::kZrotation: return "Zrotation";
  }
  return "?";
}

int BvhFile::ChannelCount() const {
  int count = 0;
  for (const auto& j : joints) count += static_cast<int>(j.channels.size());
  return count;
}

int BvhFile::ChannelIndex(int joint, BvhChannel channel) const {
  int index = 0;
  for (int j = 0; j < static_cast<int>(joints.size()); ++j) {
    for (BvhChannel c : joints[j].channels) {
      if (j == joint && c == channel) return index;
      ++index;
    }
  }
  return -1;
}

int BvhFile::FindJoint(std::string_view name) const {
  for (size_t j = 0; j < joints.size(); ++j)
    if (joints[j].name == name) return static_cast<int>(j);
  return -1;
}

BvhJoint MakeBvhJoint(std::string name, int parent, const Eigen::Vector3d& offset, bool root) {
  BvhJoint joint;
  joint.name = std::move(name);
  joint.parent = parent;
  joint.offset = offset;
  if (root) joint.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
  joint.channels.insert(joint.channels.end(), {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation});
  return joint;
}

Result<std::string> SerializeBvh(const BvhFile& bvh) {
  if (Status s = ValidateHierarchy(bvh); !s.ok()) return s;
  if (!(bvh.frame_time_s > 0) || !std::isfinite(bvh.frame_time_s))
    return InvalidArgument("BVH: frame_time_s must be positive");
  const size_t channels = static_cast<size_t>(bvh.ChannelCount());
  std::string out = "HIERARCHY\n";
  WriteJoint(bvh, Children(bvh), 0, 0, &out);
  out += "MOTION\nFrames: " + std::to_string(bvh.frames.size()) + "\n";
  char buffer[512];
  std::snprintf(buffer, sizeof buffer, "Frame Time: %.8f\n", bvh.frame_time_s);
  out += buffer;
  for (size_t f = 0; f < bvh.frames.size(); ++f) {
    const auto& frame = bvh.frames[f];
    if (frame.size() != channels)
      return InvalidArgument("BVH: frame " + std::to_string(f) + " has " + std::to_string(frame.size()) +
                             " values for " + std::to_string(channels) + " channels");
    for (size_t c = 0; c < frame.size(); ++c) {
      if (!std::isfinite(frame[c]))
        return InvalidArgument("BVH: frame " + std::to_string(f) + ", channel " + std::to_string(c) + " is not finite");
      if (c > 0) out += ' ';
      out += Number(frame[c]);
    }
    out += '\n';
  }
  return out;
}

Status WriteBvh(const std::filesystem::path& path, const BvhFile& bvh) {
  Result<std::string> text = SerializeBvh(bvh);
  if (!text.ok()) return text.status().WithContext(path.string());
  return WriteTextFile(path, text.value());
}

Result<BvhFile> ParseBvh(std::string_view text, const std::string& source) {
  Tokens t(text, source);
  BvhFile bvh;
  if (Status s = t.Expect("HIERARCHY"); !s.ok()) return s;
  if (Status s = t.Expect("ROOT"); !s.ok()) return s;
  std::string_view name;
  if (!t.Next(&name)) return t.Error("expected the root's name");
  if (Status s = ParseJoint(t, name, -1, &bvh, 0); !s.ok()) return s;
  if (Status s = t.Expect("MOTION"); !s.ok()) return s;
  if (Status s = t.Expect("Frames:"); !s.ok()) return s;
  double frames = 0;
  if (Status s = t.Number(&frames); !s.ok()) return s;
  if (frames < 0 || frames != std::floor(frames)) return t.Error("Frames: must be a count");
  if (Status s = t.Expect("Frame"); !s.ok()) return s;
  if (Status s = t.Expect("Time:"); !s.ok()) return s;
  if (Status s = t.Number(&bvh.frame_time_s); !s.ok()) return s;
  const int channels = bvh.ChannelCount();
  // Each value needs at least two characters: a count beyond that cannot be in the text.
  if (frames * std::max(channels, 1) > static_cast<double>(text.size()))
    return t.Error("Frames: " + std::to_string(static_cast<long long>(frames)) + " cannot fit in the file");
  bvh.frames.reserve(static_cast<size_t>(frames));
  for (int f = 0; f < static_cast<int>(frames); ++f) {
    std::vector<double> row(channels);
    for (int c = 0; c < channels; ++c)
      if (Status s = t.Number(&row[c]); !s.ok())
        return s.WithContext("frame " + std::to_string(f) + " of " + std::to_string(static_cast<int>(frames)));
    bvh.frames.push_back(std::move(row));
  }
  return bvh;
}

Result<BvhFile> ReadBvh(const std::filesystem::path& path) {
  Result<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseBvh(text.value(), path.string());
}

Eigen::Vector3d EulerZxyDegrees(const Eigen::Matrix3d& r) {
  // R = Rz(a) Rx(b) Ry(c): R21 = sin b, R01 = -sin a cos b, R11 = cos a cos b,
  // R20 = -cos b sin c, R22 = cos b cos c.
  const double b = std::asin(std::clamp(r(2, 1), -1.0, 1.0));
  double a, c;
  if (std::fabs(r(2, 1)) < 1.0 - 1e-12) {
    a = std::atan2(-r(0, 1), r(1, 1));
    c = std::atan2(-r(2, 0), r(2, 2));
  } else {  // gimbal lock: only a + c (or a − c) is defined; c = 0
    a = std::atan2(r(1, 0), r(0, 0));
    c = 0;
  }
  return Eigen::Vector3d(a, b, c) * kDegrees;
}

Eigen::Matrix3d RotationFromEulerZxyDegrees(const Eigen::Vector3d& zxy) {
  const Eigen::Vector3d rad = zxy / kDegrees;
  return (Eigen::AngleAxisd(rad[0], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rad[1], Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(rad[2], Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

Eigen::Matrix3d ZUpToYUp() {
  Eigen::Matrix3d c;
  c << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return c;
}

}  // namespace mocap::formats
