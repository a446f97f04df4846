// What each camera of the studio sees: every marker of a scenario frame rendered to a 2D blob
// per camera, as a camera agent would publish it on `cam.<id>.blobs` (mocap.v1.BlobFrame).
//
// A marker gives a blob in a camera when it is in front of it, inside the image, not hidden by
// any actor's flesh (capsules) on the ray, and not hidden by the scenario's random occlusion
// (a marker missing from the 3D cloud for that reason is hidden in every camera). Its centroid
// is the projection plus Gaussian noise; its area follows the marker's apparent size. Blobs that
// overlap merge into one (intensity-weighted centroid, elongated ellipse); a fraction of blobs is
// dropped; ghost blobs (reflections) appear near real ones or anywhere in the image.
//
//   BlobRenderer renderer(scenario, {});
//   std::vector<v1::BlobFrame> cameras;
//   std::vector<std::vector<BlobTruth>> truth;
//   renderer.Render(frame, &cameras, &truth);
#pragma once

#include <cstdint>
#include <vector>

#include "mocap/v1/camera.pb.h"
#include "services/base/status.h"
#include "services/sim/camera_rig.h"
#include "services/sim/scenario.h"

namespace mocap::sim {

struct BlobOptions {
  // Standard deviation of a centroid, pixels per axis (the scenario's blob_noise_px by default).
  double centroid_noise_px = 0.1;
  // Ghost blobs per real blob, per camera (the scenario's ghost_rate by default); 60 % of them
  // reflections within 40 px of a real blob, the rest anywhere.
  double ghost_rate = 0.0;
  // Fraction of real blobs lost by the detector (under threshold, at the edge), 0..1.
  double drop_rate = 0.01;
  // Blobs whose centres are closer than this many summed radii merge into one.
  double merge_factor = 1.0;
  // Smallest blob radius, pixels (a far marker is still a few pixels).
  double min_radius_px = 1.2;

  Status Validate() const;
  // Noise and ghost rate taken from the scenario's options.
  static BlobOptions FromScenario(const ScenarioOptions& options);
};

// Where a blob came from.
struct BlobTruth {
  // The marker whose image it is (the brightest, for a merged blob); actor -1 for a ghost.
  int actor = -1;
  int marker = -1;
  // How many marker images merged into it (1 for a plain blob, 0 for a ghost).
  int merged = 1;
  bool ghost() const { return actor < 0; }
};

// What Render counted, summed over calls.
struct BlobSummary {
  // Marker images that fell inside a camera's image in front of it.
  int64_t in_view = 0;
  // ... hidden by flesh or by the random occlusion.
  int64_t occluded = 0;
  int64_t dropped = 0;
  // Blobs lost to merging (a merge of n images counts n - 1).
  int64_t merged_away = 0;
  int64_t ghosts = 0;
  // Blobs emitted (real + ghosts).
  int64_t blobs = 0;
};

class BlobRenderer {
 public:
  // `scenario` must outlive the renderer.
  BlobRenderer(const Scenario& scenario, const BlobOptions& options);
  // Errors: a camera of the rig with bad intrinsics, bad options.
  Status status() const { return status_; }

  // The blob frames of `frame` (one per camera, rig order; header: sequence = frame_number =
  // frame, capture_time_ns = Scenario::CaptureTimeNs, source_id = camera id) and, per camera,
  // the truth of every blob in the same order. Deterministic per (seed, frame, camera): frames
  // can be rendered in any order. `truth` may be null.
  void Render(int frame, std::vector<v1::BlobFrame>* cameras,
              std::vector<std::vector<BlobTruth>>* truth);

  const std::vector<CameraModel>& cameras() const { return cameras_; }
  const BlobSummary& summary() const { return summary_; }

 private:
  struct Image;
  const Scenario& scenario_;
  BlobOptions options_;
  Status status_;
  std::vector<CameraModel> cameras_;
  BlobSummary summary_;
};

// Whether the segment from `eye` to `point` passes through any capsule (world segments a–b,
// radii r) other than within `skin_m` of `point` itself (a marker sits on its own skin).
bool SegmentHitsCapsules(const Eigen::Vector3d& eye, const Eigen::Vector3d& point,
                         std::span<const Eigen::Vector3d> a, std::span<const Eigen::Vector3d> b,
                         std::span<const double> r, double skin_m);

}  // namespace mocap::sim
