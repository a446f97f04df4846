// mocap-c3d: look inside a C3D file.
//
//   mocap-c3d info FILE [--json]
//
// `info` prints markers, labels, rate, frames, first frame, units, the fraction of missing
// samples and the analog channels; with --json one object with the keys of the batch-tool
// contract: markers, labels, frames, rate, first_frame, units, missing_fraction, analog_channels.
// Warnings about a malformed file go to stderr; a file that cannot be read exits 1.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "services/formats/c3d.h"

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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Look inside C3D marker files"};
  app.require_subcommand(1);

  std::string info_path;
  bool json = false;
  CLI::App* info = app.add_subcommand("info", "markers, labels, rate, frames, units, missing samples");
  info->add_option("FILE", info_path, "C3D file")->required()->check(CLI::ExistingFile);
  info->add_flag("--json", json, "one JSON object on stdout");

  // `play FILE [--rate X]` (publishing frames on the markers topic) joins here once the bus
  // runtime exists; this tool stays free of the bus until then.

  CLI11_PARSE(app, argc, argv);
  if (info->parsed()) return Info(info_path, json);
  return 2;
}
