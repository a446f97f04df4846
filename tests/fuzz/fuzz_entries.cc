#include "tests/fuzz/fuzz_entries.h"

#include <cmath>
#include <string_view>

#include "services/formats/bvh.h"
#include "services/formats/c3d.h"
#include "services/formats/trc.h"

namespace mocap::fuzz {
namespace {

using namespace mocap::formats;

std::string Consistency(const C3dFile& f) {
  if (f.point_count < 0 || f.frame_count < 0) return "negative counts";
  if (f.points.size() != static_cast<size_t>(f.frame_count) * f.point_count) return "points.size() != frames × points";
  if (f.labels.size() != static_cast<size_t>(f.point_count)) return "labels.size() != point_count";
  if (f.descriptions.size() != static_cast<size_t>(f.point_count)) return "descriptions.size() != point_count";
  const C3dAnalog& a = f.analog;
  if (a.scale.size() != a.labels.size() || a.offset.size() != a.labels.size()) return "analog scale/offset sizes";
  if (!a.raw.empty() && a.raw.size() != static_cast<size_t>(f.frame_count) * a.samples_per_frame * a.channel_count())
    return "analog.raw size";
  for (const C3dPoint& p : f.points)
    if (p.valid && !(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) return "valid point not finite";
  // The typed views must not misbehave on any parameter.
  for (const C3dGroup& g : f.groups)
    for (const C3dParameter& p : g.parameters) {
      if (p.data.size() != p.ElementCount() * static_cast<size_t>(std::abs(static_cast<int>(p.type))))
        return "parameter " + p.name + " data size";
      (void)p.Numbers();
      (void)p.Strings();
      (void)p.Unsigned16s();
    }
  (void)SummarizeC3d(f);
  return "";
}

}  // namespace

std::string CheckC3d(const uint8_t* data, size_t size) {
  auto file = ParseC3d(std::span<const uint8_t>(data, size));
  if (!file.ok()) return file.status().message().empty() ? "an error without a message" : "";
  if (std::string e = Consistency(file.value()); !e.empty()) return "first read: " + e;
  // Not every file that reads can be written (a float file with POINT:SCALE 0, more than 255
  // analog channels ...); the writer refuses those with a message.
  auto first = SerializeC3d(file.value());
  if (!first.ok()) return first.status().message().empty() ? "a write error without a message" : "";
  auto again = ParseC3d(first.value());
  if (!again.ok()) return "a written file does not read: " + again.status().message();
  // What the data says may still warn (odd POINT:UNITS); the structure the writer made may not.
  for (const std::string& w : again->warnings)
    for (const char* fault : {"parameter section", "disagree", "differ", "does not fit", "no usable", "header"})
      if (w.find(fault) != std::string::npos) return "a written file reads with a warning: " + w;
  if (std::string e = Consistency(again.value()); !e.empty()) return "second read: " + e;
  if (again->frame_count != file->frame_count || again->point_count != file->point_count)
    return "the rewrite changed the frame or point count";
  auto second = SerializeC3d(again.value());
  if (!second.ok()) return "a written file cannot be written again: " + second.status().message();
  if (second.value() != first.value()) return "write → read → write changed the bytes";
  return "";
}

std::string CheckTrc(const uint8_t* data, size_t size) {
  auto trc = ParseTrc(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!trc.ok()) return "";
  if (trc->positions.size() != static_cast<size_t>(trc->frame_count()) * trc->marker_count())
    return "positions.size() != frames × markers";
  auto text = SerializeTrc(trc.value());
  if (!text.ok()) return "";
  auto again = ParseTrc(text.value());
  if (!again.ok()) return "a written TRC does not read: " + again.status().message();
  auto text2 = SerializeTrc(again.value());
  if (!text2.ok() || text2.value() != text.value()) return "TRC write → read → write changed the text";
  return "";
}

std::string CheckBvh(const uint8_t* data, size_t size) {
  auto bvh = ParseBvh(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!bvh.ok()) return "";
  for (const auto& frame : bvh->frames)
    if (frame.size() != static_cast<size_t>(bvh->ChannelCount())) return "frame length != channel count";
  auto text = SerializeBvh(bvh.value());
  if (!text.ok()) return "";
  auto again = ParseBvh(text.value());
  if (!again.ok()) return "a written BVH does not read: " + again.status().message();
  auto text2 = SerializeBvh(again.value());
  if (!text2.ok() || text2.value() != text.value()) return "BVH write → read → write changed the text";
  return "";
}

}  // namespace mocap::fuzz
