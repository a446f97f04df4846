// mocap-tracker --bvh: the batch tool's BVH, read back with the BVH reader, has the skeleton's
// hierarchy, one frame per input frame, and motion whose forward kinematics puts every joint
// centre where J.csv (written in the same run) says it is.
#include <gtest/gtest.h>

#include <map>

#include "services/formats/bvh.h"
#include "services/formats/c3d.h"
#include "services/model/skeleton_io.h"
#include "tests/integration/tracker_test_support.h"

namespace mocap::testing {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// World positions (metres, Z up) of every BVH joint in `frame`: the file's own forward
// kinematics, undoing the Y-up centimetres of the tracker's output.
std::vector<Eigen::Vector3d> BvhJointPositions(const formats::BvhFile& bvh, int frame) {
  using formats::BvhChannel;
  const std::vector<double>& row = bvh.frames[frame];
  std::vector<Eigen::Vector3d> position(bvh.joints.size());
  std::vector<Eigen::Matrix3d> rotation(bvh.joints.size());
  auto value = [&](int j, BvhChannel c) {
    const int i = bvh.ChannelIndex(j, c);
    return i < 0 ? 0.0 : row[i];
  };
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    const formats::BvhJoint& joint = bvh.joints[j];
    const int jj = static_cast<int>(j);
    const Eigen::Matrix3d local = formats::RotationFromEulerZxyDegrees(
        {value(jj, BvhChannel::kZrotation), value(jj, BvhChannel::kXrotation), value(jj, BvhChannel::kYrotation)});
    if (joint.parent < 0) {
      position[j] = joint.offset + Eigen::Vector3d(value(jj, BvhChannel::kXposition),
                                                   value(jj, BvhChannel::kYposition),
                                                   value(jj, BvhChannel::kZposition));
      rotation[j] = local;
    } else {
      position[j] = position[joint.parent] + rotation[joint.parent] * joint.offset;
      rotation[j] = rotation[joint.parent] * local;
    }
  }
  const Eigen::Matrix3d to_z_up = formats::ZUpToYUp().transpose();
  for (auto& p : position) p = to_z_up * p / 100.0;
  return position;
}

// J.csv as joint -> per frame position.
std::map<std::string, std::vector<Eigen::Vector3d>> ReadJoints(const fs::path& path, int frames) {
  std::map<std::string, std::vector<Eigen::Vector3d>> joints;
  for (const auto& row : ReadCsvRows(path, "frame,joint,x,y,z,valid")) {
    auto& track = joints[row.at(1)];
    track.resize(frames);
    track[std::stoi(row.at(0))] = {std::stod(row.at(2)), std::stod(row.at(3)), std::stod(row.at(4))};
  }
  return joints;
}

// Checks one actor's BVH against its skeleton file and J.csv.
void ExpectBvhMatches(const fs::path& bvh_path, const fs::path& skeleton_path, const fs::path& joints_csv,
                      const formats::C3dFile& input) {
  SCOPED_TRACE(bvh_path.string());
  Result<formats::BvhFile> bvh = formats::ReadBvh(bvh_path);
  ASSERT_TRUE(bvh.ok()) << bvh.status().message();
  Result<model::Skeleton> skeleton = model::ReadSkeleton(skeleton_path);
  ASSERT_TRUE(skeleton.ok()) << skeleton.status().message();
  const std::string actor = model::SkeletonNameFromPath(skeleton_path);

  // Hierarchy: every bone once, with its parent, parents first.
  ASSERT_EQ(bvh->joints.size(), static_cast<size_t>(skeleton->bone_count()));
  for (size_t j = 0; j < bvh->joints.size(); ++j) {
    const formats::BvhJoint& joint = bvh->joints[j];
    const int bone = skeleton->FindBone(joint.name);
    ASSERT_GE(bone, 0) << joint.name;
    const int parent = skeleton->bone(bone).parent;
    if (parent < 0) {
      EXPECT_EQ(joint.parent, -1) << joint.name;
      EXPECT_EQ(joint.channels.size(), 6u);
    } else {
      ASSERT_GE(joint.parent, 0) << joint.name;
      ASSERT_LT(joint.parent, static_cast<int>(j)) << joint.name;
      EXPECT_EQ(bvh->joints[joint.parent].name, skeleton->bone(parent).name) << joint.name;
      // Offsets are the rest pose in centimetres: as long as the model's joint offsets.
      EXPECT_NEAR(joint.offset.norm(), 100 * skeleton->bone(bone).rest_offset.norm(), 1e-4) << joint.name;
    }
    EXPECT_EQ(joint.end_site.has_value(), skeleton->bone(bone).children.empty()) << joint.name;
  }
  // Motion: one frame per input frame at the input's rate.
  ASSERT_EQ(bvh->frames.size(), static_cast<size_t>(input.frame_count));
  EXPECT_NEAR(bvh->frame_time_s, 1.0 / input.point_rate_hz, 1e-6);

  const auto joints = ReadJoints(joints_csv, input.frame_count);
  double worst = 0;
  for (int f = 0; f < input.frame_count; ++f) {
    const std::vector<Eigen::Vector3d> positions = BvhJointPositions(*bvh, f);
    for (size_t j = 0; j < bvh->joints.size(); ++j) {
      const auto it = joints.find(actor + "/" + bvh->joints[j].name);
      ASSERT_NE(it, joints.end()) << bvh->joints[j].name;
      worst = std::max(worst, (positions[j] - it->second[f]).norm());
    }
  }
  // J.csv has micrometres, the BVH 1e-6 cm and 1e-6 degrees: agreement to 0.05 mm means the same
  // motion, where a wrong axis, order or rest rotation is off by centimetres.
  EXPECT_LT(worst, 5e-5) << "largest joint-centre difference between BVH and J.csv, m";
}

TEST(TrackerBvh, OneActorReadsBackWithTheSkeletonsHierarchyAndJcsvMotion) {
  const fs::path dir = ScratchDir() / "walk";
  const RunResult sim = mocap::testing::Run(Binary("mocap-sim"), {"walk", "--seed", "3", "--seconds", "1", "--no-blobs",
                                                  "--out", dir.string()});
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const fs::path bvh = ScratchDir() / "take.bvh", joints = ScratchDir() / "J.csv";
  const RunResult batch = mocap::testing::Run(Binary("mocap-tracker"),
                              {"--skeleton", (dir / "truth.skeleton.json").string(), "--input",
                               (dir / "observed.c3d").string(), "--joints", joints.string(), "--bvh",
                               bvh.string()});
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  const formats::C3dFile input = formats::ReadC3d(dir / "observed.c3d").value();
  ExpectBvhMatches(bvh, dir / "truth.skeleton.json", joints, input);
}

TEST(TrackerBvh, SeveralActorsGetOneFileEachNamedAfterTheSkeleton) {
  const fs::path dir = ScratchDir() / "walk2";
  const RunResult sim = mocap::testing::Run(Binary("mocap-sim"), {"walk", "--seed", "4", "--seconds", "0.5", "--actors",
                                                  "2", "--no-blobs", "--out", dir.string()});
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const fs::path joints = ScratchDir() / "J.csv";
  const RunResult batch = mocap::testing::Run(Binary("mocap-tracker"),
                              {"--skeleton", (dir / "actor1.skeleton.json").string(), "--skeleton",
                               (dir / "actor2.skeleton.json").string(), "--input",
                               (dir / "observed.c3d").string(), "--joints", joints.string(), "--bvh",
                               (ScratchDir() / "take.bvh").string()});
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  EXPECT_FALSE(fs::exists(ScratchDir() / "take.bvh"));
  const formats::C3dFile input = formats::ReadC3d(dir / "observed.c3d").value();
  for (const std::string actor : {"actor1", "actor2"})
    ExpectBvhMatches(ScratchDir() / ("take." + actor + ".bvh"), dir / (actor + ".skeleton.json"),
                     joints, input);
}

TEST(TrackerBvh, AnUnwritableBvhIsAnErrorNamingIt) {
  const fs::path dir = ScratchDir() / "walk";
  ASSERT_EQ(mocap::testing::Run(Binary("mocap-sim"), {"walk", "--seed", "3", "--seconds", "0.2", "--no-blobs", "--out",
                                      dir.string()}).exit_code, 0);
  const std::string bad = (ScratchDir() / "no" / "such" / "dir" / "take.bvh").string();
  const RunResult batch = mocap::testing::Run(Binary("mocap-tracker"),
                              {"--skeleton", (dir / "truth.skeleton.json").string(), "--input",
                               (dir / "observed.c3d").string(), "--bvh", bad});
  EXPECT_EQ(batch.exit_code, 1);
  EXPECT_NE(batch.err.find(bad), std::string::npos) << batch.err;
}

}  // namespace
}  // namespace mocap::testing
