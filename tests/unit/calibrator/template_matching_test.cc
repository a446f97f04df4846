// Naming against the humanoid template (template_matching.h) on exact geometry: a standing actor
// built bone by bone, with the trunk in pieces or as one rigid bone, in a world whose up axis and
// facing are not the template's.
#include <gtest/gtest.h>

#include <array>
#include <map>

#include "calibrator/template_matching.h"

namespace mocap::calibrator {
namespace {

// A standing 1.7 m actor: z up, facing +y, so the left side is -x. Bones are added with their
// parent, the joint's centre and one or two marker positions.
class Actor {
 public:
  int Add(const std::string& name, int parent, const Eigen::Vector3d& joint,
          std::vector<Eigen::Vector3d> markers) {
    const int b = static_cast<int>(names_.size());
    names_.push_back(name);
    geometry_.markers_at_rest.push_back(std::move(markers));
    if (parent >= 0) {
      geometry_.joints.push_back({parent, b});
      geometry_.joint_at_rest.push_back(joint);
    }
    return b;
  }
  // The geometry turned by `world` (the matcher must not care).
  TreeGeometry Geometry(const Eigen::Quaterniond& world) const {
    TreeGeometry g = geometry_;
    for (auto& p : g.joint_at_rest) p = world * p;
    for (auto& bone : g.markers_at_rest)
      for (auto& p : bone) p = world * p;
    g.size_m = 1.7;
    return g;
  }
  const std::vector<std::string>& names() const { return names_; }

 private:
  std::vector<std::string> names_;
  TreeGeometry geometry_;
};

using V = Eigen::Vector3d;

// Legs, arms and head of the actor hung from `pelvis` (legs) and `chest` (arms, head), which may
// be the same bone.
void AddLimbs(Actor* a, int pelvis, int chest) {
  for (const double side : {-1.0, 1.0}) {
    const std::string s = side < 0 ? "Left" : "Right";
    const double x = 0.1 * side;
    const int thigh = a->Add(s + "UpperLeg", pelvis, V(x, 0, 0.9), {V(x + 0.05 * side, 0, 0.7)});
    const int shank = a->Add(s + "LowerLeg", thigh, V(x, 0, 0.5),
                             {V(x + 0.05 * side, 0, 0.3), V(x, 0.05, 0.3)});
    a->Add(s + "Foot", shank, V(x, 0, 0.08), {V(x, 0.15, 0.02), V(x, -0.05, 0.05)});
    const double sx = 0.2 * side;
    const int upper = a->Add(s + "UpperArm", chest, V(sx, 0, 1.45), {V(sx + 0.15 * side, 0, 1.47)});
    const int lower = a->Add(s + "LowerArm", upper, V(2.4 * sx, 0, 1.45),
                             {V(3.1 * sx, 0, 1.47), V(3.2 * sx, 0.03, 1.45)});
    a->Add(s + "Hand", lower, V(3.75 * sx, 0, 1.45), {V(4.2 * sx, 0, 1.45)});
  }
  a->Add("Head", chest, V(0, 0, 1.52), {V(0.07, 0.05, 1.65), V(-0.07, 0.05, 1.65)});
}

void ExpectNames(const Actor& a, const TemplateMatch& m) {
  ASSERT_TRUE(m.matched);
  ASSERT_EQ(m.names.size(), a.names().size());
  for (size_t b = 0; b < m.names.size(); ++b) EXPECT_EQ(m.names[b], a.names()[b]) << b;
}

const Eigen::Quaterniond kYUpFacingAway =
    Eigen::Quaterniond(Eigen::AngleAxisd(-M_PI / 2, V::UnitX())) *
    Eigen::Quaterniond(Eigen::AngleAxisd(2.5, V::UnitZ()));

TEST(CalibratorTemplate, TrunkInPiecesIsNamedBoneByBone) {
  Actor a;
  const int hips = a.Add("Hips", -1, V::Zero(), {V(0.1, 0.08, 1.0), V(-0.1, 0.08, 1.0)});
  const int chest = a.Add("Chest", hips, V(0, 0, 1.1), {V(0, 0.1, 1.35), V(0, -0.1, 1.4)});
  AddLimbs(&a, hips, chest);
  for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
    const TemplateMatch m = MatchHumanoidTemplate(a.names().size(), a.Geometry(world));
    ExpectNames(a, m);
    EXPECT_EQ(m.root, hips);
    for (const auto& c : m.covers) EXPECT_TRUE(c.empty());
  }
}

// A motion that bends the spine nowhere leaves the pelvis and the chest one rigid bone that the
// thighs, the upper arms and the head all hang from: named Hips, standing for Spine and Chest.
TEST(CalibratorTemplate, OneTrunkBoneIsACoarserHumanoid) {
  Actor a;
  const int trunk = a.Add("Hips", -1, V::Zero(),
                          {V(0.1, 0.08, 1.0), V(-0.1, 0.08, 1.0), V(0, 0.1, 1.35), V(0, -0.1, 1.4)});
  AddLimbs(&a, trunk, trunk);
  for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
    const TemplateMatch m = MatchHumanoidTemplate(a.names().size(), a.Geometry(world));
    ExpectNames(a, m);
    EXPECT_EQ(m.root, trunk);
    ASSERT_EQ(m.covers.size(), a.names().size());
    EXPECT_EQ(m.covers[trunk], (std::vector<std::string>{"Spine", "Chest"}));
  }
}

// The match of an upper body in `world`; its size is taken fingertip to fingertip (1.8 m), as an
// actor without legs has no standing height.
TemplateMatch MatchUpperBody(const Actor& a, const Eigen::Quaterniond& world) {
  TreeGeometry g = a.Geometry(world);
  g.size_m = 1.8;
  return MatchHumanoidTemplate(a.names().size(), g);
}

std::string NamesText(const TemplateMatch& m) {
  std::string names;
  for (const auto& n : m.names) names += n + " ";
  return names;
}

// An upper body (no pelvis, no legs): the trunk is the Chest and the root, the head its child.
TEST(CalibratorTemplate, UpperBodyIsRootedAtTheChest) {
  Actor a;
  const int chest = a.Add("Chest", -1, V::Zero(), {V(0, 0.1, 1.35), V(0, -0.1, 1.4), V(0.1, -0.1, 1.2)});
  for (const double side : {-1.0, 1.0}) {
    const std::string s = side < 0 ? "Left" : "Right";
    const double sx = 0.2 * side;
    const int upper = a.Add(s + "UpperArm", chest, V(sx, 0, 1.45), {V(sx + 0.15 * side, 0, 1.47)});
    const int lower = a.Add(s + "LowerArm", upper, V(2.4 * sx, 0, 1.45),
                            {V(3.1 * sx, 0, 1.47), V(3.2 * sx, 0.03, 1.45)});
    a.Add(s + "Hand", lower, V(3.75 * sx, 0, 1.45), {V(4.2 * sx, 0, 1.45)});
  }
  a.Add("Head", chest, V(0, 0, 1.52), {V(0.07, 0.05, 1.65), V(-0.07, 0.05, 1.65)});
  for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
    const TemplateMatch m = MatchUpperBody(a, world);
    ASSERT_TRUE(m.matched);
    const std::string names = NamesText(m);
    EXPECT_EQ(m.names[chest], "Chest") << names;
    EXPECT_EQ(m.names.back(), "Head") << names;
    EXPECT_EQ(m.root, chest) << names;
  }
}

// An upper body with its pelvis and no legs in `a`: the Hips, the Chest, both arms (the side
// `first_side` added first: -1 left) and the Head with `head_markers`; returns the three trunk
// bones' indices (hips, chest, head).
std::array<int, 3> AddUpperBodyWithPelvis(Actor* a, double first_side,
                                          const std::vector<V>& head_markers) {
  const int hips = a->Add("Hips", -1, V::Zero(),
                          {V(0.12, 0.08, 1.0), V(-0.12, 0.08, 1.0), V(0.08, -0.08, 1.02),
                           V(-0.08, -0.08, 1.02)});
  const int chest = a->Add("Chest", hips, V(0, 0, 1.3),
                           {V(0, 0.1, 1.35), V(0, -0.1, 1.4), V(0.03, 0.09, 1.5)});
  for (const double side : {first_side, -first_side}) {
    const std::string s = side < 0 ? "Left" : "Right";
    const double sx = 0.2 * side;
    const int upper = a->Add(s + "UpperArm", chest, V(sx, 0, 1.45), {V(sx + 0.15 * side, 0, 1.47)});
    const int lower = a->Add(s + "LowerArm", upper, V(2.4 * sx, 0, 1.45),
                             {V(3.1 * sx, 0, 1.47), V(3.2 * sx, 0.03, 1.45)});
    a->Add(s + "Hand", lower, V(3.75 * sx, 0, 1.45), {V(4.2 * sx, 0, 1.45)});
  }
  const int head = a->Add("Head", chest, V(0, 0, 1.62), head_markers);
  return {hips, chest, head};
}

// An upper body with its pelvis (no legs): the trunk is a chain pelvis - chest - head whose two
// ends are both leaves, so the structure leaves either end to be the Hips. The lumbar joint is
// nearer the shoulders than the head's joint is (as a calibrated lumbar joint between a spine
// and a chest that both bend lands), so the lengths alone name the head Hips; the arms hanging
// from the chest two thirds of the way from the pelvis's markers to the head's tell the ends
// apart, in any world.
TEST(CalibratorTemplate, UpperBodyWithPelvisIsRootedAtThePelvis) {
  Actor a;
  const auto [hips, chest, head] =
      AddUpperBodyWithPelvis(&a, -1, {V(0.07, 0.08, 1.7), V(-0.07, 0.08, 1.7),
                                      V(0.07, -0.09, 1.72), V(-0.07, -0.09, 1.72)});
  for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
    const TemplateMatch m = MatchUpperBody(a, world);
    ASSERT_TRUE(m.matched);
    const std::string names = NamesText(m);
    EXPECT_EQ(m.names[hips], "Hips") << names;
    EXPECT_EQ(m.names[chest], "Chest") << names;
    EXPECT_EQ(m.names[head], "Head") << names;
    EXPECT_EQ(m.root, hips) << names;
  }
}

// An upper body with its pelvis and no feet: nothing points forward along the ground, so the
// sides come from the head, whose markers sit forward of its joint (the neck is behind the face).
// The arms are added in either order, and in one of them the match alone gives mirrored sides.
TEST(CalibratorTemplate, UpperBodyTakesItsFacingFromTheHead) {
  for (const double first : {-1.0, 1.0}) {
    Actor a;
    // Front head markers 9 cm ahead of the joint, back ones 5 cm behind: the centroid is 2 cm
    // forward, a margin like the studio bodies' (9-14 mm) and CMU's (24-41 mm).
    const int hips =
        AddUpperBodyWithPelvis(&a, first, {V(0.07, 0.09, 1.7), V(-0.07, 0.09, 1.7),
                                           V(0.07, -0.05, 1.72), V(-0.07, -0.05, 1.72)})[0];
    for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
      const TemplateMatch m = MatchUpperBody(a, world);
      ExpectNames(a, m);
      EXPECT_EQ(m.root, hips);
    }
  }
}

// Both arms on `trunk`, straight in a T-pose or with the elbows bent `flex` radians forward (+y),
// the side `first_side` added first (-1 left).
void AddArms(Actor* a, int trunk, double first_side, double flex = 0) {
  for (const double side : {first_side, -first_side}) {
    const std::string s = side < 0 ? "Left" : "Right";
    const double sx = 0.2 * side;
    const V elbow(2.4 * sx, 0, 1.45);
    // The forearm (0.27 m) and the hand turn forward about the vertical by `flex`.
    const V along = V(side * std::cos(flex), std::sin(flex), 0);
    const V across = V(-side * std::sin(flex), std::cos(flex), 0);
    const int upper = a->Add(s + "UpperArm", trunk, V(sx, 0, 1.45), {V(sx + 0.15 * side, 0, 1.47)});
    const int lower = a->Add(s + "LowerArm", upper, elbow,
                             {elbow + 0.14 * along + V(0, 0, 0.02),
                              elbow + 0.16 * along + 0.03 * across});
    a->Add(s + "Hand", lower, elbow + 0.27 * along, {elbow + 0.36 * along});
  }
}

// A trunk the motion never bent, so the pelvis and the chest are one bone, with the head and both
// arms on it and no legs: it is the Hips standing for Spine and Chest (its markers reach from the
// head's joint down to the pelvis, 0.35 of the actor's size, where a chest alone reaches 0.13),
// and the sides come from the head's markers forward of its joint across the Hips' up. Named
// Chest (the cheaper root without the reach), the body had no pelvis-to-head axis and kept its
// sides as matched.
TEST(CalibratorTemplate, OneTrunkBoneWithoutLegsIsTheHips) {
  for (const double first : {-1.0, 1.0}) {
    Actor a;
    const int trunk = a.Add("Hips", -1, V::Zero(),
                            {V(0.12, 0.08, 1.0), V(-0.12, 0.08, 1.0), V(0.08, -0.08, 1.02),
                             V(-0.08, -0.08, 1.02), V(0, 0.1, 1.35), V(0, -0.1, 1.4),
                             V(0.03, 0.09, 1.5)});
    AddArms(&a, trunk, first);
    a.Add("Head", trunk, V(0, 0, 1.62),
          {V(0.07, 0.09, 1.7), V(-0.07, 0.09, 1.7), V(0.0, -0.05, 1.72)});
    for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
      const TemplateMatch m = MatchUpperBody(a, world);
      ExpectNames(a, m);
      EXPECT_EQ(m.root, trunk);
      EXPECT_EQ(m.covers[trunk], (std::vector<std::string>{"Spine", "Chest"}));
    }
  }
}

// The head hidden whole comes back as new tracks, and a second piece of the head (three markers,
// a leaf on the trunk beside the head's joint) hangs from the one-bone trunk. The template has
// one head, the only free branches are the legs, and the piece was named LeftUpperLeg. A leg
// needs a shin below its thigh and a joint on the trunk far from the arms' and the head's, so
// neither piece of the head is a leg (the structure fits the template only by naming the rest
// absurdly: two heads are for the labelling to join, not for the naming).
TEST(CalibratorTemplate, APieceOfTheHeadIsNoLeg) {
  Actor a;
  const int trunk = a.Add("Hips", -1, V::Zero(),
                          {V(0.12, 0.08, 1.0), V(-0.12, 0.08, 1.0), V(0.08, -0.08, 1.02),
                           V(-0.08, -0.08, 1.02), V(0, 0.1, 1.35), V(0, -0.1, 1.4)});
  AddArms(&a, trunk, -1);
  const int head = a.Add("Head", trunk, V(0, 0, 1.62),
                         {V(0.07, 0.09, 1.7), V(-0.07, 0.09, 1.7), V(0, -0.05, 1.72)});
  const int piece = a.Add("Head", trunk, V(0.01, 0, 1.6),
                          {V(0.07, -0.05, 1.72), V(-0.07, -0.05, 1.72), V(0, 0.1, 1.8)});
  for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
    const TemplateMatch m = MatchUpperBody(a, world);
    for (const int b : {head, piece})
      EXPECT_EQ(m.names[b].find("Leg"), std::string::npos) << NamesText(m);
  }
}

// An upper body without its pelvis: the Chest is the root and nothing gives an up from the pelvis
// to the head, so the shoulders do (from their midpoint to the head's joint), and forward comes
// from the elbows (a forearm bent forward of its upper arm's line) or, where the arms are
// straight, from the head's markers forward of the plane of the shoulders and the head's joint.
// Added in either order, one order gave mirrored sides (kept as matched).
TEST(CalibratorTemplate, UpperBodyWithoutPelvisTakesItsFacingFromTheShoulders) {
  struct Body {
    double flex;
    std::vector<V> head;
  };
  const std::vector<Body> bodies = {
      // Straight arms; the head's centroid 2 cm forward of its joint.
      {0.0, {V(0.07, 0.09, 1.6), V(-0.07, 0.09, 1.6), V(0.07, -0.05, 1.62), V(-0.07, -0.05, 1.62)}},
      // Elbows bent 20 degrees forward; the head's markers give nothing (centred on its joint).
      {0.35, {V(0.07, 0.07, 1.6), V(-0.07, 0.07, 1.6), V(0.07, -0.07, 1.6), V(-0.07, -0.07, 1.6)}}};
  for (const Body& body : bodies)
    for (const double first : {-1.0, 1.0}) {
      Actor a;
      const int chest =
          a.Add("Chest", -1, V::Zero(), {V(0, 0.1, 1.35), V(0, -0.1, 1.4), V(0.1, -0.1, 1.2)});
      AddArms(&a, chest, first, body.flex);
      a.Add("Head", chest, V(0, 0, 1.52), body.head);
      for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
        const TemplateMatch m = MatchUpperBody(a, world);
        ExpectNames(a, m);
        EXPECT_EQ(m.root, chest);
      }
    }
}

// An upper body with its pelvis whose head's markers sit over its joint: neither feet nor the head
// across the Hips' up tell the facing, and the shoulders' frame does, from the elbows bent forward.
TEST(CalibratorTemplate, UpperBodyWithACentredHeadTakesItsFacingFromTheElbows) {
  for (const double first : {-1.0, 1.0}) {
    Actor a;
    const int hips = a.Add("Hips", -1, V::Zero(),
                           {V(0.12, 0.08, 1.0), V(-0.12, 0.08, 1.0), V(0.08, -0.08, 1.02),
                            V(-0.08, -0.08, 1.02)});
    const int chest = a.Add("Chest", hips, V(0, 0, 1.3),
                            {V(0, 0.1, 1.35), V(0, -0.1, 1.4), V(0.03, 0.09, 1.5)});
    AddArms(&a, chest, first, 0.35);
    a.Add("Head", chest, V(0, 0, 1.62),
          {V(0.07, 0.07, 1.7), V(-0.07, 0.07, 1.7), V(0.07, -0.07, 1.7), V(-0.07, -0.07, 1.7)});
    for (const auto& world : {Eigen::Quaterniond::Identity(), kYUpFacingAway}) {
      const TemplateMatch m = MatchUpperBody(a, world);
      ExpectNames(a, m);
      EXPECT_EQ(m.root, hips);
    }
  }
}

// A star of limbs is no humanoid when a sixth limb hangs from the trunk: more children than the
// trunk's chain has branches.
TEST(CalibratorTemplate, SixLimbsOnOneTrunkAreNotAHumanoid) {
  Actor a;
  const int trunk = a.Add("Hips", -1, V::Zero(), {V(0.1, 0.08, 1.0), V(0, 0.1, 1.35)});
  AddLimbs(&a, trunk, trunk);
  a.Add("Tail", trunk, V(0, -0.1, 0.9), {V(0, -0.4, 0.8)});
  const TemplateMatch m = MatchHumanoidTemplate(a.names().size(), a.Geometry({1, 0, 0, 0}));
  EXPECT_FALSE(m.matched);
}

}  // namespace
}  // namespace mocap::calibrator
