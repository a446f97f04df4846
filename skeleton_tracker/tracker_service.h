// The tracker's live service shell: subscribes to `markers` (mocap.v1.MarkerFrame), runs the core
// on every frame in arrival order, and publishes one mocap.v1.SkeletonPose per loaded skeleton on
// `pose.<actor>` (tracking=false while an actor is lost), with the runtime's status heartbeat on
// `status.<name>` carrying rates, drops, the capture->tracker latency and the core's time per
// frame ("track") and per stage ("track.prepare", "track.prediction", "track.clique_search",
// "track.pruning", "track.fill_in", "track.posture"). Control: reset forgets every track.
//
// Frames are tracked in arrival order exactly as the batch mode tracks a file's frames, so the
// same points in the same order give the same labels and joints live and in batch (a frame lost
// on the bus is a frame the live tracker never saw, and the two then differ from there on).
// A payload on `markers` that does not parse is counted (malformed) and skipped; a frame the
// core refuses (too many points) publishes every actor with tracking=false and is counted.
#pragma once

namespace mocap::tracker {

// Runs the service until SIGINT/SIGTERM or a shutdown command; returns the exit code.
int RunTrackerService(int argc, const char* const* argv);

}  // namespace mocap::tracker
