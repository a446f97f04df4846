#include "services/sim/scenario.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "services/model/kinematics.h"
#include "services/sim/camera_rig.h"
#include "services/sim/occlusion.h"
#include "services/sim/random.h"

namespace mocap::sim {
namespace {

using Eigen::Vector3d;

struct ScenarioInfo {
  const char* name;
  const char* description;
  double default_seconds;
};

constexpr ScenarioInfo kScenarios[] = {
    {"tpose", "standing still in the T-pose", 3},
    {"gym", "calibration exercise: 1 s T-pose, then every joint through its range", 20},
    {"walk", "walking a loop around the volume", 12},
    {"reach", "standing, reaching forward, up, sideways and across with either arm", 10},
    {"head", "standing, head flexion/extension, bending, rotation and circles", 10},
    {"wand", "the calibration wand (markers at 0, 0.20, 0.50 m) waved through the volume", 30},
    {"mixed", "2-4 actors with different bodies and motions (walk, gym, head, walk)", 12},
};

const ScenarioInfo* FindScenario(const std::string& name) {
  for (const ScenarioInfo& s : kScenarios)
    if (name == s.name) return &s;
  return nullptr;
}

std::string Range(double v, const char* range) {
  char text[96];
  std::snprintf(text, sizeof text, "%g out of range (%s)", v, range);
  return text;
}

// Where actor k stands and what it does.
struct Placement {
  MotionKind motion;
  MotionOptions options;
};

std::vector<Placement> Place(const std::string& scenario, int actors, double seconds, double rate,
                             uint64_t seed) {
  // Standing spots 1.4 m apart front to back and 2.2 m side to side: a T-pose is at most 2 m
  // wide and a leg kicks 0.9 m forward, so neighbours never touch.
  static const Eigen::Vector2d kSpots[] = {{0, -1.1}, {0, 1.1},  {-1.4, -1.1},
                                           {-1.4, 1.1}, {1.4, -1.1}, {1.4, 1.1}};
  std::vector<Placement> out(actors);
  int walkers = 0, standing = 0;
  for (int k = 0; k < actors; ++k) {
    Placement& p = out[k];
    p.options.seconds = seconds;
    p.options.rate_hz = rate;
    p.options.seed = MixSeed(seed, kSeedMotion, k);
    if (scenario == "mixed") {
      static const MotionKind kinds[4] = {MotionKind::kWalk, MotionKind::kGym, MotionKind::kHead,
                                          MotionKind::kWalk};
      p.motion = kinds[k];
      p.options.loop_radius_m = 1.75;
      p.options.loop_phase_rad = k == 0 ? 0 : M_PI;
      // Inside the walkers' loop: the gym actor left of centre, the head actor right of it.
      if (k == 1) p.options.position = {-0.45, 0};
      if (k == 2) p.options.position = {0.85, 0.3};
      continue;
    }
    p.motion = ParseMotionKind(scenario).value();
    if (p.motion == MotionKind::kWalk) {
      p.options.loop_phase_rad = 2 * M_PI * walkers++ / actors;
    } else if (p.motion == MotionKind::kWand) {
      p.options.position = {0, 0};
    } else {
      p.options.position = actors == 1 ? Eigen::Vector2d(0, 0) : kSpots[standing++];
    }
  }
  return out;
}

// Hides markers until the missing fraction reaches the target: whole-limb dropouts first (their
// share), then gaps on single markers; the last gap is cut to land on the target exactly.
void AddRandomOcclusion(const ScenarioOptions& o, int frames, std::vector<ActorTruth>* actors,
                        int64_t samples, int64_t* missing) {
  const int64_t target = static_cast<int64_t>(std::llround(o.occlusion * samples));
  if (*missing >= target) return;
  const int64_t extra = target - *missing;
  const int64_t limb_target = *missing + static_cast<int64_t>(extra * o.limb_dropout_share);
  Rng rng(MixSeed(o.seed, kSeedOcclusion));
  const int n_actors = static_cast<int>(actors->size());

  // Limb dropouts: a random non-root bone and everything below it, for up to max_limb_dropout_s.
  const int max_frames = std::max(1, static_cast<int>(o.max_limb_dropout_s * o.rate_hz));
  for (int guard = 0; *missing < limb_target && guard < 100000; ++guard) {
    ActorTruth& a = (*actors)[rng.Int(0, n_actors - 1)];
    const model::Skeleton& s = a.skeleton();
    if (s.bone_count() < 2) break;
    const int bone = rng.Int(1, s.bone_count() - 1);
    std::vector<bool> in(s.bone_count(), false);
    in[bone] = true;
    for (int b = bone + 1; b < s.bone_count(); ++b)
      if (s.bone(b).parent >= 0 && in[s.bone(b).parent]) in[b] = true;
    const int length = rng.Int(std::max(1, max_frames / 5), max_frames);
    const int start = rng.Int(0, std::max(0, frames - 1));
    for (int f = start; f < std::min(frames, start + length) && *missing < limb_target; ++f)
      for (int m = 0; m < s.marker_count(); ++m) {
        uint8_t& seen = a.observed[static_cast<size_t>(f) * s.marker_count() + m];
        if (in[s.marker(m).bone] && seen) {
          seen = 0;
          ++*missing;
        }
      }
  }
  // Gaps of 2-40 frames on single markers.
  for (int guard = 0; *missing < target && guard < 10000000; ++guard) {
    ActorTruth& a = (*actors)[rng.Int(0, n_actors - 1)];
    const int nm = a.marker_count();
    if (nm == 0) continue;
    const int m = rng.Int(0, nm - 1);
    const int length = rng.Int(2, 40);
    const int start = rng.Int(0, std::max(0, frames - 1));
    for (int f = start; f < std::min(frames, start + length) && *missing < target; ++f) {
      uint8_t& seen = a.observed[static_cast<size_t>(f) * nm + m];
      if (seen) {
        seen = 0;
        ++*missing;
      }
    }
  }
}

// A ghost: a reflection that follows a body point for a few frames.
struct Ghost {
  int actor, marker;
  Vector3d offset;
  int last_frame;
};

}  // namespace

std::vector<std::string> ScenarioNames() {
  std::vector<std::string> names;
  for (const ScenarioInfo& s : kScenarios) names.emplace_back(s.name);
  return names;
}

std::string ScenarioDescription(const std::string& name) {
  const ScenarioInfo* s = FindScenario(name);
  return s ? s->description : "";
}

std::string ActorName(int index, int actor_count) {
  return actor_count == 1 ? "truth" : "actor" + std::to_string(index + 1);
}

Status ScenarioOptions::Validate() const {
  const ScenarioInfo* info = FindScenario(name);
  if (!info) {
    std::string valid;
    for (const std::string& n : ScenarioNames()) valid += (valid.empty() ? "" : ", ") + n;
    return InvalidArgument("unknown scenario '" + name + "' (valid: " + valid + ")");
  }
  if (cameras < 2 || cameras > 64) return InvalidArgument("--cameras " + Range(cameras, "2..64"));
  if (!(blob_noise_px >= 0 && blob_noise_px <= 5))
    return InvalidArgument("--blob-noise-px " + Range(blob_noise_px, "0..5 px"));
  if (!(ghost_rate >= 0 && ghost_rate <= 1))
    return InvalidArgument("--ghost-rate " + Range(ghost_rate, "0..1 ghosts per marker"));
  if (!(occlusion >= 0 && occlusion <= 0.9))
    return InvalidArgument("--occlusion " + Range(occlusion, "0..0.9"));
  if (!(limb_dropout_share >= 0 && limb_dropout_share <= 1))
    return InvalidArgument("limb_dropout_share " + Range(limb_dropout_share, "0..1"));
  if (!(max_limb_dropout_s > 0 && max_limb_dropout_s <= 10))
    return InvalidArgument("max_limb_dropout_s " + Range(max_limb_dropout_s, "0..10 s"));
  const std::string n = name;
  if (n == "mixed") {
    if (actors != 0 && (actors < 2 || actors > 4))
      return InvalidArgument("--actors " + Range(actors, "2..4 for mixed"));
  } else if (n == "wand") {
    if (actors != 0 && actors != 1) return InvalidArgument("--actors " + Range(actors, "1 for wand"));
  } else if (n == "walk") {
    if (actors < 0 || actors > 8) return InvalidArgument("--actors " + Range(actors, "1..8 for walk"));
  } else if (actors < 0 || actors > 6) {
    return InvalidArgument("--actors " + Range(actors, ("1..6 for " + n).c_str()));
  }
  if (seconds != 0 && !(seconds >= 0.1 && seconds <= 600))
    return InvalidArgument("--seconds " + Range(seconds, "0.1..600 s, or 0 for the default"));
  if (!(rate_hz >= 1 && rate_hz <= 2000)) return InvalidArgument("--rate " + Range(rate_hz, "1..2000 Hz"));
  if (!(marker_noise_m >= 0 && marker_noise_m <= 0.01))
    return InvalidArgument("marker_noise_m " + Range(marker_noise_m, "0..0.01 m"));
  if (!(wobble_m >= 0 && wobble_m <= 0.02)) return InvalidArgument("wobble_m " + Range(wobble_m, "0..0.02 m"));
  if (random_markers_min < 1 || random_markers_max > 8 || random_markers_min > random_markers_max)
    return InvalidArgument("--random-markers-min/max [" + std::to_string(random_markers_min) + ", " +
                           std::to_string(random_markers_max) + "] invalid (1 <= min <= max <= 8)");
  if (Result<MarkerSet> set = ParseMarkerSet(marker_set); !set.ok())
    return InvalidArgument("--marker-set: " + set.status().message());
  return Status::Ok();
}

Result<Scenario> MakeScenario(const ScenarioOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  if (Status s = options.Validate(); !s.ok()) return s;
  Scenario sc;
  sc.options = options;
  ScenarioOptions& o = sc.options;
  const ScenarioInfo* info = FindScenario(o.name);
  if (o.actors == 0) o.actors = o.name == "mixed" ? 2 : 1;
  if (o.seconds == 0) o.seconds = info->default_seconds;
  sc.name = o.name;
  sc.seed = o.seed;
  sc.rate_hz = o.rate_hz;

  RigOptions rig_options;
  rig_options.cameras = o.cameras;
  rig_options.frame_rate_hz = o.rate_hz;
  rig_options.seed = o.seed;
  Result<v1::CameraRig> rig = MakeRig(rig_options);
  if (!rig.ok()) return rig.status();
  sc.rig = std::move(rig).value();
  std::vector<CameraModel> cameras;
  for (const v1::Camera& c : sc.rig.cameras()) cameras.push_back(CameraModel::FromProto(c).value());
  std::vector<Vector3d> eyes;
  for (const CameraModel& c : cameras) eyes.push_back(c.Centre());

  // Bodies and motions.
  const std::vector<Placement> placements = Place(o.name, o.actors, o.seconds, o.rate_hz, o.seed);
  const MarkerSet marker_set = ParseMarkerSet(o.marker_set).value();
  for (int k = 0; k < o.actors; ++k) {
    ActorTruth a;
    if (o.name == "wand") {
      a.body = MakeWand(ActorName(k, o.actors));
    } else {
      BodyOptions b;
      b.name = ActorName(k, o.actors);
      b.marker_set = marker_set;
      b.wobble_m = o.wobble_m;
      b.articulation = o.articulation;
      b.random_markers_min = o.random_markers_min;
      b.random_markers_max = o.random_markers_max;
      a.body = MakeHumanoid(MixSeed(o.seed, kSeedBody, k), b);
    }
    Result<Motion> motion = MakeMotion(placements[k].motion, a.body, placements[k].options);
    if (!motion.ok()) return motion.status().WithContext("actor " + a.body.skeleton.name());
    a.motion = std::move(motion).value();
    sc.actors.push_back(std::move(a));
  }
  const int frames = sc.actors.front().motion.frame_count;
  sc.frame_count = frames;

  // Truth per frame, and which markers at least two cameras see.
  const double skin = 0.009;
  std::vector<std::vector<Eigen::Isometry3d>> poses(sc.actors.size());
  std::vector<Vector3d> markers;
  WorldCapsules flesh;
  int64_t samples = 0, missing = 0, camera_hidden = 0;
  for (ActorTruth& a : sc.actors) {
    a.joint_centres.resize(static_cast<size_t>(frames) * a.bone_count());
    a.markers.resize(static_cast<size_t>(frames) * a.marker_count());
    a.camera_count.assign(static_cast<size_t>(frames) * a.marker_count(), 0);
    a.observed.assign(static_cast<size_t>(frames) * a.marker_count(), 1);
  }
  for (int f = 0; f < frames; ++f) {
    flesh.Clear();
    for (size_t k = 0; k < sc.actors.size(); ++k) {
      ActorTruth& a = sc.actors[k];
      model::ForwardKinematics(a.skeleton(), a.Parameters(f), &poses[k]);
      for (int b = 0; b < a.bone_count(); ++b)
        a.joint_centres[static_cast<size_t>(f) * a.bone_count() + b] = poses[k][b].translation();
      WobbledMarkerPositions(a.body, poses[k], a.motion.TimeOf(f), &markers);
      std::copy(markers.begin(), markers.end(), a.markers.begin() + static_cast<size_t>(f) * a.marker_count());
      flesh.Add(a.body, poses[k], static_cast<int>(k));
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      flesh.SetEye(eyes[c]);
      for (ActorTruth& a : sc.actors)
        for (int m = 0; m < a.marker_count(); ++m) {
          const size_t i = static_cast<size_t>(f) * a.marker_count() + m;
          Eigen::Vector2d pixel;
          if (!cameras[c].ProjectVisible(a.markers[i], &pixel, 1.0)) continue;
          if (flesh.BlocksFromEye(a.markers[i], skin)) continue;
          if (a.camera_count[i] < 255) ++a.camera_count[i];
        }
    }
    for (ActorTruth& a : sc.actors)
      for (int m = 0; m < a.marker_count(); ++m) {
        const size_t i = static_cast<size_t>(f) * a.marker_count() + m;
        ++samples;
        if (o.camera_occlusion && a.camera_count[i] < 2) {
          a.observed[i] = 0;
          ++missing;
          ++camera_hidden;
        }
      }
  }
  AddRandomOcclusion(o, frames, &sc.actors, samples, &missing);

  // The cloud: noisy present markers plus ghosts, shuffled.
  Rng noise(MixSeed(o.seed, kSeedNoise));
  Rng ghost_rng(MixSeed(o.seed, kSeedGhosts));
  Rng shuffle(MixSeed(o.seed, kSeedShuffle));
  std::vector<Ghost> ghosts;
  double births_due = 0;
  const double mean_life = 6.5;  // frames: lifetimes are uniform in 1..12
  int64_t ghost_points = 0;
  sc.observed.resize(frames);
  std::vector<std::pair<int, int>> present;
  for (int f = 0; f < frames; ++f) {
    std::vector<ObservedPoint>& cloud = sc.observed[f];
    present.clear();
    for (size_t k = 0; k < sc.actors.size(); ++k) {
      const ActorTruth& a = sc.actors[k];
      for (int m = 0; m < a.marker_count(); ++m)
        if (a.Observed(f, m)) present.push_back({static_cast<int>(k), m});
    }
    cloud.reserve(present.size() + 8);
    for (const auto& [k, m] : present) {
      ObservedPoint p;
      p.actor = k;
      p.marker = m;
      p.position = sc.actors[k].Marker(f, m) +
                   o.marker_noise_m * Vector3d(noise.Normal(), noise.Normal(), noise.Normal());
      cloud.push_back(p);
    }
    // Births keep the expected number of live ghosts at ghost_rate x present markers.
    births_due += o.ghost_rate * static_cast<double>(present.size()) / mean_life;
    while (births_due >= 1 && !present.empty()) {
      births_due -= 1;
      const auto& [k, m] = present[ghost_rng.Int(0, static_cast<int>(present.size()) - 1)];
      Vector3d dir(ghost_rng.Normal(), ghost_rng.Normal(), ghost_rng.Normal());
      if (dir.norm() < 1e-9) dir = Vector3d::UnitZ();
      ghosts.push_back({k, m, dir.normalized() * ghost_rng.Uniform(0.02, 0.15),
                        f + ghost_rng.Int(1, 12) - 1});
    }
    size_t live = 0;
    for (const Ghost& g : ghosts) {
      if (g.last_frame < f) continue;
      ghosts[live++] = g;
      ObservedPoint p;
      p.position = sc.actors[g.actor].Marker(f, g.marker) + g.offset +
                   o.marker_noise_m * Vector3d(noise.Normal(), noise.Normal(), noise.Normal());
      cloud.push_back(p);
      ++ghost_points;
    }
    ghosts.resize(live);
    for (int i = static_cast<int>(cloud.size()) - 1; i > 0; --i)
      std::swap(cloud[i], cloud[shuffle.Int(0, i)]);
  }

  sc.summary.frames = frames;
  sc.summary.marker_samples = samples;
  sc.summary.missing_samples = missing;
  sc.summary.camera_hidden_samples = camera_hidden;
  sc.summary.ghost_points = ghost_points;
  sc.summary.generation_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return sc;
}

}  // namespace mocap::sim
