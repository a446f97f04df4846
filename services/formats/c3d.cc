// The plain parts of the C3D model: names, accessors, marker files and the summary.
#include "services/formats/c3d.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "services/formats/c3d_internal.h"

namespace mocap::formats {

using internal::EqualsIgnoreCase;

const char* ProcessorName(C3dProcessor processor) {
  switch (processor) {
    case C3dProcessor::kIntel: return "Intel";
    case C3dProcessor::kDec: return "DEC";
    case C3dProcessor::kSgi: return "SGI";
  }
  return "unknown";
}

const char* StorageName(C3dStorage storage) {
  return storage == C3dStorage::kFloat ? "float" : "integer";
}

double C3dAnalog::Value(int frame, int sample, int channel) const {
  const size_t index =
      (static_cast<size_t>(frame) * samples_per_frame + sample) * channel_count() + channel;
  return (raw[index] - offset[channel]) * scale[channel] * gen_scale;
}

double C3dFile::MetresPerUnit() const {
  if (units == "m") return 1.0;
  if (units == "cm") return 0.01;
  return 0.001;
}

Eigen::Vector3d C3dFile::PositionMetres(int frame, int index) const {
  const C3dPoint& p = Point(frame, index);
  return Eigen::Vector3d(p.x, p.y, p.z) * MetresPerUnit();
}

std::vector<std::optional<Eigen::Vector3d>> C3dFile::FrameMetres(int frame) const {
  std::vector<std::optional<Eigen::Vector3d>> cloud(point_count);
  for (int i = 0; i < point_count; ++i)
    if (IsValid(frame, i)) cloud[i] = PositionMetres(frame, i);
  return cloud;
}

int C3dFile::FindLabel(std::string_view label) const {
  for (size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == label) return static_cast<int>(i);
  return -1;
}

const C3dGroup* C3dFile::FindGroup(std::string_view group) const {
  for (const auto& g : groups)
    if (EqualsIgnoreCase(g.name, group)) return &g;
  return nullptr;
}

C3dGroup* C3dFile::FindGroup(std::string_view group) {
  for (auto& g : groups)
    if (EqualsIgnoreCase(g.name, group)) return &g;
  return nullptr;
}

C3dGroup& C3dFile::Group(std::string_view group) {
  if (C3dGroup* g = FindGroup(group)) return *g;
  groups.push_back(C3dGroup{std::string(group), "", false, {}});
  return groups.back();
}

const C3dParameter* C3dFile::FindParameter(std::string_view group, std::string_view parameter) const {
  const C3dGroup* g = FindGroup(group);
  return g ? g->Find(parameter) : nullptr;
}

namespace {
// The double nearest the float32 nearest `value`. Out of line on purpose: GCC 12's SLP
// vectoriser at -O2 drops the double → float → double round trip of three inlined coordinates.
[[gnu::noinline]] double RoundToFloat(double value) { return static_cast<float>(value); }
}  // namespace

C3dFile MakeMarkerC3d(const std::vector<std::string>& labels, double rate_hz,
                      const std::vector<std::vector<std::optional<Eigen::Vector3d>>>& frames,
                      const MarkerC3dOptions& options) {
  C3dFile file;
  file.labels = labels;
  file.descriptions = options.descriptions;
  file.descriptions.resize(labels.size());
  file.point_rate_hz = rate_hz;
  file.first_frame = options.first_frame;
  file.units = options.units;
  file.storage = options.storage;
  file.point_count = static_cast<int>(labels.size());
  file.frame_count = static_cast<int>(frames.size());
  const double units_per_metre = 1.0 / file.MetresPerUnit();

  double largest = 0;
  for (const auto& frame : frames)
    for (size_t m = 0; m < std::min(frame.size(), labels.size()); ++m)
      if (frame[m]) largest = std::max(largest, frame[m]->cwiseAbs().maxCoeff() * units_per_metre);
  // The recommended scale (max / 32000), held as the float32 the file will store.
  const double scale = largest > 0 && std::isfinite(largest) ? largest / 32000.0 : 1e-4 * units_per_metre;
  file.point_scale = static_cast<float>(scale);
  const double residual_units = options.residual_m * units_per_metre / file.point_scale;
  const int residual_byte =
      std::isfinite(residual_units) ? static_cast<int>(std::lround(std::clamp(residual_units, 0.0, 255.0))) : 0;

  // Each coordinate is held exactly as the file will store it, so reading the file back gives
  // the same numbers.
  const C3dStorage storage = file.storage;
  const double quantum = file.point_scale;
  auto stored = [storage, quantum, units_per_metre](double metres) -> double {
    const double units = metres * units_per_metre;
    if (storage == C3dStorage::kFloat) return RoundToFloat(units);
    return std::round(units / quantum) * quantum;
  };
  file.points.resize(static_cast<size_t>(file.frame_count) * file.point_count);
  for (int f = 0; f < file.frame_count; ++f) {
    for (int m = 0; m < file.point_count; ++m) {
      C3dPoint& p = file.Point(f, m);
      if (static_cast<size_t>(m) >= frames[f].size()) continue;
      const std::optional<Eigen::Vector3d>& sample = frames[f][m];
      if (!sample || !sample->allFinite()) continue;  // stays invalid at the origin
      const Eigen::Vector3d position = *sample;
      p.x = stored(position.x());
      p.y = stored(position.y());
      p.z = stored(position.z());
      p.residual = static_cast<float>(residual_byte * file.point_scale);
      p.valid = true;
    }
  }
  C3dGroup& manufacturer = file.Group("MANUFACTURER");
  manufacturer.Set(MakeStringParameter("SOFTWARE", "mocap"));
  return file;
}

C3dSummary SummarizeC3d(const C3dFile& file) {
  C3dSummary s;
  s.markers = file.point_count;
  s.labels = file.labels;
  s.frames = file.frame_count;
  s.rate_hz = file.point_rate_hz;
  s.first_frame = file.first_frame;
  s.units = file.units;
  s.analog_channels = file.analog.channel_count();
  s.analog_rate_hz = file.analog.rate_hz;
  s.storage = file.storage;
  s.processor = file.processor;
  size_t missing = 0;
  for (const C3dPoint& p : file.points) missing += p.valid ? 0 : 1;
  s.missing_fraction = file.points.empty() ? 0.0 : static_cast<double>(missing) / file.points.size();
  std::set<std::string> outputs;
  for (const char* list : {"ANGLES", "FORCES", "MOMENTS", "POWERS", "MODELED_MARKERS"})
    if (const C3dParameter* p = file.FindParameter("POINT", list))
      for (const auto& name : p->Strings())
        if (!name.empty() && file.FindLabel(name) >= 0) outputs.insert(name);
  s.model_outputs = static_cast<int>(outputs.size());
  return s;
}

}  // namespace mocap::formats
