#include "services/formats/tools/c3d_marker_frames.h"

#include <algorithm>

namespace mocap::formats {

C3dMarkerFrames::C3dMarkerFrames(const C3dFile& file, Options options)
    : file_(file), options_(options), random_(options.seed) {
  slots_.reserve(file.point_count);
}

void C3dMarkerFrames::Fill(int frame, int64_t frame_number, int64_t capture_time_ns,
                           v1::MarkerFrame* out) {
  slots_.clear();
  for (int i = 0; i < file_.point_count; ++i)
    if (file_.IsValid(frame, i)) slots_.push_back(i);
  if (options_.shuffle) std::shuffle(slots_.begin(), slots_.end(), random_);

  v1::Header* header = out->mutable_header();
  header->Clear();
  header->set_frame_number(frame_number);
  header->set_capture_time_ns(capture_time_ns);
  // Shrink or grow the repeated field in place: a frame allocates nothing once the field has
  // reached the file's largest frame.
  auto* markers = out->mutable_markers();
  while (markers->size() > static_cast<int>(slots_.size())) markers->RemoveLast();
  while (markers->size() < static_cast<int>(slots_.size())) markers->Add();
  const double metres = file_.MetresPerUnit();
  for (size_t k = 0; k < slots_.size(); ++k) {
    const C3dPoint& p = file_.Point(frame, slots_[k]);
    v1::Marker& m = (*markers)[static_cast<int>(k)];
    const Eigen::Vector3d x = file_.PositionMetres(frame, slots_[k]);
    m.mutable_position()->set_x(x.x());
    m.mutable_position()->set_y(x.y());
    m.mutable_position()->set_z(x.z());
    m.set_residual_m(p.residual > 0 ? p.residual * metres : 0.0);
    m.clear_cameras();
    for (int c = 0; c < 7; ++c)
      if (p.camera_mask & (1u << c)) m.add_cameras(static_cast<uint32_t>(c));
    m.clear_label();
  }
}

}  // namespace mocap::formats
