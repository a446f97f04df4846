// mocap-demo: the core of the system on the simulated studio, as real processes on a real bus.
//
//   1. the studio's actors do their gym motion; each actor's share is written as an unlabelled
//      point-cloud C3D;
//   2. `mocap-calibrator skeleton` calibrates a skeleton from it, on the spot;
//   3. `mocap-tracker` in batch mode labels the same trial, which maps the calibrator's marker
//      names onto the studio's (majority vote, as for real recordings);
//   4. `mocap-tracker` runs live on the bus while `mocap-sim <motion> --live` publishes the
//      actors' markers in real time; the demo subscribes to both and scores every pose against
//      the studio's truth: rates, latency per stage (capture -> studio publish -> tracker
//      publish, and the tracker's own stages from its heartbeat), labelling accuracy,
//      joint-centre error.
// With --headless it prints plain lines and, last, one JSON object (DESIGN.md's contract).
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>
#include <vector>

#include "deploy/demo/calibration_trial.h"
#include "deploy/demo/live_scorer.h"
#include "mocap/v1/markers.pb.h"
#include "mocap/v1/pose.pb.h"
#include "mocap/v1/status.pb.h"
#include "services/base/child_process.h"
#include "services/model/skeleton_io.h"
#include "services/runtime/bus.h"
#include "services/sim/scenario.h"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace mocap::demo {
namespace {

struct DemoOptions {
  bool headless = false;
  double seconds = 20;
  int actors = 1;
  uint64_t seed = 7;
  std::string motion = "walk";
  double ghost_rate = 0.05;
  double occlusion = 0.1;
  std::string work;
  int port = 16300;
};

volatile sig_atomic_t interrupted = 0;

fs::path BinDir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

std::string Endpoint(int port) { return "tcp://127.0.0.1:" + std::to_string(port); }

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

std::string Percent(double x) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << 100 * x << "%";
  return s.str();
}

sim::ScenarioOptions StudioOptions(const DemoOptions& o, const std::string& motion, double seconds) {
  sim::ScenarioOptions s;
  s.name = motion;
  s.seed = o.seed;
  s.actors = o.actors;
  s.seconds = seconds;
  s.ghost_rate = o.ghost_rate;
  s.occlusion = o.occlusion;
  return s;
}

// Steps 1-3: a calibrated skeleton per actor and its mapping onto the studio's actor.
Result<std::vector<ActorMapping>> CalibrateActors(const DemoOptions& o, const fs::path& work,
                                                  std::vector<fs::path>* skeletons) {
  auto t0 = std::chrono::steady_clock::now();
  Result<sim::Scenario> gym = sim::MakeScenario(StudioOptions(o, "gym", 0));
  if (!gym.ok()) return gym.status();
  std::cout << "[1/4] studio: gym motion, " << o.actors << " actor(s), seed " << o.seed << ": "
            << gym->frame_count << " frames at " << gym->rate_hz << " Hz, "
            << Percent(gym->summary.occlusion_fraction()) << " of marker samples occluded, "
            << gym->summary.ghost_points << " ghost points (" << std::setprecision(2)
            << SecondsSince(t0) << " s)" << std::endl;

  std::vector<ActorMapping> mappings;
  for (int a = 0; a < o.actors; ++a) {
    const std::string name = "actor" + std::to_string(a + 1);
    const fs::path trial_path = work / ("gym_" + name + ".c3d");
    Result<CalibrationTrial> trial = WriteCalibrationTrial(*gym, a, trial_path);
    if (!trial.ok()) return trial.status();
    const fs::path skeleton = work / (name + ".skeleton.json");
    t0 = std::chrono::steady_clock::now();
    std::cout << "[2/4] calibrating " << name << ": mocap-calibrator skeleton " << trial_path.filename().string()
              << " -o " << skeleton.filename().string() << std::endl;
    RunResult cal = RunProcess(BinDir() / "mocap-calibrator",
                               {"skeleton", trial_path.string(), "-o", skeleton.string(), "--report",
                                (work / (name + ".report.json")).string()},
                               work / "logs", 300s);
    if (cal.exit_code != 0)
      return FailedPrecondition("mocap-calibrator failed for " + name + ":\n" + cal.err);
    Result<model::Skeleton> model = model::ReadSkeleton(skeleton);
    if (!model.ok()) return model.status();
    std::cout << "      " << model->bone_count() << " bones, " << model->marker_count()
              << " markers, root " << model->bone(0).name << " (" << std::setprecision(2)
              << SecondsSince(t0) << " s)" << std::endl;

    const fs::path labels = work / (name + ".gym_labels.csv");
    const fs::path joints = work / (name + ".gym_joints.csv");
    RunResult batch = RunProcess(BinDir() / "mocap-tracker",
                                 {"--skeleton", skeleton.string(), "--input", trial_path.string(),
                                  "--labels", labels.string(), "--joints", joints.string()},
                                 work / "logs", 300s);
    if (batch.exit_code != 0)
      return FailedPrecondition("mocap-tracker (batch) failed for " + name + ":\n" + batch.err);
    Result<ActorMapping> mapping =
        MapSkeletonToActor(*gym, trial.value(), model->name(), model->bone(0).name, labels, joints);
    if (!mapping.ok()) return mapping.status();
    std::cout << "[3/4] " << name << ": " << mapping->markers.size()
              << " model markers mapped to studio markers, " << mapping->joints.size()
              << " joints to studio joints (majority over the gym trial)" << std::endl;
    mappings.push_back(std::move(mapping).value());
    skeletons->push_back(skeleton);
  }
  return mappings;
}

struct LiveCounts {
  int64_t marker_frames = 0;
  int64_t poses = 0;
  uint64_t drops = 0;
};

// The tracker's time per frame and per stage (p50 over its last heartbeat interval), in ms,
// stage names without the "track." prefix ("track" itself is "total").
using StageTimes = std::map<std::string, double>;

StageTimes TrackerStageTimes(const v1::ServiceStatus& status) {
  StageTimes times;
  for (const v1::StageLatency& l : status.latencies()) {
    if (l.stage() == "track") times["total"] = l.p50_ms();
    else if (l.stage().rfind("track.", 0) == 0) times[l.stage().substr(6)] = l.p50_ms();
  }
  return times;
}

void PrintProgress(double t, const LiveCounts& counts, const LiveScore& score,
                   const StageTimes& tracker_stages, double dt, LiveCounts* last) {
  const auto latency = score.latency.Summarise();
  std::cout << std::fixed << std::setprecision(1) << "t=" << t << " s  markers "
            << (counts.marker_frames - last->marker_frames) / dt << " Hz  poses "
            << (counts.poses - last->poses) / dt << " Hz  latency p50 " << std::setprecision(2)
            << latency.p50_ms << " ms p99 " << latency.p99_ms << " ms  labels "
            << Percent(score.label_accuracy()) << "  ghosts unlabelled "
            << Percent(score.ghosts_unlabelled()) << "  joints " << std::setprecision(1)
            << score.joint_error_mm() << " mm  drops " << counts.drops << std::endl;
  std::cout << std::setprecision(2) << "        stages p50: capture->studio "
            << score.capture_to_studio.Summarise().p50_ms << " ms, studio->tracker "
            << score.studio_to_tracker.Summarise().p50_ms << " ms; tracker";
  for (const auto& [stage, ms] : tracker_stages) std::cout << " " << stage << " " << ms;
  std::cout << " ms" << std::endl;
  *last = counts;
}

int RunDemo(const DemoOptions& o) {
  fs::path work = o.work.empty() ? fs::temp_directory_path() / ("mocap-demo-" + std::to_string(getpid()))
                                 : fs::path(o.work);
  fs::create_directories(work / "logs");
  std::cout << "mocap demo: working in " << work.string() << std::endl;

  std::vector<fs::path> skeletons;
  Result<std::vector<ActorMapping>> mappings = CalibrateActors(o, work, &skeletons);
  if (!mappings.ok()) {
    std::cerr << "mocap-demo: " << mappings.status().message() << std::endl;
    return 1;
  }

  // The truth of what the live studio will publish: the same options give the same frames.
  Result<sim::Scenario> live = sim::MakeScenario(StudioOptions(o, o.motion, o.seconds));
  if (!live.ok()) {
    std::cerr << "mocap-demo: " << live.status().message() << std::endl;
    return 1;
  }
  LiveScorer scorer(*live, mappings.value());

  const std::string sim_bus = Endpoint(o.port), tracker_bus = Endpoint(o.port + 1);
  std::vector<std::string> tracker_args;
  for (const auto& s : skeletons) tracker_args.insert(tracker_args.end(), {"--skeleton", s.string()});
  tracker_args.insert(tracker_args.end(), {"--bus-sub", sim_bus, "--bus-pub", tracker_bus,
                                           "--control", Endpoint(o.port + 51)});
  ChildProcess tracker(BinDir() / "mocap-tracker", tracker_args, work / "logs");

  runtime::Subscriber::Options sub_options;
  sub_options.endpoints = {sim_bus, tracker_bus};
  sub_options.name = "demo";
  sub_options.receive_hwm = 100000;
  auto subscriber = runtime::Subscriber::Connect(sub_options);
  if (!subscriber.ok()) {
    std::cerr << "mocap-demo: " << subscriber.status().message() << std::endl;
    return 1;
  }
  LiveCounts counts;
  int64_t last_marker_frame = -1;
  subscriber.value()->On<v1::MarkerFrame>("markers", [&](const v1::MarkerFrame& f, const runtime::Delivery& d) {
    ++counts.marker_frames;
    counts.drops += d.gap;
    last_marker_frame = f.header().frame_number();
    scorer.CloseFrame(last_marker_frame - 30);  // poses of older frames are in by now
  });
  StageTimes tracker_stages;
  subscriber.value()->On<v1::ServiceStatus>("status.tracker", [&](const v1::ServiceStatus& st, const runtime::Delivery&) {
    StageTimes times = TrackerStageTimes(st);
    if (!times.empty()) tracker_stages = std::move(times);
  });
  subscriber.value()->On<v1::SkeletonPose>("pose.", [&](const v1::SkeletonPose& p, const runtime::Delivery& d) {
    ++counts.poses;
    counts.drops += d.gap;
    scorer.Add(p, d.receive_time_ns);
  });

  std::ostringstream sim_seconds, ghosts, occlusion;
  sim_seconds << o.seconds;
  ghosts << o.ghost_rate;
  occlusion << o.occlusion;
  std::cout << "[4/4] live: mocap-tracker on " << tracker_bus << " follows " << o.actors
            << " actor(s); mocap-sim " << o.motion << " --live publishes markers on " << sim_bus
            << " for " << o.seconds << " s" << std::endl;
  // The tracker must be listening before the studio starts its clock, or the first frames go
  // to nobody; so must this process: the studio waits for both subscriptions to `markers` (the
  // tracker's and ours) before frame 0.
  if (!tracker.WaitForOutput("mocap-tracker: tracking", 60s)) {
    std::cerr << "mocap-demo: mocap-tracker exited:\n" << tracker.Stderr() << std::endl;
    return 1;
  }
  ChildProcess studio(BinDir() / "mocap-sim",
                      {o.motion, "--live", "--seed", std::to_string(o.seed), "--actors",
                       std::to_string(o.actors), "--seconds", sim_seconds.str(), "--ghost-rate",
                       ghosts.str(), "--occlusion", occlusion.str(), "--wait-subscriber", "30",
                       "--subscribers", "2", "--bus-pub", sim_bus, "--control", Endpoint(o.port + 50)},
                      work / "logs");

  const auto start = std::chrono::steady_clock::now();
  auto last_print = start;
  LiveCounts last;
  auto last_pose_time = start;
  int64_t poses_seen = 0;
  for (;;) {
    subscriber.value()->Poll(50ms);
    const auto now = std::chrono::steady_clock::now();
    if (counts.poses != poses_seen) {
      poses_seen = counts.poses;
      last_pose_time = now;
    }
    if (now - last_print >= 1s) {
      PrintProgress(SecondsSince(start), counts, scorer.score(), tracker_stages,
                    std::chrono::duration<double>(now - last_print).count(), &last);
      last_print = now;
    }
    if (interrupted) break;
    // Done when the studio has finished and the tracker has been quiet for a second.
    if (!studio.Running() && now - last_pose_time > 1s) break;
    if (SecondsSince(start) > o.seconds + 60) break;
    if (!tracker.Running()) {
      std::cerr << "mocap-demo: mocap-tracker exited early:\n" << tracker.Stderr() << std::endl;
      break;
    }
  }
  for (int64_t f = std::max<int64_t>(0, last_marker_frame - 30); f <= last_marker_frame; ++f)
    scorer.CloseFrame(f);
  studio.Signal(SIGINT);
  tracker.Signal(SIGINT);
  const auto tracker_exit = tracker.Wait(2s);
  studio.Wait(2s);

  const LiveScore& score = scorer.score();
  // Which model markers the labelled ghosts went to, most first (on request: the last line
  // stays the JSON summary).
  if (std::getenv("DEMO_GHOSTS")) {
    std::vector<std::pair<int64_t, std::string>> by_count;
    for (const auto& [label, n] : score.ghosts_by_label) by_count.push_back({n, label});
    std::sort(by_count.rbegin(), by_count.rend());
    for (const auto& [n, label] : by_count) std::cout << "ghosts labelled " << n << "  " << label << "\n";
  }
  const auto latency = score.latency.Summarise();
  nlohmann::json stages = {{"capture->studio", score.capture_to_studio.Summarise().p50_ms},
                           {"studio->tracker", score.studio_to_tracker.Summarise().p50_ms}};
  for (const auto& [stage, ms] : tracker_stages) stages["tracker." + stage] = ms;
  nlohmann::json result = {
      {"frames", {{"studio", counts.marker_frames}, {"tracker", counts.poses}, {"expected", live->frame_count}}},
      {"drops", counts.drops},
      {"latency_ms", {{"p50", latency.p50_ms}, {"p99", latency.p99_ms}, {"max", latency.max_ms},
                      {"measured_to", "tracker publish"}, {"stages_p50", stages}}},
      {"label_accuracy", score.label_accuracy()},
      {"ghosts_unlabelled", score.ghosts_unlabelled()},
      {"joint_error_mm", score.joint_error_mm()},
      {"actors", o.actors},
      {"tracker_exit", tracker_exit ? *tracker_exit : -1},
  };
  std::cout << result.dump() << std::endl;
  return counts.poses > 0 ? 0 : 1;
}

}  // namespace
}  // namespace mocap::demo

int main(int argc, char** argv) {
  mocap::demo::DemoOptions o;
  CLI::App app{"mocap-demo: the simulated studio, the calibrator and the live tracker"};
  app.add_flag("--headless", o.headless, "plain output; the last line is a JSON summary");
  app.add_option("--seconds", o.seconds, "seconds of live tracking")->check(CLI::Range(1.0, 600.0));
  app.add_option("--actors", o.actors, "actors in the volume")->check(CLI::Range(1, 4));
  app.add_option("--seed", o.seed, "studio seed (bodies, motions, noise)");
  app.add_option("--motion", o.motion, "live motion: walk, reach, head, gym")
      ->check(CLI::IsMember({"walk", "reach", "head", "gym"}));
  app.add_option("--ghost-rate", o.ghost_rate, "ghost points per true marker")->check(CLI::Range(0.0, 1.0));
  app.add_option("--occlusion", o.occlusion, "fraction of marker samples occluded")->check(CLI::Range(0.0, 0.9));
  app.add_option("--work", o.work, "directory for the trial, skeletons and logs (default: a new temp dir)");
  app.add_option("--port", o.port, "bus port of the studio; the tracker takes the next one")
      ->check(CLI::Range(1024, 65000));
  CLI11_PARSE(app, argc, argv);
  signal(SIGINT, [](int) { mocap::demo::interrupted = 1; });
  signal(SIGTERM, [](int) { mocap::demo::interrupted = 1; });
  return mocap::demo::RunDemo(o);
}
