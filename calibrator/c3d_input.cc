#include "calibrator/c3d_input.h"

#include <set>

#include "services/formats/c3d.h"

namespace mocap::calibrator {

Result<PointCloudSequence> ReadPointClouds(const std::filesystem::path& path) {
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
      if (!p.allFinite())
        return DataLoss(out.source + ": frame " + std::to_string(f) + ", point " +
                        std::to_string(i) + " has a non-finite coordinate");
      frame.push_back(p);
    }
  }
  if (c3d.frame_count == 0) return FailedPrecondition(out.source + ": the file has no frames");
  return out;
}

}  // namespace mocap::calibrator
