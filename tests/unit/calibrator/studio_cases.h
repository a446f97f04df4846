// The studio's gym bodies the calibrator is measured on (services/sim): the real 41-marker set and
// partial sets, bones with one or two markers, 2 mm soft-tissue wobble, 0.5 mm noise, 20 %
// occlusion. Shared by the accuracy tests (calibrator_test.cc) and the bound on what the motion
// allows (joint_bound_test.cc), so that both speak of the same takes.
#pragma once

#include <array>
#include <cstdint>

#include "services/sim/scenario.h"

namespace mocap::calibrator::testing {

struct StudioCase {
  const char* name;
  uint64_t seed;
  const char* marker_set;
  double ghost_rate;
  // Length of the gym motion (s), 0 = the scenario's 20 s; longer stretches its phases (slower
  // swings over the same ranges, so more of the wobble's cycles per pose).
  double seconds = 0;
};

inline sim::ScenarioOptions StudioOptions(const StudioCase& c) {
  sim::ScenarioOptions o;
  o.name = "gym";
  o.seed = c.seed;
  o.marker_set = c.marker_set;
  o.marker_noise_m = 0.0005;
  o.wobble_m = 0.002;
  o.occlusion = 0.2;
  o.ghost_rate = c.ghost_rate;
  o.seconds = c.seconds;
  return o;
}

inline constexpr std::array<StudioCase, 5> kGymStudioCases = {{
    {"Full41Seed1", 1, "full41", 0},
    {"Full41Seed2", 2, "full41", 0},
    {"Full41Seed3", 3, "full41", 0},
    {"NoLeftArmSeed5", 5, "no-left-arm", 0},
    {"NoRightLegSeed6", 6, "no-right-leg", 0},
}};

}  // namespace mocap::calibrator::testing
