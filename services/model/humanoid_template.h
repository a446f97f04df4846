// The humanoid template: the bone names and tree every labelled humanoid skeleton follows
// (DESIGN.md), with nominal proportions. The calibrator matches its result against it to name
// bones and pick the root; the simulator builds its actors on it.
#pragma once

#include <array>
#include <string_view>

namespace mocap::model {

struct TemplateBone {
  std::string_view name;
  // Parent's name; empty for the root (Hips).
  std::string_view parent;
  // Nominal distance from this bone's joint to its parent's joint, as a fraction of body height
  // (anthropometric tables, rounded). Used to break ties when naming, never as a measurement.
  double offset_fraction;
};

inline constexpr std::array<TemplateBone, 21> kHumanoidTemplate{{
    {"Hips", "", 0.0},
    {"Spine", "Hips", 0.06},
    {"Chest", "Spine", 0.12},
    {"Neck", "Chest", 0.13},
    {"Head", "Neck", 0.06},
    {"LeftShoulder", "Chest", 0.11},
    {"LeftUpperArm", "LeftShoulder", 0.10},
    {"LeftLowerArm", "LeftUpperArm", 0.17},
    {"LeftHand", "LeftLowerArm", 0.15},
    {"RightShoulder", "Chest", 0.11},
    {"RightUpperArm", "RightShoulder", 0.10},
    {"RightLowerArm", "RightUpperArm", 0.17},
    {"RightHand", "RightLowerArm", 0.15},
    {"LeftUpperLeg", "Hips", 0.10},
    {"LeftLowerLeg", "LeftUpperLeg", 0.245},
    {"LeftFoot", "LeftLowerLeg", 0.25},
    {"LeftToes", "LeftFoot", 0.11},
    {"RightUpperLeg", "Hips", 0.10},
    {"RightLowerLeg", "RightUpperLeg", 0.245},
    {"RightFoot", "RightLowerLeg", 0.25},
    {"RightToes", "RightFoot", 0.11},
}};

// Index in kHumanoidTemplate, -1 when `name` is not a template bone.
int HumanoidTemplateIndex(std::string_view name);

}  // namespace mocap::model
