// The tracker's live service shell: subscribes to `markers` (mocap.v1.MarkerFrame), runs the core
// on every frame in arrival order, and publishes one mocap.v1.SkeletonPose per loaded skeleton on
// `pose.<actor>` (tracking=false while an actor is lost), with the runtime's status heartbeat on
// `status.<name>` carrying rates, drops, the capture->tracker latency and the core's time per
// frame. Control: reset forgets every track.
#pragma once

namespace mocap::tracker {

// Runs the service until SIGINT/SIGTERM or a shutdown command; returns the exit code.
int RunTrackerService(int argc, const char* const* argv);

}  // namespace mocap::tracker
