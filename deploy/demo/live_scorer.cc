#include "deploy/demo/live_scorer.h"

#include "services/model/skeleton.h"

namespace mocap::demo {

LiveScorer::LiveScorer(const sim::Scenario& scenario, std::vector<ActorMapping> mappings)
    : scenario_(scenario), mappings_(std::move(mappings)) {}

void LiveScorer::Add(const v1::SkeletonPose& pose, int64_t receive_time_ns) {
  ++score_.poses;
  const int64_t frame = pose.header().frame_number();
  if (frame < 0 || frame >= scenario_.frame_count) return;
  int64_t published = receive_time_ns, studio = 0;
  for (const auto& stage : pose.header().stages()) {
    if (stage.stage() == "tracker") published = stage.publish_time_ns();
    if (stage.stage() == "sim") studio = stage.publish_time_ns();
  }
  score_.latency.Add(published - pose.header().capture_time_ns());
  if (studio > 0) {
    score_.capture_to_studio.Add(studio - pose.header().capture_time_ns());
    score_.studio_to_tracker.Add(published - studio);
  }

  const ActorMapping* mapping = nullptr;
  for (const auto& m : mappings_)
    if (m.skeleton == pose.skeleton()) mapping = &m;
  if (!mapping || !pose.tracking()) return;
  ++score_.tracked_poses;

  const auto& cloud = scenario_.observed[frame];
  auto& labelled = labelled_points_[frame];
  labelled.resize(cloud.size(), false);
  for (const auto& p : cloud)
    if (p.actor == mapping->actor) ++score_.present_markers;
  for (const v1::MarkerLabel& label : pose.labels()) {
    if (label.point() < 0 || label.point() >= static_cast<int>(cloud.size())) continue;
    labelled[label.point()] = true;
    const sim::ObservedPoint& truth = cloud[label.point()];
    const auto it = mapping->markers.find(label.marker());
    if (it != mapping->markers.end() && truth.actor == mapping->actor && truth.marker == it->second)
      ++score_.labelled_right;
    if (truth.ghost()) {
      bool present = false;
      if (it != mapping->markers.end())
        for (const auto& p : cloud) present |= p.actor == mapping->actor && p.marker == it->second;
      const char* what = it == mapping->markers.end() ? " (no studio marker)"
                         : present                     ? " (its marker present)"
                                                       : " (its marker occluded)";
      const std::string studio =
          it == mapping->markers.end()
              ? ""
              : " = " + scenario_.actors[mapping->actor].skeleton().marker(it->second).name;
      ++score_.ghosts_by_label[mapping->skeleton + ":" + label.marker() + studio + what];
    }
  }
  const sim::ActorTruth& actor = scenario_.actors[mapping->actor];
  for (const v1::BonePose& bone : pose.bones()) {
    const auto it = mapping->joints.find(bone.bone());
    if (it == mapping->joints.end()) continue;
    const Eigen::Vector3d estimate = model::ToEigen(bone.world().position());
    score_.joint_error_sum_m += (estimate - actor.JointCentre(frame, it->second)).norm();
    ++score_.joint_samples;
  }
}

void LiveScorer::CloseFrame(int64_t frame) {
  if (frame < 0 || frame >= scenario_.frame_count) return;
  const auto& cloud = scenario_.observed[frame];
  const auto it = labelled_points_.find(frame);
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud[i].ghost()) continue;
    ++score_.ghost_points;
    if (it != labelled_points_.end() && i < it->second.size() && it->second[i])
      ++score_.ghosts_labelled;
  }
  if (it != labelled_points_.end()) labelled_points_.erase(it);
}

}  // namespace mocap::demo
