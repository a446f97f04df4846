#include "skeleton_tracker/tracker_batch.h"

#include <chrono>
#include <fstream>
#include <optional>

#include "services/formats/c3d.h"
#include "services/model/skeleton_io.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {

Status RunBatch(const BatchOptions& options, BatchSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  *summary = {};
  if (options.skeletons.empty()) return InvalidArgument("mocap-tracker: no --skeleton given");
  if (!options.output_bvh.empty())
    return FailedPrecondition(options.output_bvh.string() +
                              ": BVH output needs the BVH writer of services/formats, which this "
                              "build does not have yet");
  std::vector<model::Skeleton> skeletons;
  for (const auto& path : options.skeletons) {
    Result<model::Skeleton> s = model::ReadSkeleton(path);
    if (!s.ok()) return s.status();
    skeletons.push_back(std::move(s).value());
    // DESIGN.md: the actor's name is the file's, whatever the file says inside.
    skeletons.back().set_name(model::SkeletonNameFromPath(path));
  }
  Result<formats::C3dFile> c3d = formats::ReadC3d(options.input);
  if (!c3d.ok()) return c3d.status();
  Result<std::unique_ptr<SkeletonTracker>> created = SkeletonTracker::Create(skeletons, options.tracker);
  if (!created.ok()) return created.status();
  SkeletonTracker& tracker = *created.value();

  std::ofstream labels, joints;
  if (!options.labels_csv.empty()) {
    labels.open(options.labels_csv, std::ios::trunc);
    if (!labels) return Unavailable(options.labels_csv.string() + ": cannot write");
    labels << "frame,point,marker\n";
  }
  if (!options.joints_csv.empty()) {
    joints.open(options.joints_csv, std::ios::trunc);
    if (!joints) return Unavailable(options.joints_csv.string() + ": cannot write");
    joints << "frame,joint,x,y,z,valid\n";
  }
  std::vector<std::string> out_labels;
  for (const auto& s : skeletons)
    for (const auto& m : s.markers()) out_labels.push_back(s.name() + ":" + m.name);
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> out_frames;

  const int actors = static_cast<int>(skeletons.size());
  summary->actors.resize(actors);
  summary->tracked_frames.assign(actors, 0);
  summary->labelled_markers.assign(actors, 0);
  for (int a = 0; a < actors; ++a) summary->actors[a] = skeletons[a].name();
  std::vector<Eigen::Vector3d> points;
  std::vector<int> slot;  // input index -> POINT index
  TrackedFrame frame;
  double total_us = 0;
  char buffer[160];
  for (int f = 0; f < c3d->frame_count; ++f) {
    points.clear();
    slot.clear();
    for (int i = 0; i < c3d->point_count; ++i)
      if (c3d->IsValid(f, i)) {
        points.push_back(c3d->PositionMetres(f, i));
        slot.push_back(i);
      }
    const Status s = tracker.Track(points, &frame);
    if (!s.ok()) {
      if (summary->frame_errors++ == 0) summary->first_error = "frame " + std::to_string(f) + ": " + s.message();
    }
    total_us += frame.summary.total_us;
    summary->worst_frame_us = std::max(summary->worst_frame_us, frame.summary.total_us);
    if (labels.is_open())
      for (size_t k = 0; k < points.size(); ++k) {
        labels << f << ',' << slot[k] << ',';
        if (frame.point_actor[k] >= 0) {
          const model::Skeleton& sk = skeletons[frame.point_actor[k]];
          labels << sk.name() << '/' << sk.marker(frame.point_marker[k]).name;
        }
        labels << '\n';
      }
    for (int a = 0; a < actors; ++a) {
      const ActorFrame& af = frame.actors[a];
      summary->tracked_frames[a] += af.tracking;
      summary->labelled_markers[a] += af.labelled;
      if (joints.is_open())
        for (int b = 0; b < skeletons[a].bone_count(); ++b) {
          const Eigen::Vector3d x = af.world_from_bone[b].translation();
          std::snprintf(buffer, sizeof buffer, ",%.6f,%.6f,%.6f,%d\n", x.x(), x.y(), x.z(),
                        af.tracking ? 1 : 0);
          joints << f << ',' << skeletons[a].name() << '/' << skeletons[a].bone(b).name << buffer;
        }
    }
    if (!options.output_c3d.empty()) {
      auto& row = out_frames.emplace_back();
      for (int a = 0; a < actors; ++a)
        for (size_t m = 0; m < frame.actors[a].marker_point.size(); ++m) {
          if (frame.actors[a].marker_point[m] >= 0)
            row.emplace_back(frame.actors[a].marker_position[m]);
          else
            row.emplace_back(std::nullopt);
        }
    }
  }
  summary->frames = c3d->frame_count;
  summary->mean_frame_us = c3d->frame_count ? total_us / c3d->frame_count : 0;
  if (labels.is_open() && !(labels.flush()))
    return Unavailable(options.labels_csv.string() + ": write failed");
  if (joints.is_open() && !(joints.flush()))
    return Unavailable(options.joints_csv.string() + ": write failed");
  if (!options.output_c3d.empty()) {
    formats::MarkerC3dOptions o;
    o.first_frame = c3d->first_frame;
    const formats::C3dFile out = formats::MakeMarkerC3d(out_labels, c3d->point_rate_hz, out_frames, o);
    if (Status s = formats::WriteC3d(options.output_c3d, out); !s.ok()) return s;
  }
  summary->seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return Status::Ok();
}

}  // namespace mocap::tracker
