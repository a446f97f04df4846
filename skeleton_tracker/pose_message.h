// From the tracker's ActorFrame to the bus's mocap.v1.SkeletonPose (pose.proto): root pose, the
// joint rotation of every bone, every bone's world pose, and one MarkerLabel per model marker
// (the labelled point's index in the MarkerFrame, or -1 and the model position for a virtual
// marker) with its confidence.
#pragma once

#include "mocap/v1/markers.pb.h"
#include "mocap/v1/pose.pb.h"
#include "services/model/skeleton.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {

// Fills `out` (reusing its storage) for `skeleton`'s actor; the header is copied from `input`'s
// (frame number, capture time, earlier stages) for the publisher to stamp.
void ToSkeletonPose(const model::Skeleton& skeleton, const ActorFrame& frame,
                    const v1::Header& input, v1::SkeletonPose* out);

}  // namespace mocap::tracker
