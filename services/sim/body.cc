#include "services/sim/body.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "services/model/humanoid_template.h"
#include "services/sim/random.h"

namespace mocap::sim {
namespace {

using Eigen::Vector3d;

constexpr double kPi = M_PI;

// One bone of the body while it is being built: everything in the bone frame, which is parallel
// to the world at rest.
struct PlanBone {
  std::string name;
  int parent = -1;
  model::JointType joint = v1::JOINT_TYPE_BALL;
  Vector3d offset = Vector3d::Zero();
  std::vector<Vector3d> axes;
  std::vector<model::JointLimit> limits;
  // Far end of a leaf bone (head top, finger tips, toe tips), bone frame.
  Vector3d tip = Vector3d::Zero();
  std::vector<Capsule> capsules;  // bone index unused until the end
  bool removed = false;
};

struct PlanMarker {
  std::string name;
  int bone = -1;
  Vector3d offset = Vector3d::Zero();
};

// Segment scale factors drawn per body.
struct Proportions {
  double trunk = 1, neck = 1, head = 1, shoulder = 1, upper_arm = 1, forearm = 1, hand = 1;
  double pelvis = 1, thigh = 1, shank = 1, foot = 1, girth = 1;
  double left = 1, right = 1;  // asymmetry of the limbs
};

double Clamp3(double x) { return std::clamp(x, -3.0, 3.0); }

Proportions DrawProportions(Rng& rng, double spread) {
  Proportions p;
  for (double* v : {&p.trunk, &p.neck, &p.head, &p.shoulder, &p.upper_arm, &p.forearm, &p.hand,
                    &p.pelvis, &p.thigh, &p.shank, &p.foot, &p.girth})
    *v = 1 + spread * Clamp3(rng.Normal());
  p.left = 1 + 0.1 * spread * Clamp3(rng.Normal());
  p.right = 1 + 0.1 * spread * Clamp3(rng.Normal());
  return p;
}

model::JointLimit L(double lo, double hi) { return {lo, hi}; }

// Mirrors a left-side point or offset to the right (y -> -y).
Vector3d Mirror(const Vector3d& v) { return {v.x(), -v.y(), v.z()}; }

// The template body of height 1 (units of body height), then scaled. Returns bones in template
// order (kHumanoidTemplate).
std::vector<PlanBone> TemplateBody(const Proportions& p) {
  std::vector<PlanBone> bones(model::kHumanoidTemplate.size());
  auto idx = [](std::string_view n) { return model::HumanoidTemplateIndex(n); };
  for (size_t i = 0; i < bones.size(); ++i) {
    bones[i].name = std::string(model::kHumanoidTemplate[i].name);
    const auto parent = model::kHumanoidTemplate[i].parent;
    bones[i].parent = parent.empty() ? -1 : idx(parent);
  }
  const double g = p.girth;
  auto capsule = [](const Vector3d& a, const Vector3d& b, double r) {
    Capsule c;
    c.a = a;
    c.b = b;
    c.radius_m = r;
    return c;
  };
  auto set = [&](std::string_view name, model::JointType joint, Vector3d offset,
                 std::vector<Vector3d> axes, std::vector<model::JointLimit> limits) {
    PlanBone& b = bones[idx(name)];
    b.joint = joint;
    b.offset = offset;
    b.axes = std::move(axes);
    b.limits = std::move(limits);
    return &b;
  };
  using v1::JOINT_TYPE_BALL;
  using v1::JOINT_TYPE_FREE;
  using v1::JOINT_TYPE_HINGE;
  using v1::JOINT_TYPE_UNIVERSAL;

  PlanBone* b = set("Hips", JOINT_TYPE_FREE, Vector3d::Zero(), {}, {});
  b->capsules = {capsule({-0.01, -0.045 * p.pelvis, -0.015}, {-0.01, 0.045 * p.pelvis, -0.015},
                         0.058 * g)};
  // Trunk: ball limits are componentwise rotation-vector limits: x lateral bend, y flexion (+),
  // z axial rotation.
  b = set("Spine", JOINT_TYPE_BALL, {0, 0, 0.06 * p.trunk}, {},
          {L(-0.25, 0.25), L(-0.2, 0.45), L(-0.3, 0.3)});
  b->capsules = {capsule({0, -0.035, 0.03 * p.trunk}, {0, 0.035, 0.03 * p.trunk}, 0.056 * g)};
  b = set("Chest", JOINT_TYPE_BALL, {0, 0, 0.12 * p.trunk}, {},
          {L(-0.2, 0.2), L(-0.15, 0.3), L(-0.3, 0.3)});
  b->capsules = {capsule({-0.005, -0.035 * p.shoulder, 0.065 * p.trunk},
                         {-0.005, 0.035 * p.shoulder, 0.065 * p.trunk}, 0.062 * g)};
  b = set("Neck", JOINT_TYPE_BALL, {0, 0, 0.13 * p.trunk}, {},
          {L(-0.3, 0.3), L(-0.35, 0.35), L(-0.5, 0.5)});
  b->capsules = {capsule({0, 0, 0}, {0.005, 0, 0.05 * p.neck}, 0.028 * g)};
  b = set("Head", JOINT_TYPE_BALL, {0.005, 0, 0.06 * p.neck}, {},
          {L(-0.35, 0.35), L(-0.45, 0.4), L(-0.6, 0.6)});
  b->capsules = {capsule({0.012, 0, 0.012 * p.head}, {0.008, 0, 0.03 * p.head}, 0.048 * p.head)};
  b->tip = {0.01, 0, 0.078 * p.head};

  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const std::string s = left ? "Left" : "Right";
    const double k = left ? p.left : p.right;
    auto m = [&](const Vector3d& v) { return left ? v : Mirror(v); };
    // Mirrored axes keep a positive angle the same anatomical motion on both sides: a rotation
    // about a mirrored by y -> -y is the rotation about -M a (handedness flips).
    auto axis = [&](const Vector3d& a) { return left ? a : Vector3d(-Mirror(a)); };
    // Ball limits mirror by negating the x and z components of the rotation vector.
    auto ball = [&](model::JointLimit x, model::JointLimit y, model::JointLimit z) {
      if (left) return std::vector<model::JointLimit>{x, y, z};
      return std::vector<model::JointLimit>{L(-x.max_rad, -x.min_rad), y,
                                            L(-z.max_rad, -z.min_rad)};
    };
    b = set(s + "Shoulder", JOINT_TYPE_BALL, m({0, 0.015 * p.shoulder, 0.085 * p.trunk}), {},
            ball(L(-0.15, 0.3), L(-0.2, 0.2), L(-0.25, 0.25)));
    const Vector3d gh = m({-0.01, 0.085 * p.shoulder, 0});
    b->capsules = {capsule({0, 0, 0}, gh, 0.024 * g)};
    // Upper arm in the T-pose along ±Y: x = elevation (+ up, − down to the side), y = axial
    // rotation, z = horizontal flexion (− forward).
    b = set(s + "UpperArm", JOINT_TYPE_BALL, gh, {},
            ball(L(-1.5, 1.35), L(-1.1, 1.1), L(-1.55, 0.6)));
    const Vector3d elbow = m({0, 0.186 * p.upper_arm * k, 0});
    b->capsules = {capsule({0, 0, 0}, elbow, 0.027 * g)};
    b = set(s + "LowerArm", JOINT_TYPE_HINGE, elbow, {axis({0, 0, -1})}, {L(0, 2.45)});
    const Vector3d wrist = m({0, 0.146 * p.forearm * k, 0});
    b->capsules = {capsule({0, 0, 0}, wrist, 0.021 * g)};
    b = set(s + "Hand", JOINT_TYPE_UNIVERSAL, wrist, {axis({-1, 0, 0}), axis({0, 0, 1})},
            {L(-1.0, 1.2), L(-0.35, 0.5)});
    b->capsules = {capsule(m({0, 0.01, 0}), m({0, 0.075 * p.hand * k, 0}), 0.016 * g)};
    b->tip = m({0, 0.108 * p.hand * k, 0});

    b = set(s + "UpperLeg", JOINT_TYPE_BALL, m({0, 0.05 * p.pelvis, -0.03}), {},
            ball(L(-0.35, 0.75), L(-1.9, 0.35), L(-0.6, 0.6)));
    const Vector3d knee = {0, 0, -0.245 * p.thigh * k};
    b->capsules = {capsule({0, 0, -0.02}, knee, 0.035 * g)};
    b = set(s + "LowerLeg", JOINT_TYPE_HINGE, knee, {axis({0, 1, 0})}, {L(0, 2.25)});
    const Vector3d ankle = {0, 0, -0.246 * p.shank * k};
    b->capsules = {capsule({0, 0, 0}, ankle, 0.028 * g)};
    b = set(s + "Foot", JOINT_TYPE_UNIVERSAL, ankle, {axis({0, 1, 0}), axis({-1, 0, 0})},
            {L(-0.35, 0.75), L(-0.3, 0.45)});
    const Vector3d toes = {0.085 * p.foot, 0, -0.027};
    b->capsules = {capsule({-0.022 * p.foot, 0, -0.019}, {0.072 * p.foot, 0, -0.023}, 0.017)};
    b = set(s + "Toes", JOINT_TYPE_HINGE, toes, {axis({0, 1, 0})}, {L(-0.7, 0.3)});
    b->capsules = {capsule({0, 0, 0}, {0.03 * p.foot, 0, 0.0}, 0.011)};
    b->tip = {0.04 * p.foot, 0, 0};
  }
  return bones;
}

// Height of the body of unit template height: floor (lowest capsule point) to head top.
void BodyExtent(const std::vector<PlanBone>& bones, double* floor_z, double* top_z) {
  std::vector<Vector3d> origin(bones.size());
  *floor_z = 0;
  *top_z = 0;
  for (size_t i = 0; i < bones.size(); ++i) {
    origin[i] = bones[i].parent < 0 ? Vector3d(Vector3d::Zero()) : Vector3d(origin[bones[i].parent] + bones[i].offset);
    for (const Capsule& c : bones[i].capsules)
      *floor_z = std::min(*floor_z, std::min(origin[i].z() + c.a.z(), origin[i].z() + c.b.z()) -
                                        c.radius_m);
    *top_z = std::max(*top_z, origin[i].z() + bones[i].tip.z());
  }
}

void ScaleBody(std::vector<PlanBone>* bones, double s) {
  for (PlanBone& b : *bones) {
    b.offset *= s;
    b.tip *= s;
    for (Capsule& c : b.capsules) {
      c.a *= s;
      c.b *= s;
      c.radius_m *= s;
    }
  }
}

// A marker placed on the skin: `anchor` (bone frame) snapped to the nearest point of the bone's
// first capsule axis, then pushed out along `direction` to the skin plus the marker's stand-off.
Vector3d OnSkin(const PlanBone& bone, const Vector3d& anchor, const Vector3d& direction,
                double standoff) {
  const Capsule& c = bone.capsules.front();
  const Vector3d ab = c.b - c.a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((anchor - c.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0;
  const Vector3d axis_point = c.a + t * ab;
  Vector3d p = axis_point + direction.normalized() * (c.radius_m + standoff);
  // Pushed out obliquely near a capsule's end, the point may sit deeper; settle it on the
  // surface of the whole capsule.
  for (int i = 0; i < 3; ++i) {
    const double u = ab.squaredNorm() > 0 ? std::clamp((p - c.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0;
    const Vector3d q = c.a + u * ab;
    p = q + (p - q).normalized() * (c.radius_m + standoff);
  }
  return p;
}

// The 41-marker set, left side given once and mirrored. `along` is a fraction of the vector to
// the bone's child joint (or tip); `at` is an extra anchor in units of body height.
struct MarkerSpec {
  const char* left;
  const char* right;  // nullptr for a marker on the midline
  const char* bone;   // without Left/Right for limbs
  double along;
  double along_right;  // Vicon sets place thigh, shank and upper-arm markers at different
                       // heights left and right so that an auto-labeller can tell the sides.
  Vector3d at;
  Vector3d direction;
};

const std::vector<MarkerSpec>& FullBodySpecs() {
  static const std::vector<MarkerSpec> specs = {
      {"LFHD", "RFHD", "Head", 0, 0, {0.06, 0.03, 0.03}, {0.8, 0.5, 0.35}},
      {"LBHD", "RBHD", "Head", 0, 0, {-0.05, 0.03, 0.03}, {-0.8, 0.5, 0.35}},
      {"C7", nullptr, "Chest", 1.0, 1.0, {0, 0, 0}, {-1, 0, 0.75}},
      {"CLAV", nullptr, "Chest", 1.0, 1.0, {0, 0, 0}, {1, 0, 0.55}},
      {"T10", nullptr, "Chest", 0.0, 0.0, {0, 0, 0}, {-1, 0, -0.8}},
      {"STRN", nullptr, "Chest", 0.0, 0.0, {0, 0, 0}, {1, 0, -0.6}},
      {"RBAC", nullptr, "Chest", 0.0, 0.0, {0, -0.035, 0.07}, {-1, -0.45, 0.1}},
      {"LSHO", "RSHO", "Shoulder", 1.0, 1.0, {0, 0, 0}, {-0.15, 0.25, 1}},
      {"LUPA", "RUPA", "UpperArm", 0.45, 0.62, {0, 0, 0}, {-0.7, 0, 0.7}},
      {"LELB", "RELB", "UpperArm", 1.0, 1.0, {0, 0, 0}, {-0.2, 0, 1}},
      {"LFRM", "RFRM", "LowerArm", 0.42, 0.55, {0, 0, 0}, {-0.9, 0, 0.45}},
      {"LWRA", "RWRA", "LowerArm", 1.0, 1.0, {0, 0, 0}, {1, 0, 0.15}},
      {"LWRB", "RWRB", "LowerArm", 1.0, 1.0, {0, 0, 0}, {-1, 0, 0.15}},
      {"LFIN", "RFIN", "Hand", 0.6, 0.6, {0, 0, 0}, {0.1, 0, 1}},
      {"LFWT", "RFWT", "Hips", 0, 0, {0, 0.05, -0.01}, {1, 0.25, 0.35}},
      {"LBWT", "RBWT", "Hips", 0, 0, {0, 0.028, -0.01}, {-1, 0.15, 0.45}},
      {"LTHI", "RTHI", "UpperLeg", 0.55, 0.4, {0, 0, 0}, {0.35, 1, 0}},
      {"LKNE", "RKNE", "UpperLeg", 1.0, 1.0, {0, 0, 0}, {0, 1, 0}},
      {"LSHN", "RSHN", "LowerLeg", 0.4, 0.55, {0, 0, 0}, {0.6, 1, 0}},
      {"LANK", "RANK", "LowerLeg", 1.0, 1.0, {0, 0, 0}, {0, 1, 0}},
      {"LHEE", "RHEE", "Foot", 0, 0, {-0.04, 0, -0.02}, {-1, 0, 0.15}},
      {"LTOE", "RTOE", "Foot", 0, 0, {0.062, 0, -0.022}, {0.15, 0, 1}},
      {"LMT5", "RMT5", "Foot", 0, 0, {0.05, 0.0, -0.022}, {0.1, 1, 0.35}},
  };
  return specs;
}

// The vector from a bone's joint to its (first) child joint, or its tip for a leaf.
Vector3d BoneVector(const std::vector<PlanBone>& bones, int i) {
  for (size_t j = i + 1; j < bones.size(); ++j)
    if (bones[j].parent == i) return bones[j].offset;
  return bones[i].tip;
}

std::vector<PlanMarker> FullBodyMarkers(const std::vector<PlanBone>& bones, double height,
                                        double standoff) {
  // The marker order of the CMU files' common Vicon set, head to toe.
  static const std::vector<std::string> order = {
      "LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAC", "LSHO", "LUPA",
      "LELB", "LFRM", "LWRA", "LWRB", "LFIN", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB",
      "RFIN", "LFWT", "RFWT", "LBWT", "RBWT", "LTHI", "LKNE", "LSHN", "LANK", "LHEE", "LTOE",
      "LMT5", "RTHI", "RKNE", "RSHN", "RANK", "RHEE", "RTOE", "RMT5"};
  std::vector<PlanMarker> made;
  for (const MarkerSpec& spec : FullBodySpecs()) {
    const bool limb = model::HumanoidTemplateIndex(spec.bone) < 0;
    for (int side = 0; side < (spec.right ? 2 : 1); ++side) {
      const bool left = side == 0;
      std::string bone_name = spec.bone;
      if (limb) bone_name = (left ? "Left" : "Right") + bone_name;
      const int bi = model::HumanoidTemplateIndex(bone_name);
      const PlanBone& bone = bones[bi];
      Vector3d at = spec.at * height;
      Vector3d dir = spec.direction;
      if (!left) {
        at = Mirror(at);
        dir = Mirror(dir);
      }
      const double along = left ? spec.along : spec.along_right;
      const Vector3d anchor = along * BoneVector(bones, bi) + at;
      made.push_back({left ? spec.left : spec.right, bi, OnSkin(bone, anchor, dir, standoff)});
    }
  }
  std::vector<PlanMarker> sorted;
  for (const std::string& name : order)
    for (const PlanMarker& m : made)
      if (m.name == name) sorted.push_back(m);
  return sorted;
}

// How far a point (bone frame of `bone`, rest pose) is outside the flesh of every other capsule
// of the body; negative when it is buried in one (the clavicle under the chest, the spine under
// the pelvis).
double Clearance(const std::vector<PlanBone>& bones, int bone, const Vector3d& p) {
  std::vector<Vector3d> origin(bones.size(), Vector3d::Zero());
  for (size_t i = 0; i < bones.size(); ++i)
    if (bones[i].parent >= 0) origin[i] = origin[bones[i].parent] + bones[i].offset;
  const Vector3d world = origin[bone] + p;
  double clearance = 1e9;
  for (size_t i = 0; i < bones.size(); ++i)
    for (const Capsule& c : bones[i].capsules) {
      const Vector3d a = origin[i] + c.a, ab = c.b - c.a;
      const double t = ab.squaredNorm() > 0 ? std::clamp((world - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0;
      const double d = (world - (a + t * ab)).norm() - c.radius_m;
      if (static_cast<int>(i) == bone && d > -1e-9) continue;  // its own skin
      clearance = std::min(clearance, d);
    }
  return clearance;
}

std::vector<PlanMarker> RandomMarkers(const std::vector<PlanBone>& bones, Rng& rng, int lo,
                                      int hi, double standoff) {
  std::vector<PlanMarker> made;
  for (size_t bi = 0; bi < bones.size(); ++bi) {
    const PlanBone& bone = bones[bi];
    const int n = rng.Int(lo, hi);
    std::vector<Vector3d> placed;
    for (int k = 0; k < n; ++k) {
      Vector3d best = Vector3d::Zero();
      double best_score = -1e9;
      // On skin that is not buried under another bone's flesh, and apart from the bone's other
      // markers (real ones are at least a few cm apart).
      for (int attempt = 0; attempt < 60; ++attempt) {
        const Capsule& c = bone.capsules[rng.Int(0, static_cast<int>(bone.capsules.size()) - 1)];
        const Vector3d axis_point = c.a + rng.Uniform(0.1, 0.9) * (c.b - c.a);
        Vector3d dir(rng.Normal(), rng.Normal(), rng.Normal());
        if (dir.norm() < 1e-6) dir = Vector3d::UnitX();
        const Vector3d p = axis_point + dir.normalized() * (c.radius_m + standoff);
        double gap = 1e9;
        for (const Vector3d& q : placed) gap = std::min(gap, (p - q).norm());
        const double clearance = Clearance(bones, static_cast<int>(bi), p);
        const double score = std::min(gap, 0.04) + std::min(clearance, 0.005) * 10;
        if (score > best_score) {
          best_score = score;
          best = p;
        }
        if (gap > 0.04 && clearance >= 0.005) break;
      }
      placed.push_back(best);
      char name[16];
      std::snprintf(name, sizeof name, "m%02d", static_cast<int>(made.size()));
      made.push_back({name, static_cast<int>(bi), best});
    }
  }
  return made;
}

bool IsLimbOf(const std::string& bone, const std::string& side, const std::string& limb) {
  if (!bone.starts_with(side)) return false;
  const std::string rest = bone.substr(side.size());
  if (limb == "Arm") return rest == "UpperArm" || rest == "LowerArm" || rest == "Hand";
  return rest == "UpperLeg" || rest == "LowerLeg" || rest == "Foot" || rest == "Toes";
}

// Bones absent from a body wearing `set`.
bool Absent(const std::string& bone, MarkerSet set) {
  switch (set) {
    case MarkerSet::kUpperBody: return IsLimbOf(bone, "Left", "Leg") || IsLimbOf(bone, "Right", "Leg");
    case MarkerSet::kNoLeftArm: return IsLimbOf(bone, "Left", "Arm");
    case MarkerSet::kNoRightArm: return IsLimbOf(bone, "Right", "Arm");
    case MarkerSet::kNoLeftLeg: return IsLimbOf(bone, "Left", "Leg");
    case MarkerSet::kNoRightLeg: return IsLimbOf(bone, "Right", "Leg");
    default: return false;
  }
}

// Folds bone `i` (at rest, FIXED) into its parent: its flesh, markers and children move to the
// parent, and a ball child takes over its range of motion (the chain of two balls becomes one).
void MergeIntoParent(std::vector<PlanBone>* bones, std::vector<PlanMarker>* markers, int i) {
  PlanBone& b = (*bones)[i];
  PlanBone& parent = (*bones)[b.parent];
  for (Capsule c : b.capsules) {
    c.a += b.offset;
    c.b += b.offset;
    parent.capsules.push_back(c);
  }
  for (PlanMarker& m : *markers)
    if (m.bone == i) {
      m.bone = b.parent;
      m.offset += b.offset;
    }
  bool has_child = false;
  for (PlanBone& child : *bones) {
    if (child.removed || child.parent != i) continue;
    has_child = true;
    child.parent = b.parent;
    child.offset += b.offset;
    if (child.joint == v1::JOINT_TYPE_BALL && b.joint == v1::JOINT_TYPE_BALL &&
        child.limits.size() == 3 && b.limits.size() == 3)
      for (int k = 0; k < 3; ++k) {
        child.limits[k].min_rad += b.limits[k].min_rad;
        child.limits[k].max_rad += b.limits[k].max_rad;
      }
  }
  if (!has_child) {
    // A merged leaf (the toes) extends its parent's tip.
    parent.tip = b.offset + b.tip;
  }
  b.removed = true;
}

SoftTissue DrawSoftTissue(Rng& rng, double rms) {
  SoftTissue s;
  for (int axis = 0; axis < 3; ++axis) {
    double sum = 0;
    Eigen::Matrix<double, 1, SoftTissue::kTerms> w;
    for (int k = 0; k < SoftTissue::kTerms; ++k) {
      w(k) = rng.Uniform(0.3, 1.0);
      sum += w(k) * w(k) / 2;
      s.frequency_hz(axis, k) = rng.Uniform(0.3, 2.5);
      s.phase_rad(axis, k) = rng.Uniform(0, 2 * kPi);
    }
    // The RMS of a sum of sinusoids is sqrt(sum(a^2) / 2).
    s.amplitude_m.row(axis) = w * (rms / std::sqrt(sum));
  }
  return s;
}

v1::SkeletonModel ToModel(const std::vector<PlanBone>& bones, const std::vector<PlanMarker>& markers,
                          const std::string& name, const std::string& description,
                          std::vector<int>* new_index) {
  v1::SkeletonModel model;
  model.set_name(name);
  model.set_description(description);
  new_index->assign(bones.size(), -1);
  int n = 0;
  for (size_t i = 0; i < bones.size(); ++i) {
    const PlanBone& b = bones[i];
    if (b.removed) continue;
    (*new_index)[i] = n++;
    v1::Bone* out = model.add_bones();
    out->set_name(b.name);
    if (b.parent >= 0) out->set_parent(bones[b.parent].name);
    out->set_joint(b.joint);
    model::ToProto(b.offset, out->mutable_rest_offset());
    model::ToProto(Eigen::Quaterniond::Identity(), out->mutable_rest_rotation());
    for (const Vector3d& a : b.axes) model::ToProto(a, out->add_axes());
    for (const model::JointLimit& l : b.limits) {
      v1::JointLimit* limit = out->add_limits();
      limit->set_min_rad(l.min_rad);
      limit->set_max_rad(l.max_rad);
    }
    // Length: to the first remaining child joint, else to the tip.
    Vector3d to = b.tip;
    for (size_t j = i + 1; j < bones.size(); ++j)
      if (!bones[j].removed && bones[j].parent == static_cast<int>(i)) {
        to = bones[j].offset;
        break;
      }
    out->set_length_m(to.norm());
  }
  for (const PlanMarker& m : markers) {
    if (bones[m.bone].removed) continue;
    v1::ModelMarker* out = model.add_markers();
    out->set_name(m.name);
    out->set_bone(bones[m.bone].name);
    model::ToProto(m.offset, out->mutable_offset());
  }
  return model;
}

}  // namespace

std::string_view MarkerSetName(MarkerSet set) {
  switch (set) {
    case MarkerSet::kFullBody41: return "full41";
    case MarkerSet::kUpperBody: return "upper";
    case MarkerSet::kNoLeftArm: return "no-left-arm";
    case MarkerSet::kNoRightArm: return "no-right-arm";
    case MarkerSet::kNoLeftLeg: return "no-left-leg";
    case MarkerSet::kNoRightLeg: return "no-right-leg";
    case MarkerSet::kRandom: return "random";
  }
  return "?";
}

std::vector<std::string> MarkerSetNames() {
  std::vector<std::string> names;
  for (MarkerSet s : {MarkerSet::kFullBody41, MarkerSet::kUpperBody, MarkerSet::kNoLeftArm,
                      MarkerSet::kNoRightArm, MarkerSet::kNoLeftLeg, MarkerSet::kNoRightLeg,
                      MarkerSet::kRandom})
    names.emplace_back(MarkerSetName(s));
  return names;
}

Result<MarkerSet> ParseMarkerSet(std::string_view name) {
  for (MarkerSet s : {MarkerSet::kFullBody41, MarkerSet::kUpperBody, MarkerSet::kNoLeftArm,
                      MarkerSet::kNoRightArm, MarkerSet::kNoLeftLeg, MarkerSet::kNoRightLeg,
                      MarkerSet::kRandom})
    if (MarkerSetName(s) == name) return s;
  std::string valid;
  for (const std::string& n : MarkerSetNames()) valid += (valid.empty() ? "" : ", ") + n;
  return InvalidArgument("unknown marker set '" + std::string(name) + "' (valid: " + valid + ")");
}

Status BodyOptions::Validate() const {
  if (height_m != 0 && !(height_m >= 1.5 && height_m <= 1.95))
    return InvalidArgument("body height_m " + std::to_string(height_m) +
                           " out of range (0 = from the seed, or 1.5..1.95 m)");
  if (!(proportion_spread >= 0 && proportion_spread <= 0.15))
    return InvalidArgument("body proportion_spread " + std::to_string(proportion_spread) +
                           " out of range (0..0.15)");
  if (random_markers_min < 1 || random_markers_max > 8 || random_markers_min > random_markers_max)
    return InvalidArgument("random markers per bone [" + std::to_string(random_markers_min) + ", " +
                           std::to_string(random_markers_max) + "] invalid (1 <= min <= max <= 8)");
  if (!(marker_diameter_m >= 0.003 && marker_diameter_m <= 0.04))
    return InvalidArgument("marker_diameter_m " + std::to_string(marker_diameter_m) +
                           " out of range (0.003..0.04 m)");
  if (!(wobble_m >= 0 && wobble_m <= 0.02))
    return InvalidArgument("wobble_m " + std::to_string(wobble_m) + " out of range (0..0.02 m)");
  if (name.empty()) return InvalidArgument("body name is empty");
  return Status::Ok();
}

Eigen::Vector3d SoftTissue::At(double t) const {
  Vector3d d = Vector3d::Zero();
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 0; k < kTerms; ++k)
      d[axis] += amplitude_m(axis, k) *
                 std::sin(2 * kPi * frequency_hz(axis, k) * t + phase_rad(axis, k));
  return d;
}

HumanoidBody MakeHumanoid(uint64_t seed, const BodyOptions& options_in) {
  BodyOptions o = options_in;
  o.proportion_spread = std::clamp(o.proportion_spread, 0.0, 0.15);
  o.random_markers_min = std::clamp(o.random_markers_min, 1, 8);
  o.random_markers_max = std::clamp(o.random_markers_max, o.random_markers_min, 8);
  o.marker_diameter_m = std::clamp(o.marker_diameter_m, 0.003, 0.04);
  o.wobble_m = std::clamp(o.wobble_m, 0.0, 0.02);
  if (o.name.empty()) o.name = "truth";

  Rng rng(MixSeed(seed, kSeedBody));
  double height = rng.Uniform(1.5, 1.95);
  if (o.height_m != 0) height = std::clamp(o.height_m, 1.5, 1.95);
  const Proportions proportions = DrawProportions(rng, o.proportion_spread);

  std::vector<PlanBone> bones = TemplateBody(proportions);
  double floor_z, top_z;
  BodyExtent(bones, &floor_z, &top_z);
  ScaleBody(&bones, height / (top_z - floor_z));
  const double root_height = -floor_z * height / (top_z - floor_z);

  const double standoff = o.marker_diameter_m / 2 + 0.002;
  Rng marker_rng(MixSeed(seed, kSeedMarkers));
  std::vector<PlanMarker> markers =
      o.marker_set == MarkerSet::kRandom
          ? RandomMarkers(bones, marker_rng, o.random_markers_min, o.random_markers_max, standoff)
          : FullBodyMarkers(bones, height, standoff);

  for (PlanBone& b : bones)
    if (Absent(b.name, o.marker_set)) b.removed = true;
  if (o.articulation == Articulation::kObservable) {
    // Children before parents, so that a chain of unmarked bones folds all the way up.
    for (int i = static_cast<int>(bones.size()) - 1; i > 0; --i) {
      if (bones[i].removed) continue;
      bool marked = false;
      for (const PlanMarker& m : markers) marked |= m.bone == i;
      const bool clavicle = bones[i].name.ends_with("Shoulder");
      // A clavicle carrying only the acromion marker cannot be told from the chest.
      int count = 0;
      for (const PlanMarker& m : markers) count += m.bone == i;
      if (!marked || (clavicle && count < 2 && o.marker_set != MarkerSet::kRandom))
        MergeIntoParent(&bones, &markers, i);
    }
  }

  HumanoidBody body;
  body.height_m = height;
  body.marker_set = o.marker_set;
  body.standing_root_height_m = root_height;
  char description[160];
  std::snprintf(description, sizeof description,
                "mocap-sim body: seed %llu, height %.3f m, marker set %s, %s articulation",
                static_cast<unsigned long long>(seed), height,
                std::string(MarkerSetName(o.marker_set)).c_str(),
                o.articulation == Articulation::kObservable ? "observable" : "full");
  std::vector<int> new_index;
  const v1::SkeletonModel model = ToModel(bones, markers, o.name, description, &new_index);
  Result<model::Skeleton> skeleton = model::Skeleton::FromProto(model);
  // The template is ours: a failure here is a bug in this file, not bad input.
  if (!skeleton.ok()) {
    std::fprintf(stderr, "MakeHumanoid: %s\n", skeleton.status().message().c_str());
    std::abort();
  }
  body.skeleton = std::move(skeleton).value();
  for (size_t i = 0; i < bones.size(); ++i) {
    if (bones[i].removed) continue;
    for (Capsule c : bones[i].capsules) {
      c.bone = new_index[i];
      body.capsules.push_back(c);
    }
  }
  Rng wobble_rng(MixSeed(seed, kSeedWobble));
  for (int i = 0; i < body.skeleton.marker_count(); ++i)
    body.soft_tissue.push_back(DrawSoftTissue(wobble_rng, o.wobble_m));
  return body;
}

ActorBody MakeWand(const std::string& name, double marker_diameter_m) {
  v1::SkeletonModel model;
  model.set_name(name);
  model.set_description("mocap-sim calibration wand: markers at 0, 0.20, 0.50 m on one line");
  v1::Bone* bone = model.add_bones();
  bone->set_name("Wand");
  bone->set_joint(v1::JOINT_TYPE_FREE);
  model::ToProto(Eigen::Quaterniond::Identity(), bone->mutable_rest_rotation());
  bone->set_length_m(kWandMarkerPositionsM[2]);
  const char* names[3] = {"wand_a", "wand_b", "wand_c"};
  for (int i = 0; i < 3; ++i) {
    v1::ModelMarker* m = model.add_markers();
    m->set_name(names[i]);
    m->set_bone("Wand");
    model::ToProto(Vector3d(kWandMarkerPositionsM[i], 0, 0), m->mutable_offset());
  }
  ActorBody body;
  body.skeleton = model::Skeleton::FromProto(model).value();
  body.humanoid = false;
  body.height_m = 0;
  body.marker_set = MarkerSet::kFullBody41;
  // The rod (thinner than the markers) and the hand holding it beyond the short end.
  const double r = marker_diameter_m / 2;
  body.capsules.push_back({0, Vector3d(r * 1.5, 0, 0), Vector3d(0.5 - r * 1.5, 0, 0), 0.004});
  body.capsules.push_back({0, Vector3d(-0.16, 0, 0), Vector3d(-0.05, 0, 0), 0.03});
  body.soft_tissue.assign(3, SoftTissue{});
  return body;
}

void WobbledMarkerPositions(const ActorBody& body, std::span<const Eigen::Isometry3d> world_from_bone,
                            double t, std::vector<Eigen::Vector3d>* out) {
  const model::Skeleton& s = body.skeleton;
  out->resize(s.marker_count());
  for (int i = 0; i < s.marker_count(); ++i) {
    const model::MarkerDef& m = s.marker(i);
    Vector3d offset = m.offset;
    if (i < static_cast<int>(body.soft_tissue.size())) offset += body.soft_tissue[i].At(t);
    (*out)[i] = world_from_bone[m.bone] * offset;
  }
}

}  // namespace mocap::sim
