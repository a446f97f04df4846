// LiveScorer: judges the tracker's live poses against the synthetic studio's truth.
//
// The demo regenerates the scenario that `mocap-sim --live` publishes (same options, so the same
// frames bit for bit) and joins each pose to its truth by frame number: a pose's label names the
// point's index in the published MarkerFrame, and the scenario knows which marker (or ghost)
// each point is. Model markers of a calibrated skeleton have the calibrator's names, so they are
// mapped to the studio's names beforehand by majority over the calibration trial (MarkerMapping)
// — the same protocol as for real recordings.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mocap/v1/pose.pb.h"
#include "services/runtime/clock.h"
#include "services/sim/scenario.h"

namespace mocap::demo {

// How one tracked skeleton relates to one studio actor.
struct ActorMapping {
  std::string skeleton;           // the tracker's skeleton name (pose.<skeleton>)
  int actor = 0;                  // index into Scenario::actors
  // Model marker name -> studio marker index; markers absent never count as right.
  std::map<std::string, int> markers;
  // Bone name -> studio bone index whose joint centre it estimates.
  std::map<std::string, int> joints;
};

struct LiveScore {
  int64_t poses = 0;              // poses received
  int64_t tracked_poses = 0;      // ... with tracking = true
  int64_t labelled_right = 0;     // labels naming the right marker
  int64_t present_markers = 0;    // true marker points published for tracked actors
  int64_t ghost_points = 0;       // ghost points published
  int64_t ghosts_labelled = 0;    // ghost points some skeleton labelled
  // Labelled ghosts per "skeleton:model marker", with what the model marker is: no studio
  // marker maps to it, or its studio marker was present or occluded in that frame.
  std::map<std::string, int64_t> ghosts_by_label;
  int64_t joint_samples = 0;
  double joint_error_sum_m = 0;
  runtime::LatencyHistogram latency;  // capture time -> tracker publish
  // The same, per stage: capture -> studio publish, studio publish -> tracker publish (bus
  // transport, queueing and the tracker's work on the frame).
  runtime::LatencyHistogram capture_to_studio;
  runtime::LatencyHistogram studio_to_tracker;

  double label_accuracy() const {
    return present_markers ? double(labelled_right) / present_markers : 0;
  }
  double ghosts_unlabelled() const {
    return ghost_points ? 1.0 - double(ghosts_labelled) / ghost_points : 1;
  }
  double joint_error_mm() const {
    return joint_samples ? 1000.0 * joint_error_sum_m / joint_samples : 0;
  }
};

class LiveScorer {
 public:
  LiveScorer(const sim::Scenario& scenario, std::vector<ActorMapping> mappings);

  // Scores one pose; `receive_time_ns` stands in for the tracker's publish time when the pose
  // carries no "tracker" stage time.
  void Add(const v1::SkeletonPose& pose, int64_t receive_time_ns);
  // Counts the ghosts of frame `frame` once all poses of that frame are in (call per frame).
  void CloseFrame(int64_t frame);

  const LiveScore& score() const { return score_; }

 private:
  const sim::Scenario& scenario_;
  std::vector<ActorMapping> mappings_;
  LiveScore score_;
  // Points labelled in the current frame, for the ghost count.
  std::map<int64_t, std::vector<bool>> labelled_points_;
};

}  // namespace mocap::demo
