// mocap-calibrator: offline calibration tools.
//   mocap-calibrator skeleton IN.c3d [IN2.c3d ...] -o OUT.skeleton.json [--report R.json]
//                    [--name NAME] [--choose K]
//     (an input named *.trc is read as TRC)
//   mocap-calibrator skeleton --live ENDPOINT [--seconds S] -o OUT.skeleton.json ...
//     (records the gym motion from the `markers` topic instead of files)
// (`rig`, the camera calibration from a wand recording, is a further subcommand.)
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>

#include "calibrator/marker_file_input.h"
#include "calibrator/calibration_report.h"
#include "calibrator/live_input.h"
#include "calibrator/skeleton_calibrator.h"
#include "services/model/skeleton_io.h"

namespace {

using namespace mocap;
using namespace mocap::calibrator;

struct SkeletonArgs {
  std::vector<std::string> inputs;
  std::string output;
  std::string report;
  std::string name;
  int choose = -1;
  bool quiet = false;
  // Live input instead of files: the `markers` publisher and how long to record.
  std::string live;
  double seconds = 20;
};

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// Records the gym motion from the bus; Ctrl-C ends the recording early.
Result<PointCloudSequence> RecordLive(const SkeletonArgs& args) {
  LiveCaptureOptions o;
  o.endpoint = args.live;
  o.seconds = args.seconds;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  if (!args.quiet)
    std::cerr << "recording `" << o.topic << "` from " << o.endpoint << " for " << o.seconds
              << " s (Ctrl-C ends it early)\n";
  LiveCaptureSummary summary;
  Result<PointCloudSequence> clouds = CaptureMarkers(o, &g_stop, &summary);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (clouds.ok() && !args.quiet)
    std::cerr << "  " << summary.frames_received << " frames received, "
              << summary.frames_missing << " missing, " << clouds->rate_hz << " Hz"
              << (summary.ended_early ? " (the publisher fell silent)" : "") << "\n";
  return clouds;
}

void Progress(const std::string& step, double fraction, void* context) {
  const auto* args = static_cast<const SkeletonArgs*>(context);
  if (args->quiet) return;
  std::cerr << "  [" << static_cast<int>(fraction * 100) << "%] " << step << "\n";
}

int RunSkeleton(const SkeletonArgs& args) {
  std::vector<PointCloudSequence> sequences;
  std::vector<std::string> sources;
  if (!args.live.empty()) {
    Result<PointCloudSequence> clouds = RecordLive(args);
    if (!clouds.ok()) {
      std::cerr << "mocap-calibrator: --live " << args.live << ": " << clouds.status().message()
                << "\n";
      return 1;
    }
    sources.push_back(clouds->source);
    sequences.push_back(std::move(clouds.value()));
  }
  for (const auto& input : args.inputs) {
    Result<PointCloudSequence> clouds = ReadPointClouds(input);
    if (!clouds.ok()) {
      // The readers' messages name the file already.
      std::cerr << "mocap-calibrator: " << clouds.status().message() << "\n";
      return 1;
    }
    sources.push_back(input);
    sequences.push_back(std::move(clouds.value()));
  }
  if (args.choose >= static_cast<int>(sequences.size())) {
    std::cerr << "mocap-calibrator: --choose " << args.choose << " but only "
              << sequences.size() << " sequences (0-based)\n";
    return 2;
  }
  SkeletonCalibrationOptions options;
  options.parameters.name =
      args.name.empty() ? model::SkeletonNameFromPath(args.output) : args.name;
  MultiCalibration multi;
  for (size_t i = 0; i < sequences.size(); ++i) {
    if (!args.quiet)
      std::cerr << "calibrating " << sources[i] << " (" << sequences[i].frame_count()
                << " frames, " << sequences[i].rate_hz << " Hz)\n";
    multi.refused.emplace_back();
    multi.results.push_back(CalibrateSkeleton(sequences[i], options, Progress,
                                              const_cast<SkeletonArgs*>(&args),
                                              &multi.refused.back()));
    const auto& r = multi.results.back();
    if (!r.ok()) {
      std::cerr << "  failed: " << r.status().message() << "\n";
      continue;
    }
    std::cerr << "  " << r->skeleton.bone_count() << " bones, " << r->skeleton.marker_count()
              << " markers, joint cost " << r->summary.joint_cost_m * 1000 << " mm, score "
              << r->summary.score << ", " << r->summary.seconds << " s\n";
    for (const auto& w : r->summary.warnings) std::cerr << "  warning: " << w << "\n";
    if (multi.chosen < 0 || r->summary.score < multi.results[multi.chosen]->summary.score)
      multi.chosen = static_cast<int>(i);
  }
  if (args.choose >= 0) {
    if (!multi.results[args.choose].ok()) {
      std::cerr << "mocap-calibrator: --choose " << args.choose << ": that sequence failed\n";
      return 1;
    }
    multi.chosen = args.choose;
  }
  if (!args.report.empty()) {
    std::ofstream out(args.report);
    out << CalibrationReport(multi, sources).dump(2) << "\n";
    if (!out) {
      std::cerr << "mocap-calibrator: cannot write the report " << args.report << "\n";
      return 1;
    }
  }
  if (multi.chosen < 0) {
    std::cerr << "mocap-calibrator: no sequence could be calibrated\n";
    return 1;
  }
  const SkeletonCalibration& best = multi.results[multi.chosen].value();
  if (Status s = model::WriteSkeleton(args.output, best.skeleton); !s.ok()) {
    std::cerr << "mocap-calibrator: " << s.message() << "\n";
    return 1;
  }
  std::cerr << "wrote " << args.output << " from " << sources[multi.chosen] << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"mocap-calibrator: skeleton (and camera rig) calibration"};
  app.require_subcommand(1);
  SkeletonArgs skeleton;
  CLI::App* sk = app.add_subcommand(
      "skeleton", "calibrate a skeleton from gym-motion recordings (labels in the input ignored)");
  CLI::Option* inputs =
      sk->add_option("inputs", skeleton.inputs, "C3D or TRC (.trc) recordings of the gym motion")
          ->check(CLI::ExistingFile);
  CLI::Option* live =
      sk->add_option("--live", skeleton.live,
                     "record the gym motion from this `markers` publisher (e.g. tcp://127.0.0.1:6300)");
  sk->add_option("--seconds", skeleton.seconds, "length of the live recording (default 20)")
      ->check(CLI::PositiveNumber);
  // Files, the live topic, or both (the live take is sequence 0).
  sk->callback([inputs, live] {
    if (inputs->count() == 0 && live->count() == 0)
      throw CLI::ValidationError("skeleton", "give C3D or TRC files or --live ENDPOINT");
  });
  sk->add_option("-o,--output", skeleton.output, "the skeleton file to write (*.skeleton.json)")
      ->required();
  sk->add_option("--report", skeleton.report, "write the calibration report (JSON) here");
  sk->add_option("--name", skeleton.name, "actor name (default: from the output file name)");
  sk->add_option("--choose", skeleton.choose,
                 "use sequence K (0-based) instead of the best-scoring one");
  sk->add_flag("-q,--quiet", skeleton.quiet, "no progress on stderr");
  CLI11_PARSE(app, argc, argv);
  if (sk->parsed()) return RunSkeleton(skeleton);
  return 2;
}
