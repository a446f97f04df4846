// What the calibrator's tests on real recordings (PROVENANCE.md of the data directory) share: a
// file's trajectories with the identities its labels give (to test the steps after labelling on
// their own; the calibrator itself never sees labels), its clouds with the points of every frame
// shuffled (the whole pipeline as a user runs it), what a calibration found printed by label, and
// CMU 01_01 calibrated once per run, and the skeleton Vicon fitted to its subject (01.asf) posed by
// Vicon's solved angles (01_01.amc) to compare joint centres with.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "calibrator/skeleton_calibrator.h"

namespace mocap::calibrator {

// The file's trajectories with the identities its labels give (testing steps 2-5 only).
struct LabelledFile {
  LabelledSequence sequence;
  std::vector<std::string> labels;  // per marker, without a "Subject:" prefix
};

Result<LabelledFile> LabelledFromFile(const std::filesystem::path& path);

// The file's clouds with the points of every frame in a new pseudo-random order.
Result<PointCloudSequence> ShuffledClouds(const std::filesystem::path& path, uint64_t seed);

// The tree with, per bone, the labels of its markers (from the labelled route).
std::string TreeWithLabels(const SkeletonCalibration& c, const std::vector<std::string>& labels);

// The clustering, the bones and the warnings of a calibration, on standard output.
void PrintSummary(const SkeletonCalibration& c);

// Each marker whose file label is in `bone_of` is on the calibrated bone named there.
void ExpectMarkersOnBones(const SkeletonCalibration& c, const std::vector<std::string>& labels,
                          const std::map<std::string, std::string>& bone_of);

// 01_01 calibrated from its points shuffled in every frame (seed 101), once per run: the tests
// that read it share the one calibration. nullptr (and a test failure) when it fails.
const SkeletonCalibration* Cmu0101FromClouds(const std::string& path);

// An ASF skeleton posed by an AMC file (Acclaim's formats, as CMU's database writes them): per AMC
// frame (the k-th one, C3D frame k), the far end of every ASF bone by its name ("lclavicle" ends
// at the shoulder, "lhumerus" at the elbow, "lfemur" at the knee), in metres in the ASF's own
// axes (y up; PROVENANCE.md: metres = length / 0.45 * 0.0254), and "root" for the root's place.
using AsfPose = std::map<std::string, Eigen::Vector3d>;
Result<std::vector<AsfPose>> PoseAsf(const std::filesystem::path& asf,
                                     const std::filesystem::path& amc);

}  // namespace mocap::calibrator
