// Writing a scenario to a directory, what `mocap-sim SCENARIO --out DIR` does:
//   truth.c3d           labelled truth markers of every actor (mm, float; `<actor>:<marker>`
//                       labels when there are several actors, else the marker names)
//   observed.c3d        the observed cloud per frame: unlabelled slots P001..Pn, shuffled, with
//                       gaps and ghosts (a slot carries no identity from frame to frame)
//   rig.json            mocap.v1.CameraRig
//   truth.skeleton.json one actor; with K > 1 actors `actor1.skeleton.json` ... instead
//   truth_joints.csv    frame,joint,x,y,z,valid   joint = `<skeleton>/<bone>`, metres
//   truth_labels.csv    frame,point,marker        for observed.c3d; marker `<skeleton>/<marker>`,
//                       empty for a ghost
//   blobs.pb            per-camera blob frames (see blob_file.h)
// Same options, same bytes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "services/base/status.h"
#include "services/sim/blobs.h"
#include "services/sim/scenario.h"

namespace mocap::sim {

struct WriteOptions {
  // Write blobs.pb (the slowest file: every camera of every frame).
  bool blobs = true;
  BlobOptions blob_options;
};

struct WriteSummary {
  std::vector<std::filesystem::path> files;
  BlobSummary blobs;
  double seconds = 0;
};

// Creates `dir` if needed and writes every file; the error names the file.
Result<WriteSummary> WriteScenario(const Scenario& scenario, const std::filesystem::path& dir,
                                   const WriteOptions& options);

// The CSV texts on their own (for tests and tools).
std::string TruthJointsCsv(const Scenario& scenario);
std::string TruthLabelsCsv(const Scenario& scenario);

}  // namespace mocap::sim
