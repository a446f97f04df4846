// mocap-c3d: look inside a C3D file, or play it onto the bus.
//
//   mocap-c3d info FILE [--json]
//   mocap-c3d play FILE [--rate X] [--loop] [--seed N | --no-shuffle] [--wait-subscriber S]
//                  [--bus-pub ENDPOINT] [service flags]
//
// `info` prints markers, labels, rate, frames, first frame, units, the fraction of missing
// samples and the analog channels; with --json one object with the keys of the batch-tool
// contract: markers, labels, frames, rate, first_frame, units, missing_fraction, analog_channels.
// Warnings about a malformed file go to stderr; a file that cannot be read exits 1.
//
// `play` is a service (name "c3d-play", heartbeat on `status.c3d-play`) that publishes every
// frame of the file on `markers` as a mocap.v1.MarkerFrame, in real time at the file's rate times
// --rate: the valid points only, in metres, labels dropped, shuffled anew in every frame (see
// c3d_marker_frames.h). Frame numbers are the 0-based frame index (they keep counting with
// --loop); capture time is the wall time of publication. The loop (wait for a subscriber to
// `markers`, pacing, hold) is the runtime's live playback (live_playback.h), shared with
// `mocap-sim --live`.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>

#include "services/formats/c3d.h"
#include "services/formats/tools/c3d_marker_frames.h"
#include "services/runtime/clock.h"
#include "services/runtime/live_playback.h"
#include "services/runtime/service.h"

namespace {

using mocap::formats::C3dSummary;

void PrintJson(const C3dSummary& s) {
  nlohmann::json j;
  j["markers"] = s.markers;
  j["labels"] = s.labels;
  j["frames"] = s.frames;
  j["rate"] = s.rate_hz;
  j["first_frame"] = s.first_frame;
  j["units"] = s.units;
  j["missing_fraction"] = s.missing_fraction;
  j["analog_channels"] = s.analog_channels;
  std::cout << j.dump() << "\n";
}

void PrintText(const std::string& path, const C3dSummary& s) {
  std::printf("file              %s\n", path.c_str());
  std::printf("markers           %d (%d of them model outputs)\n", s.markers, s.model_outputs);
  std::printf("labels           ");
  for (const auto& label : s.labels) std::printf(" %s", label.empty() ? "\"\"" : label.c_str());
  std::printf("\n");
  const double seconds = s.rate_hz > 0 ? s.frames / s.rate_hz : 0.0;
  std::printf("frames            %d (%.3f s)\n", s.frames, seconds);
  std::printf("first frame       %d\n", s.first_frame);
  std::printf("rate              %g Hz\n", s.rate_hz);
  std::printf("units             %s\n", s.units.c_str());
  std::printf("storage           %s, %s processor\n", mocap::formats::StorageName(s.storage),
              mocap::formats::ProcessorName(s.processor));
  std::printf("missing           %.2f %% of samples\n", 100.0 * s.missing_fraction);
  std::printf("analog channels   %d", s.analog_channels);
  if (s.analog_channels > 0) std::printf(" at %g Hz", s.analog_rate_hz);
  std::printf("\n");
}

int Info(const std::string& path, bool json) {
  auto file = mocap::formats::ReadC3d(path);
  if (!file.ok()) {
    std::cerr << "mocap-c3d: " << file.status().message() << "\n";
    return 1;
  }
  for (const auto& warning : file->warnings) std::cerr << "warning: " << warning << "\n";
  const C3dSummary summary = mocap::formats::SummarizeC3d(file.value());
  if (json) PrintJson(summary);
  else PrintText(path, summary);
  return 0;
}

int Fail(const std::string& message) {
  std::cerr << "mocap-c3d play: " << message << "\n";
  return 2;
}

struct PlayFlags {
  std::string path;
  double rate = 1;
  bool loop = false;
  uint64_t seed = 1;
  bool no_shuffle = false;
  double wait_subscriber_s = 0;
  double hold_s = 0.5;
};

int Play(int argc, char** argv) {
  mocap::runtime::Service::Options service_options;
  service_options.name = "c3d-play";
  service_options.description = "mocap-c3d play: a C3D file's points on `markers`, in real time";
  service_options.stage = "c3d-play";
  mocap::runtime::Service service(service_options);
  PlayFlags f;
  CLI::App& cli = service.cli();
  cli.add_option("FILE", f.path, "C3D file")->required()->check(CLI::ExistingFile);
  cli.add_option("--rate", f.rate, "playback speed: the file's rate times this")->capture_default_str();
  cli.add_flag("--loop", f.loop, "start over at the end (frame numbers keep counting)");
  cli.add_option("--seed", f.seed, "seed of the per-frame shuffle of the points")->capture_default_str();
  cli.add_flag("--no-shuffle", f.no_shuffle,
               "valid points in POINT order, as the tracker's batch mode reads them");
  cli.add_option("--wait-subscriber", f.wait_subscriber_s,
                 "seconds to wait for a subscriber before the first frame (0: start at once)")
      ->capture_default_str();
  cli.add_option("--hold", f.hold_s, "seconds to keep the bus open after the last frame")
      ->capture_default_str();
  if (std::optional<int> exit = service.Init(argc, argv)) return *exit;
  if (!(f.rate > 0 && f.rate <= 1000)) return Fail("--rate " + std::to_string(f.rate) + " out of range (0..1000]");
  if (!(f.wait_subscriber_s >= 0 && f.hold_s >= 0)) return Fail("--wait-subscriber and --hold must be >= 0");

  mocap::formats::C3dReadOptions read_options;
  read_options.read_analog = false;
  auto file = mocap::formats::ReadC3d(f.path, read_options);
  if (!file.ok()) return Fail(file.status().message());
  for (const auto& warning : file->warnings) std::cerr << "warning: " << warning << "\n";
  if (file->frame_count <= 0) return Fail(f.path + ": no frames");
  if (!(file->point_rate_hz > 0)) return Fail(f.path + ": POINT:RATE " + std::to_string(file->point_rate_hz) + " is not a rate");

  auto markers = service.Advertise<mocap::v1::MarkerFrame>("markers");
  mocap::formats::C3dMarkerFrames frames(*file, {.shuffle = !f.no_shuffle, .seed = f.seed});
  std::printf("mocap-c3d play: %s, %d frames at %g Hz, %d points, playing at %g x on `markers` at %s\n",
              f.path.c_str(), file->frame_count, file->point_rate_hz, file->point_count, f.rate,
              service.bus_endpoints().empty() ? "?" : service.bus_endpoints().front().c_str());
  std::fflush(stdout);
  mocap::runtime::LivePlayback::Options playback;
  playback.frame_count = file->frame_count;
  playback.loop = f.loop;
  playback.pacing.rate_hz = file->point_rate_hz;
  playback.pacing.speed = f.rate;
  playback.topic = "markers";
  playback.wait_subscriber_s = f.wait_subscriber_s;
  playback.hold_s = f.hold_s;
  playback.program = "mocap-c3d play";
  mocap::v1::MarkerFrame message;
  mocap::Result<mocap::runtime::LivePlayback::Summary> run = mocap::runtime::PlayLive(
      service, playback, [&](int64_t frame, int64_t frame_number) {
        frames.Fill(static_cast<int>(frame), frame_number, mocap::runtime::WallTimeNs(), &message);
        markers.Publish(message);
      });
  if (!run.ok()) return Fail(run.status().message());
  // A stop while waiting for the first subscriber ends quietly, as before any frame.
  if (run->subscriber_wait == mocap::runtime::Service::SubscriberWait::kStopped) return 0;
  std::printf("mocap-c3d play: published %lld frames (%lld late)\n",
              static_cast<long long>(run->published), static_cast<long long>(run->pacing.late));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // `play` is a service with the common flags; its parser is the service's, not the one below.
  if (argc >= 2 && std::strcmp(argv[1], "play") == 0) return Play(argc - 1, argv + 1);
  CLI::App app{"Look inside C3D marker files, or play them onto the bus"};
  app.require_subcommand(1);

  std::string info_path;
  bool json = false;
  CLI::App* info = app.add_subcommand("info", "markers, labels, rate, frames, units, missing samples");
  info->add_option("FILE", info_path, "C3D file")->required()->check(CLI::ExistingFile);
  info->add_flag("--json", json, "one JSON object on stdout");

  // Listed for --help; handled above by Play().
  app.add_subcommand("play", "publish every frame on `markers` in real time (see play --help)")
      ->allow_extras();

  CLI11_PARSE(app, argc, argv);
  if (info->parsed()) return Info(info_path, json);
  return 2;
}
