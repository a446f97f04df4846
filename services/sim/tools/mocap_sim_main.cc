// mocap-sim: the synthetic studio from the command line.
//
//   mocap-sim list
//   mocap-sim SCENARIO --seed N --out DIR [--cameras N] [--blob-noise-px S] [--ghost-rate R]
//             [--occlusion R] [--actors K] [--seconds T] [--rate HZ] [--marker-set SET] ...
//   mocap-sim SCENARIO --live [--rate HZ] [--speed X] [--loop] [--truth]
//             [--wait-subscriber S [--subscribers N]] [--hold S] [bus flags]
//
// With --out it writes the scenario's files (see scenario_writer.h); with --live it publishes
// the observed cloud on `markers` in real time (and the truth on `truth.markers` with --truth),
// frame after frame, through the runtime's Service (heartbeat on `status.sim`, control socket,
// --bus-pub to move off the default endpoint tcp://127.0.0.1:6300) and its live playback loop
// (live_playback.h): with --wait-subscriber S it waits up to S seconds for N subscribers to
// `markers` before frame 0, so that consumers started with it miss nothing; after the last
// frame it keeps the bus open for --hold seconds so that the last frames leave.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iostream>

#include "services/runtime/clock.h"
#include "services/runtime/live_playback.h"
#include "services/runtime/service.h"
#include "services/sim/blobs.h"
#include "services/sim/ir_image.h"
#include "services/sim/marker_frames.h"
#include "services/sim/scenario.h"
#include "services/sim/scenario_writer.h"

namespace {

using mocap::sim::ScenarioOptions;

struct Flags {
  ScenarioOptions scenario;
  std::string articulation = "observable";
  bool no_camera_occlusion = false;
  // Writing.
  std::string out;
  bool no_blobs = false;
  int image_frame = -1;
  double blob_drop_rate = 0.01;
  // Live.
  bool live = false;
  double speed = 1.0;
  bool loop = false;
  bool truth = false;
  double wait_subscriber_s = 0;
  int subscribers = 1;
  double hold_s = 0.5;
};

void AddScenarioFlags(CLI::App& app, Flags* f) {
  ScenarioOptions& o = f->scenario;
  app.add_option("scenario", o.name, "scenario name, or `list`")->required();
  app.add_option("--seed", o.seed, "random seed (same seed, same bytes)")->capture_default_str();
  app.add_option("--cameras", o.cameras, "number of cameras (2..64)")->capture_default_str();
  app.add_option("--blob-noise-px", o.blob_noise_px, "2D blob centroid noise, px")->capture_default_str();
  app.add_option("--ghost-rate", o.ghost_rate, "ghost points per present marker (0..1)")->capture_default_str();
  app.add_option("--occlusion", o.occlusion, "fraction of marker samples missing (0..0.9)")->capture_default_str();
  app.add_option("--actors", o.actors, "number of actors (0 = scenario default)")->capture_default_str();
  app.add_option("--seconds", o.seconds, "length in seconds (0 = scenario default)")->capture_default_str();
  app.add_option("--rate", o.rate_hz, "frames per second, Hz")->capture_default_str();
  app.add_option("--marker-set", o.marker_set,
                 "full41, upper, no-left-arm, no-right-arm, no-left-leg, no-right-leg, random")
      ->capture_default_str();
  app.add_option("--random-markers-min", o.random_markers_min, "random set: fewest markers per bone")
      ->capture_default_str();
  app.add_option("--random-markers-max", o.random_markers_max, "random set: most markers per bone")
      ->capture_default_str();
  app.add_option("--marker-noise-m", o.marker_noise_m, "3D noise per axis, metres")->capture_default_str();
  app.add_option("--wobble-m", o.wobble_m, "soft-tissue wobble RMS per axis, metres")->capture_default_str();
  app.add_option("--limb-dropout-share", o.limb_dropout_share,
                 "share of the extra occlusion given as whole-limb dropouts")->capture_default_str();
  app.add_option("--articulation", f->articulation, "observable or full")->capture_default_str();
  app.add_flag("--no-camera-occlusion", f->no_camera_occlusion,
               "markers hidden only by the random occlusion, not by the cameras' view");
}

int Fail(const std::string& message) {
  std::cerr << "mocap-sim: " << message << "\n";
  return 2;
}

int List() {
  for (const std::string& name : mocap::sim::ScenarioNames())
    std::cout << name << std::string(8 - std::min<size_t>(7, name.size()), ' ')
              << mocap::sim::ScenarioDescription(name) << "\n";
  return 0;
}

mocap::Result<mocap::sim::Scenario> Build(Flags& f) {
  if (f.articulation == "full") {
    f.scenario.articulation = mocap::sim::Articulation::kFull;
  } else if (f.articulation != "observable") {
    return mocap::InvalidArgument("--articulation '" + f.articulation +
                                  "' (valid: observable, full)");
  }
  f.scenario.camera_occlusion = !f.no_camera_occlusion;
  return mocap::sim::MakeScenario(f.scenario);
}

// An 8-bit binary PGM.
mocap::Status WritePgm(const std::filesystem::path& path, const mocap::v1::CameraImage& image) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << "P5\n" << image.width() << " " << image.height() << "\n255\n";
  out.write(image.pixels().data(), static_cast<std::streamsize>(image.pixels().size()));
  if (!out) return mocap::Unavailable(path.string() + ": write failed");
  return mocap::Status::Ok();
}

int Write(Flags& f) {
  mocap::Result<mocap::sim::Scenario> scenario = Build(f);
  if (!scenario.ok()) return Fail(scenario.status().message());
  mocap::sim::WriteOptions options;
  options.blobs = !f.no_blobs;
  options.blob_options = mocap::sim::BlobOptions::FromScenario(scenario->options);
  options.blob_options.drop_rate = f.blob_drop_rate;
  mocap::Result<mocap::sim::WriteSummary> written =
      mocap::sim::WriteScenario(scenario.value(), f.out, options);
  if (!written.ok()) {
    std::cerr << "mocap-sim: " << written.status().message() << "\n";
    return 1;
  }
  if (f.image_frame >= 0) {
    if (f.image_frame >= scenario->frame_count)
      return Fail("--image-frame " + std::to_string(f.image_frame) + " out of range (0.." +
                  std::to_string(scenario->frame_count - 1) + ")");
    mocap::sim::BlobRenderer renderer(scenario.value(), options.blob_options);
    std::vector<mocap::v1::BlobFrame> cameras;
    renderer.Render(f.image_frame, &cameras, nullptr);
    std::filesystem::create_directories(std::filesystem::path(f.out) / "images");
    for (const auto& frame : cameras) {
      const auto path = std::filesystem::path(f.out) / "images" /
                        (frame.camera_id() + "_" + std::to_string(f.image_frame) + ".pgm");
      if (mocap::Status s = WritePgm(path, mocap::sim::RenderIrImage(frame, {}, f.image_frame));
          !s.ok())
        return Fail(s.message());
      written->files.push_back(path);
    }
  }
  const mocap::sim::ScenarioSummary& s = scenario->summary;
  std::printf("%s seed %llu: %d actors, %d frames at %g Hz (%.2f s), %d cameras\n",
              scenario->name.c_str(), static_cast<unsigned long long>(scenario->seed),
              static_cast<int>(scenario->actors.size()), scenario->frame_count, scenario->rate_hz,
              scenario->frame_count / scenario->rate_hz, scenario->rig.cameras_size());
  std::printf("missing %.2f%% of marker samples (%.2f%% unseen by 2 cameras), %.3f ghosts per marker\n",
              100 * s.occlusion_fraction(), 100 * s.camera_occlusion_fraction(), s.ghost_fraction());
  if (options.blobs) {
    const mocap::sim::BlobSummary& b = written->blobs;
    std::printf("blobs: %lld emitted, %lld occluded, %lld dropped, %lld merged away, %lld ghosts\n",
                static_cast<long long>(b.blobs), static_cast<long long>(b.occluded),
                static_cast<long long>(b.dropped), static_cast<long long>(b.merged_away),
                static_cast<long long>(b.ghosts));
  }
  for (const auto& file : written->files) std::printf("wrote %s\n", file.string().c_str());
  std::printf("generated in %.2f s, written in %.2f s\n", s.generation_seconds, written->seconds);
  return 0;
}

int Live(int argc, char** argv) {
  mocap::runtime::Service::Options service_options;
  service_options.name = "sim";
  service_options.description = "mocap-sim --live: a scenario's 3D markers on `markers`, in real time";
  mocap::runtime::Service service(service_options);
  Flags f;
  AddScenarioFlags(service.cli(), &f);
  service.cli().add_flag("--live", f.live, "publish on the bus instead of writing files");
  service.cli().add_option("--speed", f.speed, "playback speed (1 = real time)")->capture_default_str();
  service.cli().add_flag("--loop", f.loop, "start over at the end (frame numbers keep counting)");
  service.cli().add_flag("--truth", f.truth, "also publish the labelled truth on `truth.markers`");
  service.cli().add_option("--wait-subscriber", f.wait_subscriber_s,
                           "seconds to wait for a subscriber to `markers` before the first frame "
                           "(0: start at once)")->capture_default_str();
  service.cli().add_option("--subscribers", f.subscribers,
                           "with --wait-subscriber: subscribers to `markers` to wait for")
      ->capture_default_str();
  service.cli().add_option("--hold", f.hold_s, "seconds to keep the bus open after the last frame")
      ->capture_default_str();
  if (std::optional<int> exit = service.Init(argc, argv)) return *exit;
  if (!(f.speed > 0 && f.speed <= 100)) return Fail("--speed " + std::to_string(f.speed) + " out of range (0..100]");
  if (!(f.wait_subscriber_s >= 0 && f.hold_s >= 0)) return Fail("--wait-subscriber and --hold must be >= 0");
  if (f.subscribers < 1) return Fail("--subscribers " + std::to_string(f.subscribers) + " must be >= 1");
  mocap::Result<mocap::sim::Scenario> built = Build(f);
  if (!built.ok()) return Fail(built.status().message());
  const mocap::sim::Scenario& scenario = built.value();
  auto markers = service.Advertise<mocap::v1::MarkerFrame>("markers");
  auto truth = service.Advertise<mocap::v1::MarkerFrame>("truth.markers");
  std::printf("mocap-sim: publishing %s (seed %llu, %d frames at %g Hz, %d actors) on `markers`%s at %s\n",
              scenario.name.c_str(), static_cast<unsigned long long>(scenario.seed),
              scenario.frame_count, scenario.rate_hz, static_cast<int>(scenario.actors.size()),
              f.truth ? " and `truth.markers`" : "",
              service.bus_endpoints().empty() ? "?" : service.bus_endpoints().front().c_str());
  std::fflush(stdout);

  mocap::runtime::LivePlayback::Options playback;
  playback.frame_count = scenario.frame_count;
  playback.loop = f.loop;
  playback.pacing.rate_hz = scenario.rate_hz;
  playback.pacing.speed = f.speed;
  playback.topic = "markers";
  playback.wait_subscriber_s = f.wait_subscriber_s;
  playback.subscribers = f.subscribers;
  playback.hold_s = f.hold_s;
  playback.program = "mocap-sim";
  mocap::v1::MarkerFrame observed_frame, truth_frame;
  mocap::Result<mocap::runtime::LivePlayback::Summary> run = mocap::runtime::PlayLive(
      service, playback, [&](int64_t frame, int64_t frame_number) {
        const int64_t capture = mocap::runtime::WallTimeNs();
        mocap::sim::ObservedMarkerFrame(scenario, static_cast<int>(frame), frame_number, capture,
                                        &observed_frame);
        markers.Publish(observed_frame);
        if (f.truth) {
          mocap::sim::TruthMarkerFrame(scenario, static_cast<int>(frame), frame_number, capture,
                                       &truth_frame);
          truth.Publish(truth_frame);
        }
      });
  if (!run.ok()) return Fail(run.status().message());
  std::printf("mocap-sim: published %lld frames (%lld late)\n", static_cast<long long>(run->published),
              static_cast<long long>(run->pacing.late));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "list") == 0) return List();
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--live") == 0) return Live(argc, argv);
  CLI::App app{"mocap-sim: synthetic studio scenarios with exact ground truth"};
  Flags f;
  AddScenarioFlags(app, &f);
  app.add_option("--out", f.out, "directory to write the scenario into")->required();
  app.add_flag("--no-blobs", f.no_blobs, "skip blobs.pb (the largest and slowest file)");
  app.add_option("--image-frame", f.image_frame,
                 "also write 8-bit IR images (PGM) of every camera for this frame into DIR/images");
  app.add_option("--blob-drop-rate", f.blob_drop_rate, "fraction of blobs the detector loses")
      ->capture_default_str();
  app.add_flag("--live", f.live, "publish on the bus instead of writing files (see --help with --live)");
  CLI11_PARSE(app, argc, argv);
  if (f.scenario.name == "list") return List();
  return Write(f);
}
