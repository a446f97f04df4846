// The scenario as the bus sees it: a frame of the observed cloud as the mocap.v1.MarkerFrame a
// reconstructor publishes on `markers`, and the truth markers as a labelled MarkerFrame (for the
// optional `truth.markers` topic). `mocap-sim --live` publishes these; tests and the demo build
// the same messages to compare against.
//
// Point i of the MarkerFrame is Scenario::observed[frame][i] (the order is the shuffled order,
// so a consumer that scores labels joins on the index); labels are empty, cameras empty,
// residual_m = the scenario's marker noise.
#pragma once

#include <cstdint>

#include "mocap/v1/markers.pb.h"
#include "services/sim/scenario.h"

namespace mocap::sim {

// Fills `out` (reusing its storage) with frame `frame` of the observed cloud. The header gets
// frame_number = `frame_number` and capture_time_ns = `capture_time_ns`; the publisher stamps
// sequence, stage and source.
void ObservedMarkerFrame(const Scenario& scenario, int frame, int64_t frame_number,
                         int64_t capture_time_ns, v1::MarkerFrame* out);

// Every truth marker of every actor (no noise, no gaps, no ghosts), labelled `<actor>/<marker>`.
void TruthMarkerFrame(const Scenario& scenario, int frame, int64_t frame_number,
                      int64_t capture_time_ns, v1::MarkerFrame* out);

}  // namespace mocap::sim
