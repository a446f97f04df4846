// Blender as the real client of mocap-tracker --bvh: Debian's Blender (deploy/install-deps.sh
// installs it) imports the BVH headless; the armature must have the skeleton's bones and parents,
// the action one keyframe per input frame, and every pose bone's head, in Blender's world, must
// sit on the joint centre that J.csv gives for that frame.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "services/formats/c3d.h"
#include "services/model/skeleton_io.h"
#include "tests/integration/tracker_test_support.h"

namespace mocap::testing {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

fs::path SourceDir() {
  const char* dir = std::getenv("MOCAP_SOURCE_DIR");
  return dir ? fs::path(dir) : fs::current_path();
}

// `blender` on the PATH, or empty.
fs::path FindBlender() {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':'))
    if (!dir.empty() && fs::exists(fs::path(dir) / "blender")) return fs::path(dir) / "blender";
  return {};
}

TEST(TrackerBlender, BlenderImportsTheBvhWithTheSkeletonAndItsMotion) {
  const fs::path blender = FindBlender();
  ASSERT_FALSE(blender.empty()) << "Blender is missing: deploy/install-deps.sh installs it";
  const fs::path dir = ScratchDir() / "walk";
  ASSERT_EQ(mocap::testing::Run(Binary("mocap-sim"), {"walk", "--seed", "3", "--seconds", "1", "--no-blobs", "--out",
                                      dir.string()}).exit_code, 0);
  const fs::path bvh = ScratchDir() / "take.bvh", joints_csv = ScratchDir() / "J.csv";
  const RunResult batch = mocap::testing::Run(Binary("mocap-tracker"),
                              {"--skeleton", (dir / "truth.skeleton.json").string(), "--input",
                               (dir / "observed.c3d").string(), "--joints", joints_csv.string(),
                               "--bvh", bvh.string()});
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  const formats::C3dFile input = formats::ReadC3d(dir / "observed.c3d").value();
  const int frames = input.frame_count;
  const std::vector<int> asked = {1, frames / 2, frames};  // Blender's frames start at 1

  const fs::path out = ScratchDir() / "blender.json";
  std::vector<std::string> args = {"-b", "--factory-startup", "--python",
                                   (SourceDir() / "tests/integration/tracker_blender_import.py").string(),
                                   "--", bvh.string(), out.string()};
  for (int f : asked) args.push_back(std::to_string(f));
  const RunResult run = mocap::testing::Run(blender, args, 300s);
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  ASSERT_TRUE(fs::exists(out)) << run.out << run.err;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["import"], nlohmann::json::array({"FINISHED"}));

  const model::Skeleton skeleton = model::ReadSkeleton(dir / "truth.skeleton.json").value();
  ASSERT_EQ(j["bones"].size(), static_cast<size_t>(skeleton.bone_count()));
  for (const auto& bone : j["bones"]) {
    const int b = skeleton.FindBone(bone["name"]);
    ASSERT_GE(b, 0) << bone["name"];
    const int parent = skeleton.bone(b).parent;
    EXPECT_EQ(bone["parent"], parent < 0 ? "" : skeleton.bone(parent).name) << bone["name"];
  }
  EXPECT_EQ(j["frame_range"][0].get<double>(), 1.0);
  EXPECT_EQ(j["frame_range"][1].get<double>(), static_cast<double>(frames));

  std::map<std::string, std::vector<Eigen::Vector3d>> joints;
  for (const auto& row : ReadCsvRows(joints_csv, "frame,joint,x,y,z,valid")) {
    auto& track = joints[row.at(1)];
    track.resize(frames);
    track[std::stoi(row[0])] = {std::stod(row[2]), std::stod(row[3]), std::stod(row[4])};
  }
  double worst = 0;
  for (int f : asked) {
    for (const auto& [name, head] : j["heads"][std::to_string(f)].items()) {
      const Eigen::Vector3d blender_head(head[0].get<double>(), head[1].get<double>(), head[2].get<double>());
      const Eigen::Vector3d truth = joints.at("truth/" + name)[f - 1];
      worst = std::max(worst, (blender_head - truth).norm());
    }
  }
  // Blender keeps single precision: a tenth of a millimetre is the same place.
  EXPECT_LT(worst, 1e-4) << "largest distance between a Blender bone head and J.csv, m";
}

}  // namespace
}  // namespace mocap::testing
