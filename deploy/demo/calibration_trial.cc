#include "deploy/demo/calibration_trial.h"

#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "services/formats/c3d.h"

namespace mocap::demo {
namespace {

// Nearest actor to a ghost point in its frame: reflections sit next to one person's markers.
int NearestActor(const sim::Scenario& scenario, int frame, const Eigen::Vector3d& p) {
  int best = -1;
  double best_d = std::numeric_limits<double>::max();
  for (int a = 0; a < static_cast<int>(scenario.actors.size()); ++a)
    for (int m = 0; m < scenario.actors[a].marker_count(); ++m) {
      const double d = (scenario.actors[a].Marker(frame, m) - p).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = a;
      }
    }
  return best;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  std::string field;
  while (std::getline(s, field, ',')) out.push_back(field);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

Result<CalibrationTrial> WriteCalibrationTrial(const sim::Scenario& scenario, int actor,
                                               const std::filesystem::path& path) {
  CalibrationTrial trial;
  trial.c3d = path;
  trial.actor = actor;
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames(scenario.frame_count);
  size_t slots = 0;
  trial.truth.resize(scenario.frame_count);
  for (int f = 0; f < scenario.frame_count; ++f) {
    for (const sim::ObservedPoint& p : scenario.observed[f]) {
      const bool mine = p.ghost() ? NearestActor(scenario, f, p.position) == actor : p.actor == actor;
      if (!mine) continue;
      frames[f].push_back(p.position);
      trial.truth[f].push_back(p.ghost() ? -1 : p.marker);
    }
    slots = std::max(slots, frames[f].size());
  }
  std::vector<std::string> labels;
  for (size_t i = 0; i < slots; ++i) labels.push_back("p" + std::to_string(i));
  const formats::C3dFile file = formats::MakeMarkerC3d(labels, scenario.rate_hz, frames);
  if (Status s = formats::WriteC3d(path, file); !s.ok()) return s;
  return trial;
}

Result<ActorMapping> MapSkeletonToActor(const sim::Scenario& scenario,
                                        const CalibrationTrial& trial, const std::string& skeleton,
                                        const std::string& root_bone,
                                        const std::filesystem::path& labels_csv,
                                        const std::filesystem::path& joints_csv) {
  ActorMapping mapping;
  mapping.skeleton = skeleton;
  mapping.actor = trial.actor;
  const sim::ActorTruth& actor = scenario.actors[trial.actor];

  std::ifstream labels(labels_csv);
  if (!labels) return NotFound(labels_csv.string() + ": cannot open");
  std::map<std::string, std::map<int, int>> votes;
  std::string line;
  std::getline(labels, line);  // header
  for (int row = 2; std::getline(labels, line); ++row) {
    const auto fields = SplitCsv(line);
    if (fields.size() != 3)
      return DataLoss(labels_csv.string() + ":" + std::to_string(row) + ": expected 3 fields");
    if (fields[2].empty()) continue;
    const int frame = std::stoi(fields[0]);
    const int point = std::stoi(fields[1]);
    if (frame < 0 || frame >= static_cast<int>(trial.truth.size()) || point < 0 ||
        point >= static_cast<int>(trial.truth[frame].size()))
      continue;
    const int truth = trial.truth[frame][point];
    const std::string marker = fields[2].substr(fields[2].find('/') + 1);
    if (truth >= 0) ++votes[marker][truth];
  }
  for (const auto& [marker, counts] : votes) {
    int best = -1, best_count = 0;
    for (const auto& [truth, count] : counts)
      if (count > best_count) best = truth, best_count = count;
    mapping.markers[marker] = best;
  }

  std::ifstream joints(joints_csv);
  if (!joints) return NotFound(joints_csv.string() + ": cannot open");
  std::map<std::string, std::vector<double>> distance_sums;
  std::map<std::string, int> samples;
  std::getline(joints, line);
  while (std::getline(joints, line)) {
    const auto fields = SplitCsv(line);
    if (fields.size() != 6 || fields[5] != "1") continue;
    const int frame = std::stoi(fields[0]);
    if (frame < 0 || frame >= scenario.frame_count) continue;
    const std::string bone = fields[1].substr(fields[1].find('/') + 1);
    if (bone == root_bone) continue;
    const Eigen::Vector3d p(std::stod(fields[2]), std::stod(fields[3]), std::stod(fields[4]));
    auto& sums = distance_sums[bone];
    sums.resize(actor.bone_count(), 0.0);
    for (int b = 0; b < actor.bone_count(); ++b) sums[b] += (actor.JointCentre(frame, b) - p).norm();
    ++samples[bone];
  }
  for (const auto& [bone, sums] : distance_sums) {
    int best = 0;
    for (int b = 1; b < actor.bone_count(); ++b)
      if (sums[b] < sums[best]) best = b;
    mapping.joints[bone] = best;
  }
  return mapping;
}

}  // namespace mocap::demo
