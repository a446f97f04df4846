#include "skeleton_tracker/tracker_service.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "mocap/v1/markers.pb.h"
#include "mocap/v1/pose.pb.h"
#include "services/model/skeleton_io.h"
#include "services/runtime/clock.h"
#include "services/runtime/service.h"
#include "skeleton_tracker/pose_message.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {
namespace {

int64_t Nanoseconds(double us) { return static_cast<int64_t>(us * 1000); }

// The core's time per stage of this frame, into the heartbeat's latency table ("track" is the
// whole frame, "track.<stage>" its parts, as in TrackerSummary).
void RecordStageTimes(const TrackerSummary& s, runtime::Service& service) {
  service.RecordLatency("track", Nanoseconds(s.total_us));
  service.RecordLatency("track.prepare", Nanoseconds(s.prepare_us));
  service.RecordLatency("track.prediction", Nanoseconds(s.prediction_us));
  service.RecordLatency("track.clique_search", Nanoseconds(s.clique_search_us));
  service.RecordLatency("track.pruning", Nanoseconds(s.pruning_us));
  service.RecordLatency("track.fill_in", Nanoseconds(s.fill_in_us));
  service.RecordLatency("track.posture", Nanoseconds(s.posture_us));
}

}  // namespace

int RunTrackerService(int argc, const char* const* argv) {
  runtime::Service::Options service_options;
  service_options.name = "tracker";
  service_options.description = "real-time skeleton tracker: markers -> pose.<actor>";
  service_options.stage = "tracker";
  runtime::Service service(service_options);
  std::vector<std::string> skeleton_files;
  service.cli().add_option("--skeleton", skeleton_files,
                           "skeleton file (<actor>.skeleton.json), one per actor")->required();
  if (std::optional<int> exit = service.Init(argc, argv)) return *exit;

  // Subscribe before building the tracker (its distance tables take a while): the subscription
  // then reaches the publishers meanwhile, and frames sent once this process has logged its
  // endpoints are not lost to ZeroMQ's slow joiner. Nothing is delivered before Run().
  std::vector<model::Skeleton> skeletons;
  std::unique_ptr<SkeletonTracker> tracker;
  std::vector<runtime::Publisher<v1::SkeletonPose>> publishers;
  std::vector<v1::SkeletonPose> poses;
  std::vector<Eigen::Vector3d> points;
  TrackedFrame frame;
  uint64_t frames = 0, refused = 0;
  std::vector<uint64_t> tracked;
  service.subscriber().On<v1::MarkerFrame>(
      "markers", [&](const v1::MarkerFrame& markers, const runtime::Delivery&) {
        if (!service.producing() || !tracker) return;
        points.resize(markers.markers_size());
        for (int i = 0; i < markers.markers_size(); ++i)
          points[i] = model::ToEigen(markers.markers(i).position());
        const Status status = tracker->Track(points, &frame);
        ++frames;
        if (!status.ok()) {
          ++refused;
          service.SetMessage("frame " + std::to_string(markers.header().frame_number()) + ": " +
                             status.message());
        }
        RecordStageTimes(frame.summary, service);
        for (size_t a = 0; a < skeletons.size(); ++a) {
          tracked[a] += frame.actors[a].tracking;
          ToSkeletonPose(skeletons[a], frame.actors[a], markers.header(), &poses[a]);
          publishers[a].Publish(poses[a]);
        }
        if (markers.header().capture_time_ns() > 0)
          service.RecordLatency("capture->tracker",
                                runtime::WallTimeNs() - markers.header().capture_time_ns());
      });

  for (const std::string& path : skeleton_files) {
    Result<model::Skeleton> s = model::ReadSkeleton(path);
    if (!s.ok()) {
      std::cerr << "mocap-tracker: " << s.status().message() << "\n";
      return 2;
    }
    skeletons.push_back(std::move(s).value());
    skeletons.back().set_name(model::SkeletonNameFromPath(path));
  }
  Result<std::unique_ptr<SkeletonTracker>> created = SkeletonTracker::Create(skeletons);
  if (!created.ok()) {
    std::cerr << "mocap-tracker: " << created.status().message() << "\n";
    return 2;
  }
  tracker = std::move(created).value();
  poses.resize(skeletons.size());
  tracked.assign(skeletons.size(), 0);
  std::string names;
  for (const model::Skeleton& s : skeletons) {
    publishers.push_back(service.Advertise<v1::SkeletonPose>("pose." + s.name()));
    names += (names.empty() ? "" : ", ") + s.name() + " (" + std::to_string(s.marker_count()) + " markers)";
  }
  std::printf("mocap-tracker: tracking %s: `markers` in, `pose.<actor>` out\n", names.c_str());
  std::fflush(stdout);
  service.OnReset([&] {
    tracker->Reset();
    return Status::Ok();
  });
  service.OnStatus([&](v1::ServiceStatus* status) {
    std::string note = std::to_string(frames) + " frames";
    for (size_t a = 0; a < skeletons.size(); ++a)
      note += ", " + skeletons[a].name() + " tracked " + std::to_string(tracked[a]);
    if (refused) note += ", " + std::to_string(refused) + " refused";
    if (status->message().empty()) status->set_message(note);
  });
  return service.Run();
}

}  // namespace mocap::tracker
