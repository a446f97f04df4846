#include "tests/unit/calibrator/real_recordings.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <optional>
#include <random>

#include "calibrator/marker_file_input.h"
#include "services/formats/c3d.h"

namespace mocap::calibrator {

Result<LabelledFile> LabelledFromFile(const std::filesystem::path& path) {
  formats::C3dReadOptions options;
  options.read_analog = false;
  Result<formats::C3dFile> file = formats::ReadC3d(path, options);
  if (!file.ok()) return file.status();
  const formats::C3dFile& c3d = file.value();
  LabelledFile out;
  out.sequence.rate_hz = c3d.point_rate_hz > 0 ? c3d.point_rate_hz : 120.0;
  out.sequence.frame_count = c3d.frame_count;
  for (int i = 0; i < c3d.point_count; ++i) {
    std::string label = i < static_cast<int>(c3d.labels.size()) ? c3d.labels[i] : "";
    if (const auto colon = label.find(':'); colon != std::string::npos)
      label = label.substr(colon + 1);
    std::vector<Eigen::Vector3d> trajectory(c3d.frame_count, MissingPoint());
    for (int f = 0; f < c3d.frame_count; ++f)
      if (c3d.IsValid(f, i)) trajectory[f] = c3d.PositionMetres(f, i);
    out.labels.push_back(label);
    out.sequence.positions.push_back(std::move(trajectory));
  }
  return out;
}

Result<PointCloudSequence> ShuffledClouds(const std::filesystem::path& path, uint64_t seed) {
  Result<PointCloudSequence> clouds = ReadPointClouds(path);
  if (!clouds.ok()) return clouds;
  std::mt19937_64 rng(seed);
  for (auto& frame : clouds->frames) std::shuffle(frame.begin(), frame.end(), rng);
  return clouds;
}

std::string TreeWithLabels(const SkeletonCalibration& c, const std::vector<std::string>& labels) {
  std::string t;
  const model::Skeleton& s = c.skeleton;
  for (int b = 0; b < s.bone_count(); ++b) {
    t += s.bone(b).name + " <- " + (s.bone(b).parent >= 0 ? s.bone(s.bone(b).parent).name : "-") +
         " [";
    for (int m = 0; m < static_cast<int>(c.bone_of_marker.size()); ++m)
      if (c.bone_of_marker[m] == b) t += " " + (m < static_cast<int>(labels.size()) ? labels[m] : "?");
    t += " ]\n";
  }
  return t;
}

void PrintSummary(const SkeletonCalibration& c) {
  const MarkerClusteringSummary& k = c.summary.clustering;
  std::cout << "clustering: " << k.bones_before_merge << " clusters, one-bone fit "
            << k.one_bone_fit_m * 1000 << " mm, merges (mm):";
  for (double f : k.merge_fits_m) std::cout << " " << f * 1000;
  std::cout << " -> " << k.bones << "\n";
  std::cout << c.skeleton.bone_count() << " bones, " << c.skeleton.marker_count()
            << " markers, joint cost " << c.summary.joint_cost_m * 1000 << " mm, "
            << c.summary.seconds << " s\n";
  for (const auto& b : c.summary.parameters.bones)
    std::cout << "  " << b.name << ": " << b.markers << " markers, length " << b.length_m * 1000
              << " mm, motion " << b.motion_rad * 180 / M_PI << " deg\n";
  for (const auto& w : c.summary.warnings) std::cout << "warning: " << w << "\n";
}

void ExpectMarkersOnBones(const SkeletonCalibration& c, const std::vector<std::string>& labels,
                          const std::map<std::string, std::string>& bone_of) {
  for (size_t m = 0; m < labels.size(); ++m) {
    const auto it = bone_of.find(labels[m]);
    if (it == bone_of.end()) continue;
    ASSERT_GE(c.bone_of_marker[m], 0) << it->first;
    EXPECT_EQ(c.skeleton.bone(c.bone_of_marker[m]).name, it->second) << it->first;
  }
}

const SkeletonCalibration* Cmu0101FromClouds(const std::string& path) {
  static std::optional<Result<SkeletonCalibration>> calibrated;
  if (!calibrated) {
    Result<PointCloudSequence> clouds = ShuffledClouds(path, 101);
    if (!clouds.ok()) {
      ADD_FAILURE() << clouds.status().message();
      return nullptr;
    }
    calibrated.emplace(CalibrateSkeleton(clouds.value(), {}));
    if (calibrated->ok()) PrintSummary(calibrated->value());
  }
  if (!calibrated->ok()) {
    ADD_FAILURE() << calibrated->status().message();
    return nullptr;
  }
  return &calibrated->value();
}

namespace {

struct AsfBone {
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  double length = 0;
  Eigen::Matrix3d axis = Eigen::Matrix3d::Identity();  // C: the bone's local axes
  std::vector<std::string> dof;
};

// XYZ Euler angles as ASF and AMC mean them (degrees): rotate about x first.
Eigen::Matrix3d EulerXyz(double x_deg, double y_deg, double z_deg) {
  const double k = M_PI / 180;
  return (Eigen::AngleAxisd(z_deg * k, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(y_deg * k, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(x_deg * k, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace

Result<std::vector<AsfPose>> PoseAsf(const std::filesystem::path& asf,
                                     const std::filesystem::path& amc) {
  std::ifstream asf_in(asf), amc_in(amc);
  if (!asf_in || !amc_in)
    return NotFound("cannot open " + asf.string() + " or " + amc.string());
  std::map<std::string, AsfBone> bones;
  std::map<std::string, std::vector<std::string>> children;
  std::string line, section, name;
  AsfBone bone;
  while (std::getline(asf_in, line)) {
    std::istringstream t(line);
    std::string key;
    if (!(t >> key) || key[0] == '#') continue;
    if (key[0] == ':') {
      section = key;
      continue;
    }
    if (section == ":bonedata") {
      if (key == "begin") bone = AsfBone{};
      else if (key == "end") bones[name] = bone;
      else if (key == "name") t >> name;
      else if (key == "direction")
        t >> bone.direction.x() >> bone.direction.y() >> bone.direction.z();
      else if (key == "length") t >> bone.length;
      else if (key == "axis") {
        double x = 0, y = 0, z = 0;
        t >> x >> y >> z;
        bone.axis = EulerXyz(x, y, z);
      } else if (key == "dof") {
        for (std::string d; t >> d;) bone.dof.push_back(d);
      }
    } else if (section == ":hierarchy" && key != "begin" && key != "end") {
      for (std::string child; t >> child;) children[key].push_back(child);
    }
  }
  const double metres = 0.0254 / 0.45;
  std::vector<AsfPose> poses;
  std::map<std::string, std::vector<double>> frame;
  auto pose = [&] {
    if (frame.empty()) return;
    AsfPose out;
    std::map<std::string, Eigen::Matrix3d> orientation;
    const std::vector<double> root = frame["root"];
    if (root.size() < 6) return;
    out["root"] = Eigen::Vector3d(root[0], root[1], root[2]) * metres;
    orientation["root"] = EulerXyz(root[3], root[4], root[5]);
    std::vector<std::string> todo = {"root"};
    while (!todo.empty()) {
      const std::string parent = todo.back();
      todo.pop_back();
      for (const std::string& child : children[parent]) {
        const AsfBone& b = bones[child];
        double angle[3] = {0, 0, 0};
        const std::vector<double>& values = frame[child];
        for (size_t d = 0; d < b.dof.size() && d < values.size(); ++d)
          if (b.dof[d].size() == 2 && b.dof[d][0] == 'r') angle[b.dof[d][1] - 'x'] = values[d];
        const Eigen::Matrix3d local = orientation[parent] * b.axis *
                                      EulerXyz(angle[0], angle[1], angle[2]) *
                                      b.axis.transpose();
        orientation[child] = local;
        out[child] = out[parent] + b.length * metres * (local * b.direction);
        todo.push_back(child);
      }
    }
    poses.push_back(std::move(out));
  };
  while (std::getline(amc_in, line)) {
    std::istringstream t(line);
    std::string key;
    if (!(t >> key) || key[0] == '#' || key[0] == ':') continue;
    if (std::all_of(key.begin(), key.end(), [](char ch) { return std::isdigit(ch); })) {
      pose();
      frame.clear();
      continue;
    }
    std::vector<double>& values = frame[key];
    for (double v; t >> v;) values.push_back(v);
  }
  pose();
  if (poses.empty()) return InvalidArgument(amc.string() + ": no frame posed");
  return poses;
}

}  // namespace mocap::calibrator
