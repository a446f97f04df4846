// The mocap-sim executable: writes every file of a scenario, same seed same bytes, and the files
// read back with the modules that consume them.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "mocap/v1/rig.pb.h"
#include "services/formats/c3d.h"
#include "services/model/skeleton_io.h"
#include "services/sim/blob_file.h"
#include "services/sim/scenario.h"
#include "tests/util/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::sim {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> Args(const fs::path& out, const std::string& scenario, const std::string& seed) {
  return {scenario, "--seed", seed, "--out", out.string(), "--seconds", "2", "--occlusion", "0.2",
          "--ghost-rate", "0.05"};
}

TEST(SimCli, WritesEveryFileAndTheyReadBack) {
  const fs::path out = testing::ScratchDir() / "gym";
  const testing::RunResult run = testing::Run(testing::Binary("mocap-sim"), Args(out, "gym", "4"));
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  for (const char* f : {"truth.c3d", "observed.c3d", "rig.json", "truth.skeleton.json",
                        "truth_joints.csv", "truth_labels.csv", "blobs.pb"})
    EXPECT_TRUE(fs::exists(out / f)) << f;

  Result<model::Skeleton> skeleton = model::ReadSkeleton(out / "truth.skeleton.json");
  ASSERT_TRUE(skeleton.ok()) << skeleton.status().message();
  EXPECT_EQ(skeleton->name(), "truth");
  EXPECT_EQ(skeleton->marker_count(), 41);

  Result<formats::C3dFile> truth = formats::ReadC3d(out / "truth.c3d");
  ASSERT_TRUE(truth.ok()) << truth.status().message();
  EXPECT_EQ(truth->point_count, 41);
  EXPECT_EQ(truth->frame_count, 240);
  EXPECT_EQ(truth->point_rate_hz, 120);
  EXPECT_EQ(truth->units, "mm");
  EXPECT_GE(truth->FindLabel("LFHD"), 0);

  // The same scenario in memory: the files hold its truth and its cloud.
  ScenarioOptions o;
  o.name = "gym";
  o.seed = 4;
  o.seconds = 2;
  o.occlusion = 0.2;
  o.ghost_rate = 0.05;
  const Scenario s = MakeScenario(o).value();
  const int lfhd = truth->FindLabel("LFHD");
  for (int f = 0; f < truth->frame_count; f += 37)
    EXPECT_LT((truth->PositionMetres(f, lfhd) - s.actors[0].Marker(f, skeleton->FindMarker("LFHD"))).norm(), 1e-6);

  Result<formats::C3dFile> observed = formats::ReadC3d(out / "observed.c3d");
  ASSERT_TRUE(observed.ok()) << observed.status().message();
  // truth_labels.csv names the truth of every present point of observed.c3d.
  std::istringstream labels(Slurp(out / "truth_labels.csv"));
  std::string line;
  std::getline(labels, line);
  EXPECT_EQ(line, "frame,point,marker");
  int rows = 0, ghosts = 0;
  while (std::getline(labels, line)) {
    int frame = 0, point = 0;
    char marker[64] = "";
    ASSERT_GE(std::sscanf(line.c_str(), "%d,%d,%63s", &frame, &point, marker), 2) << line;
    ASSERT_TRUE(observed->IsValid(frame, point)) << line;
    const ObservedPoint& p = s.observed[frame][point];
    EXPECT_LT((observed->PositionMetres(frame, point) - p.position).norm(), 1e-6);
    if (p.ghost()) {
      EXPECT_STREQ(marker, "");
      ++ghosts;
    } else {
      EXPECT_EQ(std::string(marker), "truth/" + s.actors[0].skeleton().marker(p.marker).name);
    }
    ++rows;
  }
  int64_t points = 0;
  for (const auto& cloud : s.observed) points += static_cast<int64_t>(cloud.size());
  EXPECT_EQ(rows, points);
  EXPECT_GT(ghosts, 0);

  std::istringstream joints(Slurp(out / "truth_joints.csv"));
  std::getline(joints, line);
  EXPECT_EQ(line, "frame,joint,x,y,z,valid");
  std::getline(joints, line);
  EXPECT_EQ(line.rfind("0,truth/Hips,", 0), 0u) << line;

  v1::CameraRig rig;
  ASSERT_TRUE(model::ReadJsonMessage(out / "rig.json", &rig).ok());
  EXPECT_EQ(rig.cameras_size(), 8);
  Result<std::vector<v1::BlobFrame>> blobs = ReadBlobFile(out / "blobs.pb");
  ASSERT_TRUE(blobs.ok()) << blobs.status().message();
  EXPECT_EQ(blobs->size(), 240u * 8u);
}

TEST(SimCli, SameSeedSameBytesOtherSeedOtherBytes) {
  const fs::path a = testing::ScratchDir() / "a", b = testing::ScratchDir() / "b",
                 c = testing::ScratchDir() / "c";
  ASSERT_EQ(testing::Run(testing::Binary("mocap-sim"), Args(a, "mixed", "7")).exit_code, 0);
  ASSERT_EQ(testing::Run(testing::Binary("mocap-sim"), Args(b, "mixed", "7")).exit_code, 0);
  ASSERT_EQ(testing::Run(testing::Binary("mocap-sim"), Args(c, "mixed", "8")).exit_code, 0);
  for (const char* f : {"truth.c3d", "observed.c3d", "rig.json", "actor1.skeleton.json",
                        "actor2.skeleton.json", "truth_joints.csv", "truth_labels.csv", "blobs.pb"}) {
    ASSERT_TRUE(fs::exists(a / f)) << f;
    EXPECT_EQ(Slurp(a / f), Slurp(b / f)) << f << " differs between two runs with one seed";
    EXPECT_NE(Slurp(a / f), Slurp(c / f)) << f << " is the same for two seeds";
  }
}

TEST(SimCli, ListAndBadInput) {
  const testing::RunResult list = testing::Run(testing::Binary("mocap-sim"), {"list"});
  EXPECT_EQ(list.exit_code, 0);
  for (const char* n : {"tpose", "gym", "walk", "reach", "head", "wand", "mixed"})
    EXPECT_NE(list.out.find(n), std::string::npos) << n;
  const fs::path out = testing::ScratchDir() / "bad";
  testing::RunResult bad = testing::Run(testing::Binary("mocap-sim"), {"dance", "--out", out.string()});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE((bad.out + bad.err).find("unknown scenario 'dance' (valid: tpose, gym"), std::string::npos)
      << bad.out << bad.err;
  bad = testing::Run(testing::Binary("mocap-sim"), {"gym", "--out", out.string(), "--ghost-rate", "3"});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE((bad.out + bad.err).find("--ghost-rate 3 out of range (0..1"), std::string::npos) << bad.err;
  bad = testing::Run(testing::Binary("mocap-sim"), {"gym", "--out", out.string(), "--cameras", "many"});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE((bad.out + bad.err).find("--cameras"), std::string::npos);
}

}  // namespace
}  // namespace mocap::sim
