#include "calibrator/marker_file_input.h"

#include <algorithm>
#include <cctype>
#include <set>

#include "services/formats/c3d.h"
#include "services/formats/trc.h"

namespace mocap::calibrator {
namespace {

bool IsTrcName(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".trc";
}

Status NonFinite(const std::filesystem::path& path, int frame, int point) {
  return DataLoss(path.string() + ": frame " + std::to_string(frame) + ", point " +
                  std::to_string(point) + " has a non-finite coordinate");
}

Result<PointCloudSequence> ReadC3dClouds(const std::filesystem::path& path) {
  formats::C3dReadOptions options;
  options.read_analog = false;
  Result<formats::C3dFile> file = formats::ReadC3d(path, options);
  if (!file.ok()) return file.status();
  const formats::C3dFile& c3d = file.value();
  // Points that are model outputs, not markers.
  std::set<std::string> outputs;
  for (const char* group : {"ANGLES", "FORCES", "MOMENTS", "POWERS", "MODELED_MARKERS"})
    if (const formats::C3dParameter* p = c3d.FindParameter("POINT", group))
      for (const std::string& s : p->Strings()) outputs.insert(s);
  std::vector<char> use(c3d.point_count, 1);
  int markers = 0;
  for (int i = 0; i < c3d.point_count; ++i) {
    if (i < static_cast<int>(c3d.labels.size()) && outputs.count(c3d.labels[i])) use[i] = 0;
    markers += use[i];
  }
  PointCloudSequence out;
  out.source = path.filename().string();
  out.rate_hz = c3d.point_rate_hz > 0 ? c3d.point_rate_hz : 120.0;
  out.declared_points = markers;
  out.frames.resize(c3d.frame_count);
  for (int f = 0; f < c3d.frame_count; ++f) {
    auto& frame = out.frames[f];
    frame.reserve(markers);
    for (int i = 0; i < c3d.point_count; ++i) {
      if (!use[i] || !c3d.IsValid(f, i)) continue;
      const Eigen::Vector3d p = c3d.PositionMetres(f, i);
      if (!p.allFinite()) return NonFinite(path, f, i);
      frame.push_back(p);
    }
  }
  if (c3d.frame_count == 0) return FailedPrecondition(path.string() + ": the file has no frames");
  return out;
}

Result<PointCloudSequence> ReadTrcClouds(const std::filesystem::path& path) {
  Result<formats::TrcFile> file = formats::ReadTrc(path);
  if (!file.ok()) return file.status();
  const formats::TrcFile& trc = file.value();
  // A file that states no rate cannot be timed: refused rather than guessed, since the
  // tracking's gates are per frame and a wrong rate would mislabel every fast marker.
  if (!(trc.data_rate_hz > 0))
    return InvalidArgument(path.string() + ": DataRate " + std::to_string(trc.data_rate_hz) +
                           " is not a frame rate");
  // MetresPerUnit reads any other unit as millimetres; the calibrator's bounds are in metres,
  // so a unit it does not know is refused.
  if (trc.units != "mm" && trc.units != "cm" && trc.units != "m")
    return InvalidArgument(path.string() + ": Units \"" + trc.units +
                           "\" is not mm, cm or m");
  const double scale = trc.MetresPerUnit();
  PointCloudSequence out;
  out.source = path.filename().string();
  out.rate_hz = trc.data_rate_hz;
  out.declared_points = trc.marker_count();
  out.frames.resize(trc.frame_count());
  for (int f = 0; f < trc.frame_count(); ++f) {
    auto& frame = out.frames[f];
    frame.reserve(trc.marker_count());
    for (int i = 0; i < trc.marker_count(); ++i) {
      const std::optional<Eigen::Vector3d>& p = trc.Position(f, i);
      if (!p) continue;
      if (!p->allFinite()) return NonFinite(path, f, i);
      frame.push_back(*p * scale);
    }
  }
  if (trc.frame_count() == 0)
    return FailedPrecondition(path.string() + ": the file has no frames");
  return out;
}

}  // namespace

Result<PointCloudSequence> ReadPointClouds(const std::filesystem::path& path) {
  return IsTrcName(path) ? ReadTrcClouds(path) : ReadC3dClouds(path);
}

}  // namespace mocap::calibrator
