// Step 3 of skeleton calibration, the all-frame solve for bones without a frame of their own.
//
// A bone with two markers (a thigh with LTHI and LKNE, a shin, an upper arm) has no orientation
// from its markers alone. GrowStructure gives it one from its markers plus the joint centres
// found so far (virtual markers), joint by joint down the limb, so that an error in one joint
// (a hip centre off by soft tissue) bends the frame of the next bone and biases every joint
// below it. Here every limb section made of such bones is solved at once, over all frames, by
// nonlinear least squares (Ceres, Huber loss for soft tissue): unknowns are each bone's pose per
// frame and the constants (its markers in its frame, each joint centre in the frames of both
// its bones); residuals are the markers seen and, for every joint, the two bones' versions of
// its centre, which must coincide. A bone's pose then draws on all its markers and both its
// joints, and each joint on every bone of the limb. Bones with three or more markers keep the
// frames their markers give; what the data leave free (a hinge's centre along its axis, a bone
// hidden in a frame) is held by weak priors towards the start.
//
// Off by default (JointEstimationOptions::refine_chains). Measured on the studio's gym (full41,
// seed 1): without soft tissue it brings the ankles from 10-12 mm to 1-4 mm, but with the 2 mm
// wobble the per-frame poses of a section go wrong where its markers are hidden (hips 10-20 mm
// per frame) and the solve takes 7-60 s instead of well under one, so the calibrator solves a
// foot on a shin in the foot's own frame instead (GrowStructure).
#pragma once

#include <vector>

#include "calibrator/bone_motion.h"
#include "calibrator/marker_sequence.h"

namespace mocap::calibrator {

struct JointEstimate;  // joint_estimation.h

struct ChainRefinementOptions {
  // Scale of the Huber loss on the marker and joint residuals, metres: skin moves a marker by a
  // few millimetres, a mislabelled point by centimetres.
  double huber_m = 0.006;
  // Weight of the pull of each frame's pose towards its start (per radian and per metre), which
  // holds a bone whose markers are hidden; small against the unit weight of the data.
  double pose_prior = 1e-3;
  // Weight of the pull of the constants towards their start, summed over the frames: it fixes
  // what the data leave free (a hinge's centre along its axis).
  double constant_prior = 1e-3;
  int max_iterations = 100;
  // A limb section of more bones than this is left as GrowStructure solved it.
  int max_bones = 4;
};

struct ChainRefinementSummary {
  // Limb sections solved, and their RMS residual (markers and joints) before and after, metres.
  int sections = 0;
  double rms_before_m = 0;
  double rms_after_m = 0;
};

// `bones`: each cluster's own motion (rigid when its markers give a frame); `frame_of`: the
// frames GrowStructure used (virtual markers included), updated for the bones solved here;
// `joints`: the tree's joints (bone_a the parent), whose constants and `world` are updated
// where a bone without its own frame takes part. A joint with a one-marker bone is left as is.
ChainRefinementSummary RefineChains(const LabelledSequence& sequence,
                                    const std::vector<BoneMotion>& bones,
                                    const ChainRefinementOptions& options,
                                    std::vector<BoneMotion>* frame_of,
                                    std::vector<JointEstimate>* joints);

}  // namespace mocap::calibrator
