#include "tests/unit/calibrator/synthetic_gym.h"

#include <algorithm>
#include <cmath>

namespace mocap::calibrator::testing {
namespace {

struct BoneSpec {
  const char* name;
  const char* parent;
  Eigen::Vector3d offset;  // in the parent frame (x forward, y left, z up), metres at scale 1
  Eigen::Vector3d extent;  // direction and length of the bone, for placing markers
};

std::vector<BoneSpec> Body(bool arms) {
  std::vector<BoneSpec> b = {
      {"Hips", "", {0, 0, 0.95}, {0, 0, 0.12}},
      {"Chest", "Hips", {0, 0, 0.25}, {0, 0, 0.28}},
      {"Head", "Chest", {0, 0, 0.30}, {0, 0, 0.2}},
      {"LeftUpperLeg", "Hips", {0, 0.09, -0.06}, {0, 0, -0.42}},
      {"LeftLowerLeg", "LeftUpperLeg", {0, 0, -0.42}, {0, 0, -0.41}},
      {"LeftFoot", "LeftLowerLeg", {0, 0, -0.41}, {0.16, 0, -0.05}},
      {"RightUpperLeg", "Hips", {0, -0.09, -0.06}, {0, 0, -0.42}},
      {"RightLowerLeg", "RightUpperLeg", {0, 0, -0.42}, {0, 0, -0.41}},
      {"RightFoot", "RightLowerLeg", {0, 0, -0.41}, {0.16, 0, -0.05}},
  };
  if (arms) {
    b.push_back({"LeftUpperArm", "Chest", {0, 0.19, 0.24}, {0, 0.29, 0}});
    b.push_back({"LeftLowerArm", "LeftUpperArm", {0, 0.29, 0}, {0, 0.26, 0}});
    b.push_back({"RightUpperArm", "Chest", {0, -0.19, 0.24}, {0, -0.29, 0}});
    b.push_back({"RightLowerArm", "RightUpperArm", {0, -0.29, 0}, {0, -0.26, 0}});
  }
  return b;
}

}  // namespace

GymSequence MakeGymSequence(const GymOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  const auto specs = Body(o.arms);
  v1::SkeletonModel model;
  model.set_name("truth");
  int marker_id = 0;
  for (const auto& s : specs) {
    v1::Bone* bone = model.add_bones();
    bone->set_name(s.name);
    bone->set_parent(s.parent);
    bone->set_joint(std::string(s.parent).empty() ? v1::JOINT_TYPE_FREE : v1::JOINT_TYPE_BALL);
    const Eigen::Vector3d offset = o.scale * (std::string(s.parent).empty()
                                                  ? Eigen::Vector3d::Zero() : s.offset);
    model::ToProto(offset, bone->mutable_rest_offset());
    bone->set_length_m(o.scale * s.extent.norm());
    // Markers: spread along the bone and around it, away from the joint and off its axis.
    int count = o.markers_per_bone > 0 ? o.markers_per_bone : 3;
    if (std::string(s.name) == "Hips" || std::string(s.name) == "Chest") count = std::max(count, 4);
    const Eigen::Vector3d along = s.extent.normalized();
    Eigen::Vector3d side = along.cross(Eigen::Vector3d::UnitZ());
    if (side.norm() < 0.1) side = along.cross(Eigen::Vector3d::UnitX());
    side.normalize();
    const Eigen::Vector3d third = along.cross(side);
    for (int k = 0; k < count; ++k) {
      const double t = 0.3 + 0.5 * (k + 0.5) / count + 0.05 * uni(rng);
      const double angle = 2 * M_PI * k / count + 0.7 * uni(rng);
      const double radius = 0.05 + 0.03 * uni(rng);
      const Eigen::Vector3d p = o.scale * (t * s.extent) +
                                radius * (std::cos(angle) * side + std::sin(angle) * third);
      v1::ModelMarker* m = model.add_markers();
      m->set_name("M" + std::to_string(marker_id++));
      m->set_bone(s.name);
      model::ToProto(p, m->mutable_offset());
    }
  }
  GymSequence out;
  Result<model::Skeleton> skeleton = model::Skeleton::FromProto(model);
  out.truth = skeleton.value();
  const model::Skeleton& sk = out.truth;
  const int frames = static_cast<int>(o.seconds * o.rate_hz);
  out.clouds.rate_hz = o.rate_hz;
  out.clouds.source = "gym";
  out.clouds.declared_points = sk.marker_count();
  out.joints.assign(sk.bone_count(), std::vector<Eigen::Vector3d>(frames));
  // Per degree of freedom: amplitude, frequency, phase.
  const int np = sk.parameter_count();
  std::vector<double> amp(np), freq(np), phase(np);
  for (int i = 0; i < np; ++i) {
    amp[i] = 0.35 + 0.4 * uni(rng);
    freq[i] = 0.15 + 0.5 * uni(rng);
    phase[i] = 2 * M_PI * uni(rng);
  }
  std::vector<int> dropout(sk.marker_count(), 0);
  struct Ghost {
    Eigen::Vector3d p;
    int left;
  };
  std::vector<Ghost> ghosts;
  std::poisson_distribution<int> ghost_count(o.ghosts_per_frame);
  std::vector<double> params(np);
  std::vector<Eigen::Isometry3d> world;
  std::vector<Eigen::Vector3d> markers;
  const Eigen::Isometry3d world_rotation(o.world);
  for (int f = 0; f < frames; ++f) {
    const double t = f / o.rate_hz;
    // T-pose for the first half second, then every joint moves.
    const double ramp = std::clamp((t - 0.5) / 1.0, 0.0, 1.0);
    for (int i = 0; i < np; ++i)
      params[i] = ramp * amp[i] * (std::sin(2 * M_PI * freq[i] * (t - 0.5) + phase[i]) -
                                   std::sin(phase[i]));
    // The root: slow drift and turn, not the big swings of the limbs.
    params[0] = 0.2 * std::sin(0.3 * t);
    params[1] = 0.2 * std::sin(0.2 * t);
    params[2] = 0.03 * std::sin(0.5 * t);
    params[3] *= 0.3;
    params[4] *= 0.3;
    params[5] = ramp * 0.8 * std::sin(0.25 * (t - 0.5));
    model::ForwardKinematics(sk, params, &world);
    model::MarkerPositions(sk, world, &markers);
    for (int b = 0; b < sk.bone_count(); ++b)
      out.joints[b][f] = world_rotation * world[b].translation();
    std::vector<std::pair<Eigen::Vector3d, int>> cloud;
    for (int m = 0; m < sk.marker_count(); ++m) {
      if (dropout[m] > 0) {
        --dropout[m];
        continue;
      }
      if (f > o.rate_hz && uni(rng) < o.dropout_start) {
        dropout[m] = 1 + static_cast<int>(-o.dropout_frames * std::log(1 - uni(rng)));
        continue;
      }
      const Eigen::Vector3d noise(gauss(rng), gauss(rng), gauss(rng));
      cloud.push_back({world_rotation * markers[m] + o.noise_m * noise, m});
    }
    for (int g = ghost_count(rng); g > 0; --g) {
      const Eigen::Vector3d c = world[0].translation();
      ghosts.push_back({world_rotation * (c + Eigen::Vector3d(gauss(rng) * 0.5, gauss(rng) * 0.5,
                                                              gauss(rng) * 0.6)),
                        o.ghost_frames});
    }
    for (auto& g : ghosts) {
      cloud.push_back({g.p, -1});
      --g.left;
    }
    ghosts.erase(std::remove_if(ghosts.begin(), ghosts.end(), [](const Ghost& g) {
                   return g.left <= 0;
                 }), ghosts.end());
    std::shuffle(cloud.begin(), cloud.end(), rng);
    std::vector<Eigen::Vector3d> points;
    std::vector<int> labels;
    for (const auto& [p, l] : cloud) {
      points.push_back(p);
      labels.push_back(l);
    }
    out.clouds.frames.push_back(std::move(points));
    out.labels.push_back(std::move(labels));
  }
  return out;
}

Result<GymSequence> MakeStudioGym(const sim::ScenarioOptions& options) {
  Result<sim::Scenario> scenario = sim::MakeScenario(options);
  if (!scenario.ok()) return scenario.status();
  const sim::ActorTruth& actor = scenario->actors[0];
  GymSequence out;
  out.truth = actor.skeleton();
  out.clouds.source = "sim " + options.name + " seed " + std::to_string(options.seed);
  out.clouds.rate_hz = scenario->rate_hz;
  out.clouds.declared_points = actor.marker_count();
  const int frames = scenario->frame_count;
  out.joints.assign(actor.bone_count(), std::vector<Eigen::Vector3d>(frames));
  out.frames.assign(actor.bone_count(), std::vector<Eigen::Isometry3d>(frames));
  std::vector<Eigen::Isometry3d> world_from_bone;
  for (int f = 0; f < frames; ++f) {
    model::ForwardKinematics(out.truth, actor.Parameters(f), &world_from_bone);
    for (int b = 0; b < actor.bone_count(); ++b) {
      out.joints[b][f] = actor.JointCentre(f, b);
      out.frames[b][f] = world_from_bone[b];
    }
    std::vector<Eigen::Vector3d> points;
    std::vector<int> labels;
    for (const sim::ObservedPoint& p : scenario->observed[f]) {
      if (p.actor > 0) continue;
      points.push_back(p.position);
      labels.push_back(p.marker);
    }
    out.clouds.frames.push_back(std::move(points));
    out.labels.push_back(std::move(labels));
  }
  return out;
}

LabelledSequence TruthTrajectories(const GymSequence& gym) {
  LabelledSequence s;
  s.rate_hz = gym.clouds.rate_hz;
  s.frame_count = gym.clouds.frame_count();
  s.positions.assign(gym.truth.marker_count(),
                     std::vector<Eigen::Vector3d>(s.frame_count, MissingPoint()));
  for (int f = 0; f < s.frame_count; ++f)
    for (size_t i = 0; i < gym.labels[f].size(); ++i)
      if (gym.labels[f][i] >= 0) s.positions[gym.labels[f][i]][f] = gym.clouds.frames[f][i];
  return s;
}

}  // namespace mocap::calibrator::testing
