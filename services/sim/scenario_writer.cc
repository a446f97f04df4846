#include "services/sim/scenario_writer.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>

#include "services/formats/c3d.h"
#include "services/model/skeleton_io.h"
#include "services/sim/blob_file.h"

namespace mocap::sim {
namespace {

namespace fs = std::filesystem;

Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Unavailable(path.string() + ": cannot write");
  out << text;
  out.close();
  if (!out) return Unavailable(path.string() + ": write failed");
  return Status::Ok();
}

void AppendF(std::string* out, const char* format, auto... args) {
  char line[256];
  const int n = std::snprintf(line, sizeof line, format, args...);
  out->append(line, static_cast<size_t>(std::min<int>(n, sizeof line - 1)));
}

formats::C3dFile TruthC3d(const Scenario& s) {
  std::vector<std::string> labels;
  for (const ActorTruth& a : s.actors)
    for (const model::MarkerDef& m : a.skeleton().markers())
      labels.push_back(s.actors.size() == 1 ? m.name : a.name() + ":" + m.name);
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames(s.frame_count);
  for (int f = 0; f < s.frame_count; ++f) {
    frames[f].reserve(labels.size());
    for (const ActorTruth& a : s.actors)
      for (int m = 0; m < a.marker_count(); ++m) frames[f].push_back(a.Marker(f, m));
  }
  formats::MarkerC3dOptions options;
  options.first_frame = 1;
  return formats::MakeMarkerC3d(labels, s.rate_hz, frames, options);
}

formats::C3dFile ObservedC3d(const Scenario& s) {
  size_t slots = 1;
  for (const auto& cloud : s.observed) slots = std::max(slots, cloud.size());
  std::vector<std::string> labels;
  for (size_t i = 0; i < slots; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "P%03d", static_cast<int>(i + 1));
    labels.push_back(name);
  }
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames(s.frame_count);
  for (int f = 0; f < s.frame_count; ++f)
    for (const ObservedPoint& p : s.observed[f]) frames[f].push_back(p.position);
  formats::MarkerC3dOptions options;
  options.first_frame = 1;
  options.residual_m = s.options.marker_noise_m;
  return formats::MakeMarkerC3d(labels, s.rate_hz, frames, options);
}

std::string SkeletonFileName(const Scenario& s, const ActorTruth& a) {
  return s.actors.size() == 1 ? "truth.skeleton.json" : a.name() + ".skeleton.json";
}

}  // namespace

std::string TruthJointsCsv(const Scenario& s) {
  std::string out = "frame,joint,x,y,z,valid\n";
  for (int f = 0; f < s.frame_count; ++f)
    for (const ActorTruth& a : s.actors)
      for (int b = 0; b < a.bone_count(); ++b) {
        const Eigen::Vector3d& j = a.JointCentre(f, b);
        AppendF(&out, "%d,%s/%s,%.6f,%.6f,%.6f,1\n", f, a.name().c_str(),
                a.skeleton().bone(b).name.c_str(), j.x(), j.y(), j.z());
      }
  return out;
}

std::string TruthLabelsCsv(const Scenario& s) {
  std::string out = "frame,point,marker\n";
  for (int f = 0; f < s.frame_count; ++f) {
    const auto& cloud = s.observed[f];
    for (size_t i = 0; i < cloud.size(); ++i) {
      const ObservedPoint& p = cloud[i];
      if (p.ghost()) {
        AppendF(&out, "%d,%zu,\n", f, i);
      } else {
        const ActorTruth& a = s.actors[p.actor];
        AppendF(&out, "%d,%zu,%s/%s\n", f, i, a.name().c_str(),
                a.skeleton().marker(p.marker).name.c_str());
      }
    }
  }
  return out;
}

Result<WriteSummary> WriteScenario(const Scenario& s, const fs::path& dir, const WriteOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Unavailable(dir.string() + ": cannot create the directory: " + ec.message());
  WriteSummary summary;
  auto done = [&](const fs::path& p, Status st) -> Status {
    if (st.ok()) summary.files.push_back(p);
    return st;
  };
  if (Status st = done(dir / "truth.c3d", formats::WriteC3d(dir / "truth.c3d", TruthC3d(s))); !st.ok())
    return st;
  if (Status st = done(dir / "observed.c3d", formats::WriteC3d(dir / "observed.c3d", ObservedC3d(s)));
      !st.ok())
    return st;
  if (Status st = done(dir / "rig.json", model::WriteJsonMessage(dir / "rig.json", s.rig)); !st.ok())
    return st;
  for (const ActorTruth& a : s.actors) {
    const fs::path p = dir / SkeletonFileName(s, a);
    if (Status st = done(p, model::WriteSkeleton(p, a.skeleton())); !st.ok()) return st;
  }
  if (Status st = done(dir / "truth_joints.csv", WriteText(dir / "truth_joints.csv", TruthJointsCsv(s)));
      !st.ok())
    return st;
  if (Status st = done(dir / "truth_labels.csv", WriteText(dir / "truth_labels.csv", TruthLabelsCsv(s)));
      !st.ok())
    return st;
  if (options.blobs) {
    BlobRenderer renderer(s, options.blob_options);
    if (!renderer.status().ok()) return renderer.status();
    Result<BlobFileWriter> writer = BlobFileWriter::Create(dir / "blobs.pb");
    if (!writer.ok()) return writer.status();
    std::vector<v1::BlobFrame> cameras;
    for (int f = 0; f < s.frame_count; ++f) {
      renderer.Render(f, &cameras, nullptr);
      for (const v1::BlobFrame& frame : cameras)
        if (Status st = writer->Write(frame); !st.ok()) return st;
    }
    if (Status st = done(dir / "blobs.pb", writer->Close()); !st.ok()) return st;
    summary.blobs = renderer.summary();
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return summary;
}

}  // namespace mocap::sim
