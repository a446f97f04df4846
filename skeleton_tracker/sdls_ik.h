// Filling in missing information (paper 5.1 step 4): when an inner chain (upper and lower arm) is
// occluded but its end effector (the hand) is seen, the chain's joints are solved by selectively
// damped least squares inverse kinematics (Buss and Kim 2005, "Selectively damped least squares
// for inverse kinematics", journal of graphics tools 10(3)).
//
// SDLS damps each singular direction of the Jacobian by how far a unit step along it would move
// the targets compared with how far it would move the joints, so that near-singular poses (a
// straight arm) never jump. Sizes are bounded (kMaxIkTargets markers, kMaxIkParameters joint
// parameters) so the solver allocates nothing.
#pragma once

#include <Eigen/Core>
#include <span>

#include "skeleton_tracker/actor_model.h"

namespace mocap::tracker {

inline constexpr int kMaxIkTargets = 8;
inline constexpr int kMaxIkParameters = 16;

struct IkSummary {
  int iterations = 0;
  // RMS distance of the effector's markers to their targets before and after, metres.
  double initial_rms_m = 0;
  double final_rms_m = 0;
};

// Moves the joints of `chain` (bones, each a descendant of the previous or a sibling below it;
// the effector's own joint may be among them) so that the model markers `markers` of bone
// `effector` reach `targets`. Only the parameters of the chain's bones change. Markers beyond
// kMaxIkTargets and parameters beyond kMaxIkParameters are ignored.
IkSummary SolveChainSdls(const ActorModel& model, std::span<const int> chain, int effector,
                         std::span<const int> markers, std::span<const Eigen::Vector3d> targets,
                         int iterations, std::span<double> params);

}  // namespace mocap::tracker
