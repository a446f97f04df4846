// The calibrator's input from the live bus: the `markers` topic (a reconstructor, `mocap-sim
// --live`, `mocap-c3d play`) recorded for the length of a gym motion, as the same unordered point
// clouds a C3D file gives (c3d_input.h). Labels and the order of points are dropped; frames the
// publisher numbered but that never arrived become empty frames, so the clouds keep their timing.
//
//   LiveCaptureOptions o;
//   o.endpoint = "tcp://127.0.0.1:6300";
//   o.seconds = 20;
//   Result<PointCloudSequence> clouds = CaptureMarkers(o, &stop);
#pragma once

#include <atomic>
#include <string>

#include "calibrator/marker_sequence.h"
#include "services/base/status.h"

namespace mocap::calibrator {

struct LiveCaptureOptions {
  // Endpoint of the `markers` publisher.
  std::string endpoint;
  std::string topic = "markers";
  // Length of the capture from the first frame, seconds.
  double seconds = 20;
  // How long to wait for the first frame before giving up, seconds.
  double first_frame_timeout_s = 10;
  // Silence after which the recording ends early (the publisher stopped), seconds.
  double idle_timeout_s = 2;
  // Frame rate assumed when the frames carry no usable capture times.
  double default_rate_hz = 120;
};

struct LiveCaptureSummary {
  int frames_received = 0;
  // Frames numbered by the publisher that never arrived (recorded as empty frames).
  int frames_missing = 0;
  // Points dropped for non-finite coordinates.
  int bad_points = 0;
  // Whether the publisher fell silent before the asked length was recorded.
  bool ended_early = false;
};

// Records `markers` until `options.seconds` of frames have arrived, the publisher falls silent
// for `idle_timeout_s`, or `stop` becomes true.
// Fails when no frame arrives within `first_frame_timeout_s`.
Result<PointCloudSequence> CaptureMarkers(const LiveCaptureOptions& options,
                                          const std::atomic<bool>* stop = nullptr,
                                          LiveCaptureSummary* summary = nullptr);

}  // namespace mocap::calibrator
