// Skeleton tracking speed. BM_TrackFrame/<n>actors: one frame of n actors walking (the sim's 41
// marker set, 10 % ghosts, 0.5 mm noise, points shuffled), single thread, steady-state tracking;
// the counter `per_actor_us` is the goal's unit (<= 500 us per actor frame). BM_MaxClique: the
// association graphs the rigid clique search builds while searching a two-actor frame without a
// prior (the largest graphs it meets), solved by our bitset solver and by libcliquer.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <memory>
#include <random>

#include "services/sim/scenario.h"
#include "skeleton_tracker/actor_model.h"
#include "skeleton_tracker/cliquer_max_clique.h"
#include "skeleton_tracker/frame_cloud.h"
#include "skeleton_tracker/max_clique.h"
#include "skeleton_tracker/rigid_clique_search.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {
namespace {

const sim::Scenario& Walk(int actors) {
  static std::map<int, std::unique_ptr<sim::Scenario>> cache;
  auto& slot = cache[actors];
  if (!slot) {
    sim::ScenarioOptions o;
    o.name = "walk";
    o.actors = actors;
    o.seconds = 6;
    o.ghost_rate = 0.1;
    o.occlusion = 0.0;
    o.camera_occlusion = false;
    o.marker_noise_m = 0.0005;
    Result<sim::Scenario> s = sim::MakeScenario(o);
    if (!s.ok()) std::abort();
    slot = std::make_unique<sim::Scenario>(std::move(s).value());
  }
  return *slot;
}

std::vector<std::vector<Eigen::Vector3d>> ShuffledFrames(const sim::Scenario& s) {
  std::mt19937_64 rng(3);
  std::vector<std::vector<Eigen::Vector3d>> frames(s.frame_count);
  for (int f = 0; f < s.frame_count; ++f) {
    for (const auto& p : s.observed[f]) frames[f].push_back(p.position);
    std::shuffle(frames[f].begin(), frames[f].end(), rng);
  }
  return frames;
}

void BM_TrackFrame(benchmark::State& state, int actors) {
  const sim::Scenario& s = Walk(actors);
  const auto frames = ShuffledFrames(s);
  std::vector<model::Skeleton> skeletons;
  for (const auto& a : s.actors) skeletons.push_back(a.skeleton());
  auto tracker = SkeletonTracker::Create(skeletons);
  if (!tracker.ok()) {
    state.SkipWithError(tracker.status().message().c_str());
    return;
  }
  TrackedFrame out;
  constexpr int kWarmup = 10;  // the acquisition frames are not steady state
  int f = 0;
  for (; f < kWarmup; ++f) (void)tracker.value()->Track(frames[f], &out);
  int64_t tracked = 0, actor_frames = 0;
  for (auto _ : state) {
    if (f == s.frame_count) {
      state.PauseTiming();
      tracker.value()->Reset();
      for (f = 0; f < kWarmup; ++f) (void)tracker.value()->Track(frames[f], &out);
      state.ResumeTiming();
    }
    (void)tracker.value()->Track(frames[f++], &out);
    for (const ActorFrame& a : out.actors) tracked += a.tracking;
    actor_frames += actors;
  }
  // Seconds per (iteration x actor), in microseconds: a rate of iterations*actors/1e6, inverted.
  state.counters["per_actor_us"] = benchmark::Counter(
      double(state.iterations()) * actors / 1e6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["tracked"] = actor_frames ? double(tracked) / actor_frames : 0;
}
BENCHMARK_CAPTURE(BM_TrackFrame, 1actor, 1)->Name("BM_TrackFrame/1actor")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_TrackFrame, 4actors, 4)->Name("BM_TrackFrame/4actors")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_TrackFrame, 8actors, 8)->Name("BM_TrackFrame/8actors")->Unit(benchmark::kMicrosecond);

// Association graphs of every bone of both actors of a two-actor frame, searched with no prior.
const std::vector<CliqueGraph>& SearchGraphs() {
  static std::vector<CliqueGraph> graphs = [] {
    std::vector<CliqueGraph> g;
    const sim::Scenario& s = Walk(2);
    TrackerOptions options;
    FrameCloud cloud;
    std::vector<Eigen::Vector3d> points;
    for (const auto& p : s.observed[100]) points.push_back(p.position);
    if (!cloud.Set(points, options.max_points, options.max_coordinate_m).ok()) std::abort();
    std::vector<int> pool(cloud.size());
    for (int p = 0; p < cloud.size(); ++p) pool[p] = p;
    RigidCliqueSearch search;
    std::vector<Hypothesis> hypotheses;
    for (const auto& actor : s.actors) {
      Result<ActorModel> model = ActorModel::Build(actor.skeleton(), options);
      if (!model.ok()) std::abort();
      for (int b = 0; b < model->skeleton.bone_count(); ++b) {
        search.Search(model.value(), b, cloud, pool, nullptr, options, 12, 2, &hypotheses);
        if (search.graph().size() > 0) g.push_back(search.graph());
      }
    }
    return g;
  }();
  return graphs;
}

void BM_MaxCliqueOurs(benchmark::State& state) {
  const auto& graphs = SearchGraphs();
  MaxCliqueSolver solver;
  int64_t total = 0;
  for (auto _ : state)
    for (const CliqueGraph& g : graphs) total += solver.Solve(g, g.AllVertices(), 0);
  benchmark::DoNotOptimize(total);
  state.counters["graphs"] = double(graphs.size());
  state.counters["per_graph_us"] = benchmark::Counter(
      double(state.iterations()) * graphs.size() / 1e6,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MaxCliqueOurs)->Name("BM_MaxClique/ours")->Unit(benchmark::kMicrosecond);

void BM_MaxCliqueCliquer(benchmark::State& state) {
  const auto& graphs = SearchGraphs();
  CliquerMaxClique solver;
  int64_t total = 0;
  for (auto _ : state)
    for (const CliqueGraph& g : graphs) total += solver.Solve(g, g.AllVertices());
  benchmark::DoNotOptimize(total);
  state.counters["graphs"] = double(graphs.size());
  state.counters["per_graph_us"] = benchmark::Counter(
      double(state.iterations()) * graphs.size() / 1e6,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MaxCliqueCliquer)->Name("BM_MaxClique/cliquer")->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mocap::tracker

BENCHMARK_MAIN();
