#include "services/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "services/model/kinematics.h"
#include "services/sim/random.h"

namespace mocap::sim {
namespace {

using Eigen::Vector3d;
constexpr double kPi = M_PI;

// Minimum-jerk blend 0 -> 1 on [0, 1]: zero velocity and acceleration at both ends (C2 joins).
double MinJerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10 + u * (-15 + 6 * u));
}

// One degree of freedom of the skeleton: where it sits in the parameter vector and its range.
struct Dof {
  int param = -1;
  double lo = -kPi, hi = kPi;
  // -1 when an anatomical value must be negated (x and z of right-side ball joints).
  double side = 1;
  bool ok() const { return param >= 0; }
};

// Finds DOFs by template bone name; a bone the body lacks gives an invalid Dof.
class DofTable {
 public:
  explicit DofTable(const model::Skeleton& s) : s_(s) {}
  Dof Get(const std::string& bone, int component) const {
    Dof d;
    const int b = s_.FindBone(bone);
    if (b < 0) return d;
    const model::BoneDef& def = s_.bone(b);
    if (component >= model::JointRotationCount(def.joint)) return d;
    d.param = def.first_parameter + component + (def.joint == v1::JOINT_TYPE_FREE ? 3 : 0);
    if (!def.limits.empty()) {
      d.lo = def.limits[component].min_rad;
      d.hi = def.limits[component].max_rad;
    }
    if (def.joint == v1::JOINT_TYPE_BALL && bone.starts_with("Right") && component != 1)
      d.side = -1;
    return d;
  }
  // Every rotational DOF of the named bones.
  std::vector<Dof> All(std::initializer_list<const char*> bones) const {
    std::vector<Dof> out;
    for (const char* name : bones)
      for (int k = 0; k < 3; ++k)
        if (Dof d = Get(name, k); d.ok()) out.push_back(d);
    return out;
  }

 private:
  const model::Skeleton& s_;
};

// Sets an anatomical value (left-side convention), clamped into the range.
void Put(const Dof& d, double anatomical, double* p) {
  if (!d.ok()) return;
  p[d.param] = std::clamp(d.side * anatomical, d.lo, d.hi);
}

// A phase of oscillation: between t0 and t1 each DOF swings through `fraction` of its range at
// its own frequency (at least one full period on the plateau, so both ends are reached), blended
// in and out of the base posture with minimum-jerk ramps.
struct Oscillation {
  double t0 = 0, t1 = 0;
  double fraction = 0.92;
  std::vector<Dof> dofs;
  std::vector<double> frequency, phase_offset;
};

Oscillation MakeOscillation(double t0, double t1, std::vector<Dof> dofs, Rng& rng,
                            double fraction = 0.92) {
  Oscillation o;
  o.t0 = t0;
  o.t1 = t1;
  o.fraction = fraction;
  o.dofs = std::move(dofs);
  const double ramp = std::min(0.4, (t1 - t0) / 4);
  const double plateau = (t1 - t0) - 2 * ramp;
  for (size_t k = 0; k < o.dofs.size(); ++k) {
    o.frequency.push_back((1.0 + 0.31 * (k % 4) + rng.Uniform(0, 0.2)) / plateau);
    o.phase_offset.push_back(rng.Bernoulli(0.5) ? 0 : kPi);
  }
  return o;
}

// Adds the oscillation's effect at time t onto the parameters `p` (which hold the base posture).
void Apply(const Oscillation& o, double t, double* p) {
  if (t <= o.t0 || t >= o.t1) return;
  const double ramp = std::min(0.4, (o.t1 - o.t0) / 4);
  const double w = MinJerk((t - o.t0) / ramp) * (1 - MinJerk((t - (o.t1 - ramp)) / ramp));
  for (size_t k = 0; k < o.dofs.size(); ++k) {
    const Dof& d = o.dofs[k];
    if (!d.ok()) continue;
    const double base = p[d.param];
    const double mid = (d.lo + d.hi) / 2, half = o.fraction * (d.hi - d.lo) / 2;
    // Start the swing where the base is, so that blending in adds no jump in velocity.
    const double start = std::asin(std::clamp((base - mid) / half, -1.0, 1.0));
    const double phi = o.phase_offset[k] == 0 ? start : kPi - start;
    const double target =
        mid + half * std::sin(2 * kPi * o.frequency[k] * (t - o.t0) + phi);
    p[d.param] = std::clamp((1 - w) * base + w * target, d.lo, d.hi);
  }
}

// A keyframed DOF: minimum-jerk transitions between (time, value) keys, held after the last.
struct Track {
  Dof dof;
  std::vector<std::pair<double, double>> keys;
  double At(double t) const {
    if (keys.empty()) return 0;
    if (t <= keys.front().first) return keys.front().second;
    for (size_t i = 1; i < keys.size(); ++i)
      if (t < keys[i].first) {
        const auto& [ta, va] = keys[i - 1];
        const auto& [tb, vb] = keys[i];
        return va + (vb - va) * MinJerk((t - ta) / (tb - ta));
      }
    return keys.back().second;
  }
};

// Relaxed standing: arms down by the sides, elbows and knees slightly bent.
void StandingPosture(const DofTable& t, double* p) {
  for (const char* side : {"Left", "Right"}) {
    const std::string s = side;
    Put(t.Get(s + "UpperArm", 0), -1.3, p);
    Put(t.Get(s + "UpperArm", 2), -0.1, p);
    Put(t.Get(s + "LowerArm", 0), 0.25, p);
    Put(t.Get(s + "LowerLeg", 0), 0.04, p);
  }
}

struct Root {
  Vector3d position;
  Eigen::Quaterniond rotation;
};

class MotionBuilder {
 public:
  MotionBuilder(MotionKind kind, const ActorBody& body, const MotionOptions& o)
      : kind_(kind), body_(body), o_(o), dofs_(body.skeleton), rng_(MixSeed(o.seed, kSeedMotion)) {}

  Motion Build() {
    Motion m;
    m.kind = kind_;
    m.rate_hz = o_.rate_hz;
    m.frame_count = std::max(1, static_cast<int>(std::llround(o_.seconds * o_.rate_hz)));
    m.parameter_count = body_.skeleton.parameter_count();
    m.parameters.assign(static_cast<size_t>(m.frame_count) * m.parameter_count, 0.0);
    Prepare();
    Vector3d previous_rotation(0, 0, o_.heading_rad);
    for (int f = 0; f < m.frame_count; ++f) {
      double* p = m.parameters.data() + static_cast<size_t>(f) * m.parameter_count;
      const double t = f / o_.rate_hz;
      Root root = Pose(t, p);
      p[0] = root.position.x();
      p[1] = root.position.y();
      p[2] = root.position.z();
      // The shortest rotation vector (|v| <= pi): an unwrapped one would pass |v| = 2 pi, where
      // the axis of a nearly identity rotation is undefined and tiny tilts swing it around.
      previous_rotation = model::RotationVectorFromQuaternion(root.rotation);
      p[3] = previous_rotation.x();
      p[4] = previous_rotation.y();
      p[5] = previous_rotation.z();
    }
    return m;
  }

 private:
  Root Standing(double sway_t) const {
    Root r;
    const double h = body_.standing_root_height_m;
    r.position = Vector3d(o_.position.x(), o_.position.y(), h) +
                 Vector3d(0.003 * std::sin(2 * kPi * 0.23 * sway_t + sway_phase_),
                          0.002 * std::sin(2 * kPi * 0.17 * sway_t), 0);
    r.rotation = Eigen::AngleAxisd(o_.heading_rad, Vector3d::UnitZ());
    return r;
  }

  void Prepare() {
    sway_phase_ = rng_.Uniform(0, 2 * kPi);
    switch (kind_) {
      case MotionKind::kGym: PrepareGym(); break;
      case MotionKind::kHead: PrepareHead(); break;
      case MotionKind::kReach: PrepareReach(); break;
      default: break;
    }
  }

  void PrepareGym() {
    // The default exercise fills 16.5 s after the first second of T-pose; longer or shorter
    // requests stretch it.
    const double scale = std::max(0.25, (o_.seconds - 1.5) / 16.5);
    double t = 1.0;
    auto phase = [&](double seconds, std::vector<Dof> dofs, double fraction = 0.92) {
      const double t1 = t + seconds * scale;
      phases_.push_back(MakeOscillation(t, t1, std::move(dofs), rng_, fraction));
      t = t1;
    };
    phase(2.0, dofs_.All({"Head", "Neck"}));
    phase(2.0, dofs_.All({"Spine", "Chest"}));
    phase(2.5, dofs_.All({"LeftShoulder", "RightShoulder", "LeftUpperArm", "RightUpperArm"}));
    phase(2.0, dofs_.All({"LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand"}));
    phase(2.5, dofs_.All({"LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes"}));
    phase(2.5, dofs_.All({"RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToes"}));
    // Combined: arms, trunk and head together, knees half way.
    std::vector<Dof> combined = dofs_.All({"LeftUpperArm", "RightUpperArm", "LeftLowerArm",
                                           "RightLowerArm", "Chest", "Head"});
    phase(3.0, combined, 0.7);
  }

  void PrepareHead() {
    const double cycle = 2.5;
    int which = 0;
    for (double t = 0.5; t + cycle <= o_.seconds + 1e-9; t += cycle, ++which) {
      std::vector<Dof> dofs;
      const int k = which % 4;
      for (const char* bone : {"Head", "Neck"})
        for (int c = 0; c < 3; ++c)
          if (k == 3 || (k == 0 && c == 1) || (k == 1 && c == 0) || (k == 2 && c == 2))
            if (Dof d = dofs_.Get(bone, c); d.ok()) dofs.push_back(d);
      phases_.push_back(MakeOscillation(t, t + cycle, std::move(dofs), rng_, 0.85));
    }
  }

  void PrepareReach() {
    struct Target {
      double x, y, z, elbow, chest;
    };
    const Target targets[] = {
        {-0.15, 0.0, -1.45, 0.1, 0.05},   // forward
        {1.25, 0.3, -0.25, 0.15, -0.05},  // up
        {0.0, 0.0, 0.05, 0.05, 0.0},      // to the side
        {-0.35, 0.4, -1.5, 0.6, 0.08},    // across the body
        {-0.8, 0.0, -1.0, 0.3, 0.25},     // low and forward
    };
    int order[5] = {0, 1, 2, 3, 4};
    for (int i = 4; i > 0; --i) std::swap(order[i], order[rng_.Int(0, i)]);
    const double move = 0.9, hold = 0.4, pause = 0.2;
    for (const char* side : {"Left", "Right"}) {
      const std::string s = side;
      for (int c = 0; c < 3; ++c) tracks_.push_back({dofs_.Get(s + "UpperArm", c), {}});
      tracks_.push_back({dofs_.Get(s + "LowerArm", 0), {}});
    }
    tracks_.push_back({dofs_.Get("Chest", 1), {}});
    // Rest values (anatomical) of the tracks: arms down.
    const double rest[9] = {-1.3, 0, -0.1, 0.25, -1.3, 0, -0.1, 0.25, 0};
    for (int k = 0; k < 9; ++k) tracks_[k].keys.push_back({0.0, rest[k]});
    double t = 0.5;
    for (int n = 0; t + 2 * move + hold <= o_.seconds; ++n) {
      const Target& g = targets[order[n % 5]];
      const int arm = (n + static_cast<int>(o_.seed)) % 2;
      const int base = arm * 4;
      const double goal[4] = {g.x, g.y, g.z, g.elbow};
      for (int k = 0; k < 9; ++k) {
        const double last = tracks_[k].keys.back().second;
        double v = last;
        if (k >= base && k < base + 4) v = goal[k - base];
        if (k == 8) v = g.chest;
        tracks_[k].keys.push_back({t, last});
        tracks_[k].keys.push_back({t + move, v});
        tracks_[k].keys.push_back({t + move + hold, v});
        tracks_[k].keys.push_back({t + 2 * move + hold, rest[k]});
      }
      t += 2 * move + hold + pause;
    }
  }

  Root Pose(double t, double* p) {
    switch (kind_) {
      case MotionKind::kTPose: {
        Put(dofs_.Get("Chest", 1), 0.012 * std::sin(2 * kPi * 0.25 * t), p);
        return Standing(t);
      }
      case MotionKind::kGym:
        for (const Oscillation& o : phases_) Apply(o, t, p);
        return Standing(t);
      case MotionKind::kHead:
        StandingPosture(dofs_, p);
        for (const Oscillation& o : phases_) Apply(o, t, p);
        return Standing(t);
      case MotionKind::kReach:
        StandingPosture(dofs_, p);
        for (const Track& track : tracks_) Put(track.dof, track.At(t), p);
        return Standing(t);
      case MotionKind::kWalk: return Walk(t, p);
      case MotionKind::kWand: return Wand(t);
    }
    return Standing(t);
  }

  Root Walk(double t, double* p) {
    const double speed = 1.2, ramp = 1.0;
    const double u = std::min(t / ramp, 1.0);
    // Distance: the integral of speed * MinJerk(t / ramp).
    const double distance = t < ramp ? speed * ramp * (2.5 * std::pow(u, 4) - 3 * std::pow(u, 5) + std::pow(u, 6))
                                     : speed * (t - ramp / 2);
    const double w = MinJerk(u);
    const double stride = 0.8 * std::max(body_.height_m, 1.0);
    const double phi = 2 * kPi * distance / stride;
    StandingPosture(dofs_, p);
    for (int side = 0; side < 2; ++side) {
      const std::string s = side == 0 ? "Left" : "Right";
      const double ph = phi + side * kPi;
      Put(dofs_.Get(s + "UpperLeg", 1), w * (-0.1 - 0.38 * std::sin(ph)), p);
      Put(dofs_.Get(s + "LowerLeg", 0),
          0.04 + w * (0.4 + 0.3 * std::sin(ph - 1.1) + 0.08 * std::sin(2 * ph)), p);
      Put(dofs_.Get(s + "Foot", 0), w * (0.05 + 0.2 * std::sin(ph + 0.6)), p);
      Put(dofs_.Get(s + "UpperArm", 2), -0.1 + w * 0.28 * std::sin(ph), p);
      Put(dofs_.Get(s + "LowerArm", 0), 0.25 + w * 0.12 * (1 - std::cos(ph)), p);
    }
    Put(dofs_.Get("Chest", 2), -0.06 * w * std::sin(phi), p);
    Put(dofs_.Get("Head", 2), 0.03 * w * std::sin(phi), p);
    const double angle = o_.loop_phase_rad + distance / o_.loop_radius_m;
    Root r;
    r.position = Vector3d(o_.position.x() + o_.loop_radius_m * std::cos(angle),
                          o_.position.y() + o_.loop_radius_m * std::sin(angle),
                          body_.standing_root_height_m - 0.012 * w + 0.012 * w * std::cos(2 * phi));
    r.rotation = Eigen::AngleAxisd(angle + kPi / 2 + 0.07 * w * std::sin(phi), Vector3d::UnitZ()) *
                 Eigen::AngleAxisd(0.03 * w * std::sin(phi), Vector3d::UnitX());
    return r;
  }

  Root Wand(double t) const {
    const Vector3d& e = o_.sweep_half_extent_m;
    Root r;
    // Incommensurate frequencies so the path fills the box; ~1 m/s at the box's default size.
    r.position = Vector3d(o_.position.x() + e.x() * std::sin(2 * kPi * 0.071 * t + sway_phase_),
                          o_.position.y() + e.y() * std::sin(2 * kPi * 0.053 * t + 1.3),
                          1.1 + e.z() * std::sin(2 * kPi * 0.137 * t + 0.4));
    r.rotation = Eigen::AngleAxisd(2 * kPi * 0.09 * t + o_.heading_rad, Vector3d::UnitZ()) *
                 Eigen::AngleAxisd(0.7 * std::sin(2 * kPi * 0.11 * t), Vector3d::UnitY()) *
                 Eigen::AngleAxisd(2 * kPi * 0.05 * t, Vector3d::UnitX());
    return r;
  }

  MotionKind kind_;
  const ActorBody& body_;
  MotionOptions o_;
  DofTable dofs_;
  Rng rng_;
  double sway_phase_ = 0;
  std::vector<Oscillation> phases_;
  std::vector<Track> tracks_;
};

}  // namespace

std::string_view MotionKindName(MotionKind kind) {
  switch (kind) {
    case MotionKind::kTPose: return "tpose";
    case MotionKind::kGym: return "gym";
    case MotionKind::kWalk: return "walk";
    case MotionKind::kReach: return "reach";
    case MotionKind::kHead: return "head";
    case MotionKind::kWand: return "wand";
  }
  return "?";
}

Result<MotionKind> ParseMotionKind(std::string_view name) {
  for (MotionKind k : {MotionKind::kTPose, MotionKind::kGym, MotionKind::kWalk, MotionKind::kReach,
                       MotionKind::kHead, MotionKind::kWand})
    if (MotionKindName(k) == name) return k;
  return InvalidArgument("unknown motion '" + std::string(name) +
                         "' (valid: tpose, gym, walk, reach, head, wand)");
}

Status MotionOptions::Validate() const {
  if (!(seconds > 0 && seconds <= 600))
    return InvalidArgument("motion seconds " + std::to_string(seconds) + " out of range (0..600]");
  if (!(rate_hz > 0 && rate_hz <= 2000))
    return InvalidArgument("motion rate_hz " + std::to_string(rate_hz) + " out of range (0..2000]");
  if (!(loop_radius_m > 0.3 && loop_radius_m < 20))
    return InvalidArgument("loop_radius_m " + std::to_string(loop_radius_m) +
                           " out of range (0.3..20 m)");
  if (!position.allFinite() || !std::isfinite(heading_rad) || !std::isfinite(loop_phase_rad) ||
      !sweep_half_extent_m.allFinite())
    return InvalidArgument("motion position, heading or extent is not finite");
  return Status::Ok();
}

Result<Motion> MakeMotion(MotionKind kind, const ActorBody& body, const MotionOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (kind == MotionKind::kWand && body.humanoid)
    return InvalidArgument("motion 'wand' is for a prop, not for the humanoid '" +
                           body.skeleton.name() + "'");
  if (kind != MotionKind::kWand && !body.humanoid)
    return InvalidArgument("motion '" + std::string(MotionKindName(kind)) +
                           "' needs a humanoid; '" + body.skeleton.name() + "' is a prop");
  if (body.skeleton.bone_count() == 0 || body.skeleton.bone(0).joint != v1::JOINT_TYPE_FREE)
    return InvalidArgument("body '" + body.skeleton.name() + "' has no FREE root bone");
  return MotionBuilder(kind, body, options).Build();
}

}  // namespace mocap::sim
