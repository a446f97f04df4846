// Skeleton calibration time on the studio's gym motion (services/sim): 20 s, 120 Hz, the
// 41-marker set, 0.5 mm noise, 2 mm soft-tissue wobble, 20 % occlusion, points shuffled per
// frame. Target (issue): <= 10 s on the 2-core development machine.
//  - gym20s: the whole pipeline from point clouds (labelling included). The counter `ok` says
//    whether it produced a skeleton (0 while the labelling splits occluded markers into several
//    tracks and the calibration refuses the tree).
//  - gym20s_trajectories: steps 2-5 (clustering, structure, joints, parameters, naming) from the
//    truth's marker trajectories with the same gaps.
//  - gym60s: the whole pipeline on the same motion stretched to 60 s (its phases three times
//    as long): what a longer, more informative calibration motion costs.
#include <benchmark/benchmark.h>

#include "calibrator/skeleton_calibrator.h"
#include "tests/unit/calibrator/synthetic_gym.h"

namespace {

using mocap::calibrator::LabelledSequence;
using mocap::calibrator::testing::GymSequence;

GymSequence Gym(double seconds) {
  mocap::sim::ScenarioOptions options;
  options.name = "gym";
  options.seed = 1;
  options.seconds = seconds;
  options.marker_set = "full41";
  options.occlusion = 0.2;
  auto gym = mocap::calibrator::testing::MakeStudioGym(options);
  return gym.ok() ? std::move(gym.value()) : GymSequence{};
}

LabelledSequence Trajectories(const GymSequence& gym) {
  LabelledSequence s;
  s.rate_hz = gym.clouds.rate_hz;
  s.frame_count = gym.clouds.frame_count();
  s.positions.assign(gym.truth.marker_count(),
                     std::vector<Eigen::Vector3d>(s.frame_count,
                                                  mocap::calibrator::MissingPoint()));
  for (int f = 0; f < s.frame_count; ++f)
    for (size_t i = 0; i < gym.labels[f].size(); ++i)
      if (gym.labels[f][i] >= 0) s.positions[gym.labels[f][i]][f] = gym.clouds.frames[f][i];
  return s;
}

void CalibrateSkeletonOn(double seconds, benchmark::State& state) {
  const GymSequence gym = Gym(seconds);
  bool ok = false;
  for (auto _ : state) {
    auto result = mocap::calibrator::CalibrateSkeleton(gym.clouds, {});
    ok = result.ok();
    benchmark::DoNotOptimize(result);
  }
  state.counters["markers"] = gym.truth.marker_count();
  state.counters["frames"] = static_cast<double>(gym.clouds.frame_count());
  state.counters["ok"] = ok;
}

void BM_CalibrateSkeleton(benchmark::State& state) { CalibrateSkeletonOn(20, state); }
BENCHMARK(BM_CalibrateSkeleton)->Name("BM_CalibrateSkeleton/gym20s")->Unit(benchmark::kSecond)
    ->Iterations(1)->UseRealTime();

void BM_CalibrateSkeleton60s(benchmark::State& state) { CalibrateSkeletonOn(60, state); }
BENCHMARK(BM_CalibrateSkeleton60s)->Name("BM_CalibrateSkeleton/gym60s")
    ->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_CalibrateTrajectories(benchmark::State& state) {
  const GymSequence gym = Gym(20);
  const LabelledSequence trajectories = Trajectories(gym);
  bool ok = false;
  for (auto _ : state) {
    auto result = mocap::calibrator::CalibrateTrajectories(trajectories, "gym20s", {});
    ok = result.ok();
    benchmark::DoNotOptimize(result);
  }
  state.counters["markers"] = gym.truth.marker_count();
  state.counters["frames"] = static_cast<double>(gym.clouds.frame_count());
  state.counters["ok"] = ok;
}
BENCHMARK(BM_CalibrateTrajectories)->Name("BM_CalibrateSkeleton/gym20s_trajectories")
    ->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
