// Skeleton calibration from a free "gym motion" (paper section 4; Kirk, O'Brien & Forsyth 2005):
// from nothing but unlabelled 3D marker positions of a person moving their joints, a labelled
// skeleton model the tracker can follow. No hand measurements, no predefined marker positions,
// any articulated structure.
//
//   SkeletonCalibrator::Options options;
//   Result<SkeletonCalibration> calibration = CalibrateSkeleton(clouds, options);
//   if (!calibration.ok()) return calibration.status();
//   model::WriteSkeleton("actor.skeleton.json", calibration->skeleton);
//
// Steps: marker labelling (marker_labelling.h), clustering into bones (marker_clustering.h),
// structure and joints (joint_estimation.h), skeleton parameters (skeleton_parameters.h), naming
// and root (template_matching.h). With several sequences, each is calibrated and the one with the
// lowest score (joint cost plus bone-length inconsistency) is chosen (CalibrateBest).
#pragma once

#include <string>
#include <vector>

#include "calibrator/joint_estimation.h"
#include "calibrator/local_joint_frames.h"
#include "calibrator/marker_clustering.h"
#include "calibrator/marker_labelling.h"
#include "calibrator/marker_sequence.h"
#include "calibrator/skeleton_parameters.h"
#include "calibrator/template_matching.h"
#include "services/base/status.h"
#include "services/model/skeleton.h"

namespace mocap::calibrator {

struct SkeletonCalibrationOptions {
  // The labelling keeps tracks down to 3 % of the take (its own default: 10 %): a marker lost
  // while its bone turns (a finger marker in the wrist's two seconds of a gym) comes out in
  // pieces, the short ones hold all the evidence that the joint turned, and the calibrator merges
  // them into their marker or drops them (track_pieces.h).
  MarkerLabellingOptions labelling = {.min_coverage = 0.03};
  MarkerClusteringOptions clustering;
  JointEstimationOptions joints;
  SkeletonParametersOptions parameters;
  LocalJointFramesOptions local_frames;
  // A joint whose cost on the samples exceeds this is not a joint: the bones on its far side are
  // left out (a ghost track, a loose marker), metres RMS.
  double max_joint_cost_m = 0.025;
  // ... or this many times the recording's one-bone residual (MarkerClusteringSummary::
  // one_bone_fit_m) when that is larger: a joint cannot fit better than the markers of one bone
  // fit themselves, and real soft tissue leaves centimetres where the simulator leaves millimetres.
  double max_joint_cost_per_bone_fit = 3.0;
  // A joint between two bones with frames that turns less than this (RMS, radians) is no joint:
  // soft tissue split one bone in two, and they are merged.
  double min_joint_rotation_rad = 0.08;
  // ... and so is a joint whose two bones, fitted as one rigid body, leave at most this many
  // times the joint's own cost (the union's worst-marker RMS residual against the joint's RMS
  // residual): a rigid union that fits
  // nearly as well as the joint needs no joint. A joint that turns leaves its union centimetres
  // (on 85_12 and 01_01 every limb joint 3-10 times its cost, the lumbar joint of 85_12 1.87
  // times); the pieces of a trunk that the motion barely bends 1.6-1.7 (01_01). 0: off.
  double still_joint_union_ratio = 1.75;
  // Two tracks of one bone never seen together whose places on the bone are this close are one
  // marker the labelling lost through an occlusion, metres (marker sets keep markers several
  // centimetres apart).
  double split_track_radius_m = 0.015;
  // Whether a skeleton may leave out bones that join it nowhere (their markers then unused, and
  // warned about); false: that is an error, the tree does not fit the data.
  bool allow_unattached_bones = false;
  // Fewer frames than this is an error, seconds of motion.
  double min_duration_s = 2.0;
  // Largest marker displacement below which the sequence has no motion, metres.
  double min_motion_m = 0.05;
  // Whether to name the bones after the humanoid template (false: generic names).
  bool use_template = true;
};

// The joint moving one output bone (named after it), over the sequence.
struct JointTrajectory {
  std::string bone;
  std::string parent;
  std::vector<Eigen::Vector3d> world;  // per frame; MissingPoint() where undetermined
  double cost_m = 0;                   // RMS residual of the all-frame solve
};

struct SkeletonCalibrationSummary {
  std::string source;
  MarkerLabellingSummary labelling;
  MarkerClusteringSummary clustering;
  SkeletonParametersSummary parameters;
  TemplateMatch naming;
  // Joints of a not quite rigid bone (one trunk) re-solved in the frame of its piece next to them.
  LocalJointFramesSummary local_frames;
  // Joint costs of the structure search (sample frames), metres, per tree edge.
  std::vector<double> sample_costs;
  // Mean all-frame joint cost (metres) and mean std of the joint-to-joint distances (metres).
  double joint_cost_m = 0;
  double length_inconsistency_m = 0;
  // The score used to choose among sequences (lower is better), millimetres.
  double score = 0;
  // Tracks found to be one marker seen in turns (never together, one place on their bone) and
  // merged after clustering, pieces merged across bones, and short pieces that merged with
  // nothing and were dropped (track_pieces.h).
  int merged_split_tracks = 0;
  // Tracks of a bone hidden whole, joined to the tracks before the gap before clustering: by the
  // bone's shape (MergePiecesByShape) or, where the shape is symmetric, by the least turn of the
  // bone across the gap (MergePiecesByTurn).
  int merged_shape_pieces = 0;
  // Samples left out of the tracks of bones that joined the skeleton nowhere because they lay far
  // from the bone's cheapest joint with the tree (another marker's samples on a track); the
  // structure was grown again without them.
  int samples_off_their_joint = 0;
  // Labelled markers that no bone of the skeleton uses.
  std::vector<int> unused_markers;
  // Of those, the tracks seen in too few frames to show which bone they move with (fewer than
  // MarkerClusteringOptions::min_overlap_frames: a ghost), left out before the structure.
  std::vector<int> rare_tracks;
  double seconds = 0;
  std::vector<std::string> warnings;
};

struct SkeletonCalibration {
  model::Skeleton skeleton;
  SkeletonCalibrationSummary summary;
  LabelledSequence labelled;
  // Per labelled marker: output bone index and model marker name ("" and -1 when unused).
  std::vector<int> bone_of_marker;
  std::vector<std::string> model_marker_of;
  std::vector<JointTrajectory> joints;
};

// Progress callback: a step name and a fraction 0..1 of the whole calibration.
using CalibrationProgress = void (*)(const std::string& step, double fraction, void* context);

// When the calibration is refused, `refused` (if given) receives the summary of the steps that
// ran (labelling, clustering, the joints tried, warnings), for the report.
Result<SkeletonCalibration> CalibrateSkeleton(const PointCloudSequence& clouds,
                                              const SkeletonCalibrationOptions& options,
                                              CalibrationProgress progress = nullptr,
                                              void* progress_context = nullptr,
                                              SkeletonCalibrationSummary* refused = nullptr);

// Steps 2-5 from marker trajectories that already have one identity each over the sequence (the
// output of LabelMarkers, or trusted labels): clustering, structure and joints, parameters,
// naming. `source` names the input in messages.
Result<SkeletonCalibration> CalibrateTrajectories(LabelledSequence trajectories,
                                                  const std::string& source,
                                                  const SkeletonCalibrationOptions& options,
                                                  CalibrationProgress progress = nullptr,
                                                  void* progress_context = nullptr,
                                                  SkeletonCalibrationSummary* refused = nullptr);

// Calibrates every sequence; `chosen` receives the index of the best (or `choose` when >= 0).
// Failed sequences keep their Status; the call fails only when every sequence failed.
struct MultiCalibration {
  std::vector<Result<SkeletonCalibration>> results;
  // Per sequence: what the steps found before a refusal (empty for a calibrated sequence).
  std::vector<SkeletonCalibrationSummary> refused;
  int chosen = -1;
};
MultiCalibration CalibrateBest(const std::vector<PointCloudSequence>& sequences,
                               const SkeletonCalibrationOptions& options, int choose = -1,
                               CalibrationProgress progress = nullptr,
                               void* progress_context = nullptr);

}  // namespace mocap::calibrator
