// mocap-tracker live, as real processes on loopback TCP:
//  - batch and live give the same answer on the same frames: a sim scenario's observed.c3d is
//    tracked by the batch tool, and the same file is played onto `markers` by `mocap-c3d play
//    --no-shuffle` (the valid points of each frame in POINT order, exactly the batch tool's
//    input order) into a live `mocap-tracker`; every pose.<actor> must carry the labels of L.csv
//    and the joint centres of J.csv, frame by frame;
//  - the service: a pose on pose.<actor> for every skeleton and every frame, status heartbeats
//    with the tracker's stage times, malformed and hostile `markers` payloads survived and
//    counted, SIGTERM obeyed within a second.
#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <limits>
#include <map>
#include <set>

#include "mocap/v1/markers.pb.h"
#include "mocap/v1/pose.pb.h"
#include "services/formats/c3d.h"
#include "services/formats/tools/c3d_marker_frames.h"
#include "services/runtime/clock.h"
#include "tests/integration/tracker_test_support.h"

namespace mocap::testing {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// A scenario written by mocap-sim with `actors` actors; the skeleton files are returned.
std::vector<fs::path> WriteScenario(const fs::path& dir, int actors, const std::string& seconds) {
  const RunResult sim = mocap::testing::Run(Binary("mocap-sim"), {"walk", "--seed", "9", "--seconds", seconds, "--actors",
                                                  std::to_string(actors), "--no-blobs", "--out", dir.string()});
  EXPECT_EQ(sim.exit_code, 0) << sim.err;
  std::vector<fs::path> skeletons;
  if (actors == 1) return {dir / "truth.skeleton.json"};
  for (int a = 1; a <= actors; ++a) skeletons.push_back(dir / ("actor" + std::to_string(a) + ".skeleton.json"));
  return skeletons;
}

std::vector<std::string> SkeletonArgs(const std::vector<fs::path>& skeletons) {
  std::vector<std::string> args;
  for (const auto& s : skeletons) args.insert(args.end(), {"--skeleton", s.string()});
  return args;
}

// Per frame: POINT index -> "<skeleton>/<marker>" for every labelled point.
using FrameLabels = std::vector<std::map<int, std::string>>;
// Per "<skeleton>/<bone>": per frame (position, valid).
using Joints = std::map<std::string, std::vector<std::pair<Eigen::Vector3d, bool>>>;

TEST(TrackerLive, LiveGivesTheBatchLabelsAndJointsFrameByFrame) {
  const fs::path dir = ScratchDir() / "walk";
  const std::vector<fs::path> skeletons = WriteScenario(dir, 2, "1.5");
  const fs::path observed = dir / "observed.c3d";
  const formats::C3dFile file = formats::ReadC3d(observed).value();
  const int frames = file.frame_count;
  ASSERT_GT(frames, 100);

  // Batch.
  const fs::path labels_csv = ScratchDir() / "L.csv", joints_csv = ScratchDir() / "J.csv";
  std::vector<std::string> batch_args = SkeletonArgs(skeletons);
  batch_args.insert(batch_args.end(), {"--input", observed.string(), "--labels", labels_csv.string(),
                                       "--joints", joints_csv.string()});
  const RunResult batch = mocap::testing::Run(Binary("mocap-tracker"), batch_args);
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  FrameLabels batch_labels(frames);
  for (const auto& row : ReadCsvRows(labels_csv, "frame,point,marker"))
    if (row.size() > 2 && !row[2].empty()) batch_labels[std::stoi(row[0])][std::stoi(row[1])] = row[2];
  Joints batch_joints;
  for (const auto& row : ReadCsvRows(joints_csv, "frame,joint,x,y,z,valid")) {
    auto& track = batch_joints[row.at(1)];
    track.resize(frames);
    track[std::stoi(row[0])] = {{std::stod(row[2]), std::stod(row[3]), std::stod(row[4])}, row[5] == "1"};
  }

  // Live: the tracker listens where the player will bind; the test listens to the tracker.
  const std::string markers_endpoint = UnusedEndpoint();
  std::vector<std::string> live_args = SkeletonArgs(skeletons);
  live_args.insert(live_args.end(), {"--bus-sub", markers_endpoint, "--bus-pub", "tcp://127.0.0.1:*",
                                     "--control", "none", "--status-interval", "0.2"});
  StartedService tracker = StartService("mocap-tracker", live_args);
  ASSERT_FALSE(tracker.bus.empty());
  runtime::Subscriber::Options options;
  options.endpoints = {tracker.bus};
  options.receive_hwm = 100000;
  auto sub = runtime::Subscriber::Connect(options).value();
  std::vector<v1::SkeletonPose> poses;
  sub->On<v1::SkeletonPose>("pose.", [&](const v1::SkeletonPose& p, const runtime::Delivery&) {
    poses.push_back(p);
  });
  ASSERT_TRUE(WaitForHeartbeat(*sub, "tracker", 20s)) << tracker.process->Stderr();

  StartedService player = StartService(
      "mocap-c3d", {"play", observed.string(), "--no-shuffle", "--wait-subscriber", "30", "--bus-pub",
                    markers_endpoint, "--control", "none"});
  ASSERT_EQ(player.bus, markers_endpoint);
  const size_t expected = static_cast<size_t>(frames) * skeletons.size();
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (poses.size() < expected && std::chrono::steady_clock::now() < deadline) sub->Poll(100ms);
  ASSERT_EQ(poses.size(), expected) << player.process->Stdout() << tracker.process->Stderr();
  EXPECT_EQ(sub->drops(), 0u);
  EXPECT_EQ(player.process->Wait(10s), 0);

  // The player sent each frame's valid points in POINT order: message index k is the k-th valid
  // slot of the file's frame.
  std::vector<std::vector<int>> slots(frames);
  for (int f = 0; f < frames; ++f)
    for (int i = 0; i < file.point_count; ++i)
      if (file.IsValid(f, i)) slots[f].push_back(i);
  FrameLabels live_labels(frames);
  int tracked = 0, compared_joints = 0;
  double worst_joint = 0;
  for (const v1::SkeletonPose& pose : poses) {
    const int64_t f = pose.header().frame_number();
    ASSERT_GE(f, 0);
    ASSERT_LT(f, frames);
    tracked += pose.tracking();
    for (const v1::MarkerLabel& label : pose.labels()) {
      if (label.point() < 0) continue;
      ASSERT_LT(label.point(), static_cast<int>(slots[f].size()));
      live_labels[f][slots[f][label.point()]] = pose.skeleton() + "/" + label.marker();
    }
    for (const v1::BonePose& bone : pose.bones()) {
      const auto it = batch_joints.find(pose.skeleton() + "/" + bone.bone());
      ASSERT_NE(it, batch_joints.end()) << bone.bone();
      const auto& [x, valid] = it->second[f];
      const Eigen::Vector3d live(bone.world().position().x(), bone.world().position().y(),
                                 bone.world().position().z());
      EXPECT_EQ(valid, pose.tracking()) << "frame " << f << " " << bone.bone();
      worst_joint = std::max(worst_joint, (live - x).norm());
      ++compared_joints;
    }
  }
  int differing_frames = 0;
  for (int f = 0; f < frames; ++f) differing_frames += live_labels[f] != batch_labels[f];
  EXPECT_EQ(differing_frames, 0) << "frames whose labels differ between live and batch";
  // J.csv holds micrometres (%.6f): identical joints differ by its rounding only.
  EXPECT_LT(worst_joint, 1e-6);
  EXPECT_GT(compared_joints, 0);
  EXPECT_GT(tracked, 0) << "nothing tracked: the comparison would be vacuous";
}

// A MarkerFrame of `points` copies of the point (x, y, z).
v1::MarkerFrame Cloud(int64_t frame, int points, double x, double y, double z) {
  v1::MarkerFrame m;
  m.mutable_header()->set_frame_number(frame);
  m.mutable_header()->set_capture_time_ns(runtime::WallTimeNs());
  for (int i = 0; i < points; ++i) {
    v1::Vec3* p = m.add_markers()->mutable_position();
    p->set_x(x + 0.01 * i);
    p->set_y(y);
    p->set_z(z);
  }
  return m;
}

TEST(TrackerLive, ServicePublishesEveryActorSurvivesBadInputAndStopsOnSigterm) {
  const fs::path dir = ScratchDir() / "walk";
  const std::vector<fs::path> skeletons = WriteScenario(dir, 2, "0.2");
  const formats::C3dFile file = formats::ReadC3d(dir / "observed.c3d").value();

  runtime::PublishSocket::Options pub_options;
  auto pub = runtime::PublishSocket::Bind(pub_options).value();
  std::vector<std::string> args = SkeletonArgs(skeletons);
  args.insert(args.end(), {"--bus-sub", pub->endpoints().front(), "--bus-pub", "tcp://127.0.0.1:*",
                           "--control", "none", "--status-interval", "0.2"});
  StartedService tracker = StartService("mocap-tracker", args);
  ASSERT_FALSE(tracker.bus.empty());
  runtime::Subscriber::Options options;
  options.endpoints = {tracker.bus};
  auto sub = runtime::Subscriber::Connect(options).value();
  std::map<std::string, std::vector<int64_t>> frames_per_actor;
  std::map<std::string, std::vector<bool>> tracking_per_actor;
  sub->On<v1::SkeletonPose>("pose.", [&](const v1::SkeletonPose& p, const runtime::Delivery&) {
    frames_per_actor[p.skeleton()].push_back(p.header().frame_number());
    tracking_per_actor[p.skeleton()].push_back(p.tracking());
  });
  ASSERT_TRUE(WaitForHeartbeat(*sub, "tracker", 20s));
  ASSERT_TRUE(pub->WaitForSubscriber(20s));
  auto markers = pub->Advertise<v1::MarkerFrame>("markers");

  // 0: a real frame; 1: garbage bytes; 2: no points; 3: NaNs and absurd coordinates;
  // 4: 5000 points (over the tracker's limit); 5: a real frame again.
  formats::C3dMarkerFrames real(file, {});
  v1::MarkerFrame m;
  real.Fill(0, 0, runtime::WallTimeNs(), &m);
  markers.Publish(m);
  ASSERT_TRUE(pub->SendRaw("markers", std::string("\xff\xff\xff\x07 not a MarkerFrame", 22)));
  v1::MarkerFrame empty = Cloud(2, 0, 0, 0, 0);
  markers.Publish(empty);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  v1::MarkerFrame hostile = Cloud(3, 30, nan, 1, 1);
  hostile.mutable_markers(0)->mutable_position()->set_x(1e300);
  hostile.mutable_markers(1)->mutable_position()->set_y(std::numeric_limits<double>::infinity());
  markers.Publish(hostile);
  v1::MarkerFrame crowd = Cloud(4, 5000, 0, 0, 1);
  markers.Publish(crowd);
  real.Fill(1, 5, runtime::WallTimeNs(), &m);
  markers.Publish(m);

  const std::vector<int64_t> expected = {0, 2, 3, 4, 5};
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  auto complete = [&] {
    for (const auto& s : {"actor1", "actor2"})
      if (frames_per_actor[s].size() < expected.size()) return false;
    return true;
  };
  while (!complete() && std::chrono::steady_clock::now() < deadline) sub->Poll(100ms);
  ASSERT_TRUE(complete()) << tracker.process->Stderr();
  for (const auto& s : {"actor1", "actor2"}) {
    EXPECT_EQ(frames_per_actor[s], expected) << s;
    EXPECT_FALSE(tracking_per_actor[s][1]) << s << ": tracked in an empty frame";
    EXPECT_FALSE(tracking_per_actor[s][3]) << s << ": tracked in a refused frame";
  }
  EXPECT_EQ(frames_per_actor.size(), 2u) << "a pose.<actor> per skeleton, nothing else";

  // The heartbeat after all that: running, the garbage counted as malformed, the stage times.
  v1::ServiceStatus status;
  bool counted = false;
  for (int i = 0; i < 50 && !counted; ++i) {
    ASSERT_TRUE(WaitForHeartbeat(*sub, "tracker", 5s, &status));
    for (const v1::TopicStats& t : status.subscribed())
      if (t.topic() == "markers" && t.malformed() == 1 && t.messages() >= 5) counted = true;
  }
  EXPECT_TRUE(counted) << status.DebugString();
  EXPECT_EQ(status.state(), v1::SERVICE_STATE_RUNNING);
  std::set<std::string> stages;
  v1::ServiceStatus with_latencies = status;
  for (const v1::StageLatency& l : with_latencies.latencies()) stages.insert(l.stage());
  // Latencies are per heartbeat interval; ask for one more frame so the next interval has some.
  real.Fill(2, 6, runtime::WallTimeNs(), &m);
  markers.Publish(m);
  for (int i = 0; i < 20 && !stages.count("track.clique_search"); ++i) {
    ASSERT_TRUE(WaitForHeartbeat(*sub, "tracker", 5s, &with_latencies));
    for (const v1::StageLatency& l : with_latencies.latencies()) stages.insert(l.stage());
  }
  for (const std::string stage : {"track", "track.prepare", "track.clique_search", "track.posture"})
    EXPECT_TRUE(stages.count(stage)) << stage << "\n" << with_latencies.DebugString();
  EXPECT_TRUE(tracker.process->Running());

  const auto t0 = std::chrono::steady_clock::now();
  tracker.process->Signal(SIGTERM);
  EXPECT_EQ(tracker.process->Wait(5s), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
}

}  // namespace
}  // namespace mocap::testing
