// Actors of the synthetic studio: parametric human bodies built on the humanoid template, the
// marker sets stuck on them, the capsules that stand for their flesh (what hides a marker from a
// camera), and the soft-tissue wobble of skin markers relative to the bone.
//
// A body is a model::Skeleton following the humanoid template (DESIGN.md): bones[0] is the Hips
// root (FREE), ball joints at the hips, spine, chest, neck, head and shoulders, hinges at knees
// and elbows, universal joints at wrists and ankles, a hinge at the toes, all with limits. At
// rest (all parameters zero) the actor stands in the T-pose at the world origin, facing +X, left
// along +Y, Z up; every bone frame is then parallel to the world (rest_rotation = identity), so
// a rotation-vector component of a ball joint is a rotation about a world axis in the T-pose.
//
//   HumanoidBody body = MakeHumanoid(/*seed=*/7, {});
//   const model::Skeleton& truth = body.skeleton;   // 41 markers, LFHD ... RMT5
//   std::cout << body.height_m << " m, " << truth.marker_count() << " markers\n";
//
// Sign conventions of the joints (left side; the right side mirrors them so that a positive
// angle means the same anatomical motion on both sides):
//   knee  hinge about +Y, positive = flexion;      elbow hinge, positive = flexion
//   hip   ball: x = abduction(+), y = flexion(−), z = internal/external rotation
//   wrist universal: axes[0] flexion/extension, axes[1] radial/ulnar deviation
//   ankle universal: axes[0] about +Y (positive = plantarflexion), axes[1] inversion/eversion
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "services/base/status.h"
#include "services/model/skeleton.h"

namespace mocap::sim {

// Which markers an actor wears.
enum class MarkerSet {
  // The 41-marker Vicon full-body set of the CMU recordings: LFHD RFHD LBHD RBHD C7 T10 CLAV
  // STRN RBAC LSHO LUPA LELB LFRM LWRA LWRB LFIN RSHO RUPA RELB RFRM RWRA RWRB RFIN LFWT RFWT
  // LBWT RBWT LTHI LKNE LSHN LANK LHEE LTOE LMT5 RTHI RKNE RSHN RANK RHEE RTOE RMT5.
  kFullBody41,
  // Head, torso, pelvis and arms of the 41 set (27 markers); the body has no legs.
  kUpperBody,
  // The 41 set on a body without its left arm (35 markers), right arm (35), left leg (34) or
  // right leg (34): the limb's bones and markers are absent.
  kNoLeftArm,
  kNoRightArm,
  kNoLeftLeg,
  kNoRightLeg,
  // 1–4 markers (BodyOptions::random_markers_min/max) at random places on the skin of every one
  // of the 21 template bones, named m00, m01, ...
  kRandom,
};

// "full41", "upper", "no-left-arm", "no-right-arm", "no-left-leg", "no-right-leg", "random".
std::string_view MarkerSetName(MarkerSet set);
// The inverse of MarkerSetName; the error lists the valid names.
Result<MarkerSet> ParseMarkerSet(std::string_view name);
std::vector<std::string> MarkerSetNames();

// Which template joints move.
enum class Articulation {
  // A joint can only be seen between two bones that both carry markers, so bones with no marker
  // of their own (Spine, Neck, the clavicles and the toes for the 41 set) are merged into their
  // parent: the truth skeleton is the tree a calibrator can recover. So is a clavicle that
  // carries only the acromion marker (LSHO/RSHO then ride on the Chest). A merged ball joint's
  // range is added to its ball child's (Spine's to Chest's, Neck's to Head's), so the body can
  // still bend as far. With kRandom every bone has markers and nothing is merged.
  kObservable,
  // All 21 template bones with their joints, marked or not.
  kFull,
};

struct BodyOptions {
  // The actor's name: the skeleton's name (`pose.<name>`, `<name>/<bone>` in CSV files).
  std::string name = "truth";
  // Standing height in metres, in [1.5, 1.95]; 0 draws it from the seed (uniformly in that range).
  double height_m = 0;
  // Relative standard deviation of each segment's length around the template's proportions
  // (symmetric left/right, plus a tenth of it as left/right asymmetry); in [0, 0.15].
  double proportion_spread = 0.04;
  MarkerSet marker_set = MarkerSet::kFullBody41;
  Articulation articulation = Articulation::kObservable;
  // Markers per bone of the kRandom set, drawn uniformly in [min, max] (1 ≤ min ≤ max ≤ 8).
  int random_markers_min = 1;
  int random_markers_max = 4;
  // Diameter of a marker ball, metres; its centre sits half of it (plus a 2 mm base) above the
  // skin, which is the capsule surface.
  double marker_diameter_m = 0.014;
  // RMS soft-tissue motion of a skin marker relative to its bone, metres per axis; 0 for
  // markers glued to bone. Smooth (0.3–2.5 Hz), seeded per marker.
  double wobble_m = 0.002;

  // The first out-of-range field, named, with its valid range.
  Status Validate() const;
};

// A capsule of flesh fixed to a bone: the points within radius_m of the segment a–b (bone
// frame). Cameras cannot see through it.
struct Capsule {
  int bone = -1;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

// Soft-tissue motion of one marker: a sum of sinusoids per axis in its bone frame.
struct SoftTissue {
  static constexpr int kTerms = 3;
  Eigen::Matrix<double, 3, kTerms> amplitude_m = Eigen::Matrix<double, 3, kTerms>::Zero();
  Eigen::Matrix<double, 3, kTerms> frequency_hz = Eigen::Matrix<double, 3, kTerms>::Zero();
  Eigen::Matrix<double, 3, kTerms> phase_rad = Eigen::Matrix<double, 3, kTerms>::Zero();
  // Displacement from the model marker at time t, bone frame, metres. C∞ in t.
  Eigen::Vector3d At(double t) const;
};

// Anything the studio films: a human body or a prop (the wand). `HumanoidBody` is its name when
// it is a person.
struct ActorBody {
  // The truth: bones, joints with limits, model markers at their mean positions (bone frame).
  model::Skeleton skeleton;
  double height_m = 0;
  MarkerSet marker_set = MarkerSet::kFullBody41;
  // Flesh, for occlusion; several per bone possible.
  std::vector<Capsule> capsules;
  // One per skeleton marker.
  std::vector<SoftTissue> soft_tissue;
  // True for a person (motions apply); false for a prop.
  bool humanoid = true;
  // Height of the root (Hips) above the floor when standing in the rest pose, metres.
  double standing_root_height_m = 0;
};
using HumanoidBody = ActorBody;

// A person of the seed's height and proportions wearing `options.marker_set`. Out-of-range
// options are clamped into range (call BodyOptions::Validate first for an error instead).
// Deterministic: the same seed and options give the same body, bit for bit.
HumanoidBody MakeHumanoid(uint64_t seed, const BodyOptions& options = {});

// The calibration wand: a 0.5 m rod with three markers on one line at 0, 0.20 and 0.50 m from
// its first end (`wand_a`, `wand_b`, `wand_c`; unequal gaps so its ends are told apart, 3:2
// ratio as common commercial wands). One bone `Wand` (FREE root) whose frame has its origin at
// `wand_a` and the rod along +X; a thin capsule for the rod, a hand-sized one at the handle.
inline constexpr double kWandMarkerPositionsM[3] = {0.0, 0.20, 0.50};
ActorBody MakeWand(const std::string& name = "truth", double marker_diameter_m = 0.014);

// World positions of every marker (skin wobble included at time t) for a pose. `world_from_bone`
// from model::ForwardKinematics; `out` resized to the marker count.
void WobbledMarkerPositions(const ActorBody& body, std::span<const Eigen::Isometry3d> world_from_bone,
                            double t, std::vector<Eigen::Vector3d>* out);

}  // namespace mocap::sim
