// The tracker's batch mode: the same core as the live service, fed the frames of a C3D file in
// order, each frame's valid points in the file's POINT order (the slot carries no identity for
// the tracker; evaluations shuffle the points of every frame). Writes the files of DESIGN.md's
// contract:
//   L.csv   frame,point,marker — one row per present input point per frame; marker is
//           <skeleton>/<model marker>, empty for a point left unlabelled;
//   J.csv   frame,joint,x,y,z,valid — every joint centre (the origin of every bone) of every
//           skeleton in metres, joint <skeleton>/<bone>, valid 1 while the actor is tracked;
//   OUT.c3d one point per model marker per actor, labelled <skeleton>:<marker> (the colon is
//           the usual C3D subject prefix, as in "Male:LFHD"), in mm, float; the measured point
//           where the marker was labelled, missing (residual -1) where it was occluded, so the
//           file holds measurements only, never the model's virtual markers;
//   OUT.bvh one BVH per actor (BvhPathForActor: OUT.bvh itself for one actor, OUT.<skeleton>.bvh
//           for several), one frame per input frame: the skeleton's bones as BVH joints in
//           depth-first order, Y up, centimetres (see services/formats/bvh.h). Every BVH joint
//           frame is parallel to the world at rest (offsets are the rest pose turned into world
//           axes), so the file's forward kinematics reproduces J.csv's joint centres; a leaf's
//           End Site points along its markers (or on along its parent) by the bone's length.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "services/base/status.h"
#include "skeleton_tracker/tracker_options.h"

namespace mocap::tracker {

struct BatchOptions {
  // One skeleton file per actor; the actor's name is the file name without .skeleton.json.
  std::vector<std::filesystem::path> skeletons;
  std::filesystem::path input;
  // Outputs; an empty path is not written.
  std::filesystem::path labels_csv;
  std::filesystem::path joints_csv;
  std::filesystem::path output_c3d;
  std::filesystem::path output_bvh;
  TrackerOptions tracker;
};

struct BatchSummary {
  int frames = 0;
  // Frames in which the tracker refused the input (the error of the first in first_error).
  int frame_errors = 0;
  std::string first_error;
  // Per actor: name, frames tracked, and labelled markers over all frames.
  std::vector<std::string> actors;
  std::vector<int> tracked_frames;
  std::vector<int64_t> labelled_markers;
  double seconds = 0;
  double mean_frame_us = 0;
  double worst_frame_us = 0;
};

// Where the BVH of `actor` goes when the batch tracks `actor_count` actors and --bvh is `bvh`:
// `bvh` itself for one actor; for several, the extension replaced by .<actor>.bvh
// (take.bvh -> take.alice.bvh, take.bob.bvh).
std::filesystem::path BvhPathForActor(const std::filesystem::path& bvh, const std::string& actor,
                                      int actor_count);

// Runs the batch. Errors name the file (unreadable skeleton, C3D, an output that cannot be
// written); a frame the tracker refuses is counted in the summary, not fatal.
Status RunBatch(const BatchOptions& options, BatchSummary* summary);

}  // namespace mocap::tracker
