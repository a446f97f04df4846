// mocap-tracker: the skeleton tracker. With --input it runs as the batch tool of DESIGN.md over a
// C3D file; without, as the live service (subscribes to `markers`, publishes `pose.<actor>`).
//
//   mocap-tracker --skeleton actor1.skeleton.json --skeleton actor2.skeleton.json
//       --input take.c3d --labels L.csv --joints J.csv --output labelled.c3d --bvh take.bvh
// (two actors: take.actor1.bvh and take.actor2.bvh; see tracker_batch.h)
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include <cstring>

#include "skeleton_tracker/tracker_batch.h"
#include "skeleton_tracker/tracker_service.h"

int main(int argc, char** argv) {
  bool batch = false;
  for (int i = 1; i < argc; ++i) batch |= std::strcmp(argv[i], "--input") == 0 ||
                                          std::strncmp(argv[i], "--input=", 8) == 0;
  if (!batch) return mocap::tracker::RunTrackerService(argc, argv);
  CLI::App app{"mocap-tracker: label marker clouds and fit skeletons, several actors at once"};
  mocap::tracker::BatchOptions options;
  std::vector<std::string> skeletons;
  std::string input, labels, joints, output, bvh;
  app.add_option("--skeleton", skeletons, "skeleton file (<actor>.skeleton.json), one per actor")
      ->required();
  app.add_option("--input", input, "batch mode: C3D file of unlabelled points");
  app.add_option("--labels", labels, "batch: write frame,point,marker CSV");
  app.add_option("--joints", joints, "batch: write frame,joint,x,y,z,valid CSV");
  app.add_option("--output", output, "batch: write labelled C3D (<skeleton>:<marker>)");
  app.add_option("--bvh", bvh, "batch: write BVH (Y up, cm); several actors: OUT.<skeleton>.bvh each");
  CLI11_PARSE(app, argc, argv);
  for (const auto& s : skeletons) options.skeletons.emplace_back(s);
  options.input = input;
  options.labels_csv = labels;
  options.joints_csv = joints;
  options.output_c3d = output;
  options.output_bvh = bvh;
  mocap::tracker::BatchSummary summary;
  const mocap::Status status = mocap::tracker::RunBatch(options, &summary);
  if (!status.ok()) {
    std::cerr << "mocap-tracker: " << status.message() << "\n";
    return 1;
  }
  for (size_t a = 0; a < summary.actors.size(); ++a)
    std::fprintf(stderr, "%s: tracked %d of %d frames, %.1f markers labelled per frame\n",
                 summary.actors[a].c_str(), summary.tracked_frames[a], summary.frames,
                 summary.frames ? double(summary.labelled_markers[a]) / summary.frames : 0.0);
  std::fprintf(stderr, "%d frames in %.2f s, %.0f us per frame (worst %.0f)\n", summary.frames,
               summary.seconds, summary.mean_frame_us, summary.worst_frame_us);
  if (summary.frame_errors)
    std::fprintf(stderr, "%d frames refused, first: %s\n", summary.frame_errors,
                 summary.first_error.c_str());
  return 0;
}
