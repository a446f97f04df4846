// Skeleton calibration time: a 20 s, 120 Hz, 41-marker gym motion (hand-built humanoid moved by
// forward kinematics, 0.5 mm noise, dropouts, ghosts, points shuffled per frame) through the whole
// pipeline. Target (issue): <= 10 s on the 2-core development machine.
#include <benchmark/benchmark.h>

#include "calibrator/skeleton_calibrator.h"
#include "tests/unit/calibrator/synthetic_gym.h"

namespace {

void BM_CalibrateSkeleton(benchmark::State& state) {
  mocap::calibrator::testing::GymOptions options;
  options.seconds = 20;
  options.ghosts_per_frame = 1;
  const auto gym = mocap::calibrator::testing::MakeGymSequence(options);
  for (auto _ : state) {
    auto result = mocap::calibrator::CalibrateSkeleton(gym.clouds, {});
    if (!result.ok()) state.SkipWithError(result.status().message().c_str());
    benchmark::DoNotOptimize(result);
  }
  state.counters["markers"] = gym.truth.marker_count();
  state.counters["frames"] = static_cast<double>(gym.clouds.frame_count());
}
BENCHMARK(BM_CalibrateSkeleton)->Name("BM_CalibrateSkeleton/gym20s")->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
