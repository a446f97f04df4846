// The tracker on the synthetic studio's scenarios with their exact truth: two actors, 0.5 mm
// noise, 10 % ghosts near the bodies, 20 % occlusion including whole limbs for up to 1 s, the
// points of every frame shuffled anew. The skeletons are the simulator's truth skeletons.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>

#include "services/sim/scenario.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {
namespace {

struct SimScore {
  int64_t present = 0, correct = 0, wrong = 0;
  int64_t ghosts = 0, ghosts_unlabelled = 0;
  double joint_error_sum = 0;
  int64_t joint_samples = 0;
  int64_t actor_frames = 0, tracked_frames = 0;
  double worst_frame_us = 0, total_us = 0;

  // Failures by kind, per (actor, marker) of the truth or (actor, bone) of the joint, for the
  // TRACKER_BREAKDOWN report.
  std::map<std::pair<int, int>, int64_t> lost, unlabelled, swapped, other_actor, ghost_taken;
  std::map<std::pair<int, int>, double> bone_error;
  std::map<int, int64_t> actor_tracked;

  double label_rate() const { return present ? double(correct) / present : 0; }
  double ghost_rate() const { return ghosts ? double(ghosts_unlabelled) / ghosts : 1; }
  double joint_error() const { return joint_samples ? joint_error_sum / joint_samples : 1e9; }
};

sim::ScenarioOptions Options(const std::string& name) {
  sim::ScenarioOptions o;
  o.name = name;
  o.seed = 21;
  o.actors = 2;
  o.seconds = 8;
  o.marker_noise_m = 0.0005;
  o.ghost_rate = 0.1;
  o.occlusion = 0.2;
  o.max_limb_dropout_s = 1.0;
  return o;
}

// Per marker: samples lost with their actor, left unlabelled, labelled as another marker of the
// same actor, as another actor's, and ghosts taken for it; per bone the mean joint error.
void PrintBreakdown(const sim::Scenario& scenario, const SimScore& s) {
  std::map<std::pair<int, int>, int> keys;
  for (const auto* m : {&s.lost, &s.unlabelled, &s.swapped, &s.other_actor, &s.ghost_taken})
    for (const auto& [k, n] : *m) keys[k] = 0;
  auto get = [](const std::map<std::pair<int, int>, int64_t>& m, std::pair<int, int> k) {
    const auto it = m.find(k);
    return it == m.end() ? int64_t{0} : it->second;
  };
  std::printf("actor marker (bone): lost unlabelled swapped other_actor ghost_taken\n");
  for (const auto& [k, unused] : keys) {
    const model::Skeleton& sk = scenario.actors[k.first].skeleton();
    std::printf("  %d %-12s (%-14s) %6lld %6lld %6lld %6lld %6lld\n", k.first,
                sk.marker(k.second).name.c_str(), sk.bone(sk.marker(k.second).bone).name.c_str(),
                (long long)get(s.lost, k), (long long)get(s.unlabelled, k),
                (long long)get(s.swapped, k), (long long)get(s.other_actor, k),
                (long long)get(s.ghost_taken, k));
  }
  std::printf("actor bone: mean joint error mm over its tracked frames, above 4 mm\n");
  for (const auto& [k, e] : s.bone_error) {
    const double mm = 1000 * e / std::max<int64_t>(1, s.actor_tracked.at(k.first));
    if (mm > 4) std::printf("  %d %-14s %.1f\n", k.first,
                            scenario.actors[k.first].skeleton().bone(k.second).name.c_str(), mm);
  }
}

// Tracks the scenario; `dropout` hides every point of actor 0 in frames [first, last).
SimScore Track(const sim::Scenario& scenario, int dropout_first = -1, int dropout_last = -1,
               std::vector<int>* tracked_actor0 = nullptr) {
  std::vector<model::Skeleton> skeletons;
  for (const sim::ActorTruth& a : scenario.actors) skeletons.push_back(a.skeleton());
  Result<std::unique_ptr<SkeletonTracker>> tracker = SkeletonTracker::Create(skeletons);
  EXPECT_TRUE(tracker.ok()) << tracker.status().message();
  SimScore score;
  if (!tracker.ok()) return score;
  std::mt19937_64 rng(99);
  std::vector<Eigen::Vector3d> points;
  std::vector<const sim::ObservedPoint*> truth;
  TrackedFrame out;
  for (int f = 0; f < scenario.frame_count; ++f) {
    truth.clear();
    for (const sim::ObservedPoint& p : scenario.observed[f])
      if (!(f >= dropout_first && f < dropout_last && p.actor == 0)) truth.push_back(&p);
    std::shuffle(truth.begin(), truth.end(), rng);  // anew, whatever the simulator did
    points.clear();
    for (const auto* p : truth) points.push_back(p->position);
    EXPECT_TRUE(tracker.value()->Track(points, &out).ok());
    score.total_us += out.summary.total_us;
    score.worst_frame_us = std::max(score.worst_frame_us, out.summary.total_us);
    if (std::getenv("TRACKER_DEBUG")) {
      for (size_t a = 0; a < scenario.actors.size(); ++a)
        if (!out.actors[a].tracking || out.actors[a].acquired)
          std::printf("frame %d actor %zu tracking %d acquired %d labelled %d rms %.4f us %.0f\n", f, a,
                      int(out.actors[a].tracking), int(out.actors[a].acquired),
                      out.actors[a].labelled, out.actors[a].alignment_rms_m, out.summary.total_us);
      // A true marker left unlabelled: how far the fitted model marker is, and which point (a
      // ghost?) holds its label; a ghost labelled: how far from the marker it was taken for.
      for (size_t i = 0; i < truth.size(); ++i) {
        const ActorFrame* af = truth[i]->ghost() ? nullptr : &out.actors[truth[i]->actor];
        if (af && out.point_actor[i] < 0 && af->tracking) {
          const int holder = af->marker_point[truth[i]->marker];
          std::printf("frame %d unlabelled %d %s model %.1f mm, label held by %s\n", f,
                      truth[i]->actor,
                      scenario.actors[truth[i]->actor].skeleton().marker(truth[i]->marker).name.c_str(),
                      1000 * (af->marker_position[truth[i]->marker] - truth[i]->position).norm(),
                      holder < 0 ? "none" : truth[holder]->ghost() ? "a ghost" : "a marker");
        }
        if (truth[i]->ghost() && out.point_actor[i] >= 0) {
          const int a = out.point_actor[i], m = out.point_marker[i];
          bool present = false;
          for (const auto* q : truth) present |= !q->ghost() && q->actor == a && q->marker == m;
          std::printf("frame %d ghost taken for %d %s, %.1f mm from it (%s)\n", f, a,
                      scenario.actors[a].skeleton().marker(m).name.c_str(),
                      1000 * (scenario.actors[a].Marker(f, m) - truth[i]->position).norm(),
                      present ? "present" : "occluded");
        }
      }
      std::printf("stages %.0f %.0f %.0f %.0f %.0f %.0f\n", out.summary.prepare_us,
                  out.summary.prediction_us, out.summary.clique_search_us, out.summary.pruning_us,
                  out.summary.fill_in_us, out.summary.posture_us);
    }
    for (size_t i = 0; i < truth.size(); ++i) {
      if (truth[i]->ghost()) {
        ++score.ghosts;
        score.ghosts_unlabelled += out.point_actor[i] < 0;
        continue;
      }
      ++score.present;
      const bool right = out.point_actor[i] == truth[i]->actor && out.point_marker[i] == truth[i]->marker;
      score.correct += right;
      score.wrong += !right && out.point_actor[i] >= 0;
      const std::pair<int, int> key(truth[i]->actor, truth[i]->marker);
      if (right) continue;
      if (!out.actors[truth[i]->actor].tracking) ++score.lost[key];
      else if (out.point_actor[i] < 0) ++score.unlabelled[key];
      else if (out.point_actor[i] == truth[i]->actor) ++score.swapped[key];
      else ++score.other_actor[key];
    }
    for (size_t i = 0; i < truth.size(); ++i)
      if (truth[i]->ghost() && out.point_actor[i] >= 0)
        ++score.ghost_taken[{out.point_actor[i], out.point_marker[i]}];
    for (size_t a = 0; a < scenario.actors.size(); ++a) {
      ++score.actor_frames;
      if (tracked_actor0 && a == 0) tracked_actor0->push_back(out.actors[0].tracking);
      if (!out.actors[a].tracking) continue;
      ++score.tracked_frames;
      ++score.actor_tracked[static_cast<int>(a)];
      for (int b = 0; b < scenario.actors[a].bone_count(); ++b) {
        const double e = (out.actors[a].world_from_bone[b].translation() -
                           scenario.actors[a].JointCentre(f, b)).norm();
        score.joint_error_sum += e;
        score.bone_error[{static_cast<int>(a), b}] += e;
        ++score.joint_samples;
        if (std::getenv("TRACKER_JOINTS") && e > 0.03) {
          // How much of the bone and what hangs below it the cameras saw.
          const model::Skeleton& sk = scenario.actors[a].skeleton();
          int seen = 0, below = 0;
          for (int m = 0; m < sk.marker_count(); ++m) {
            int c = sk.marker(m).bone;
            while (c > b) c = sk.bone(c).parent;
            if (c != b) continue;
            ++below;
            seen += scenario.actors[a].Observed(f, m);
          }
          std::printf("frame %d actor %zu %s joint %.1f mm, %d of %d markers below seen\n", f, a,
                      sk.bone(b).name.c_str(), 1000 * e, seen, below);
        }
      }
    }
  }
  if (std::getenv("TRACKER_BREAKDOWN")) PrintBreakdown(scenario, score);
  return score;
}

class TrackerScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(TrackerScenario, LabelsTwoActorsWithTruthSkeletons) {
  Result<sim::Scenario> scenario = sim::MakeScenario(Options(GetParam()));
  ASSERT_TRUE(scenario.ok()) << scenario.status().message();
  const SimScore s = Track(scenario.value());
  std::printf("%s: %lld present, labelled right %.5f (%lld wrong), ghosts unlabelled %.5f, joint "
              "error %.2f mm, tracked %.4f, occlusion %.3f, %.0f us/frame mean, %.0f worst\n",
              GetParam().c_str(), (long long)s.present, s.label_rate(), (long long)s.wrong,
              s.ghost_rate(), 1000 * s.joint_error(), double(s.tracked_frames) / s.actor_frames,
              scenario->summary.occlusion_fraction(), s.total_us / scenario->frame_count,
              s.worst_frame_us);
  EXPECT_GE(s.label_rate(), 0.999);
  EXPECT_GE(s.ghost_rate(), 0.99);
  EXPECT_LE(s.joint_error(), 0.005);
}

// Measured 2026-12-15 (labelled right, ghosts unlabelled, joint error): reach 99.994 %,
// 99.49 %, 2.1 mm; head 99.989 %, 99.46 %, 2.0 mm; walk 99.949 %, 99.94 %, 2.9 mm; gym
// 99.911 %, 99.71 %, 2.9 mm; mixed 99.909 %, 99.58 %, 2.5 mm. Gym and mixed are the closest to
// their goals: what is left there (TRACKER_BREAKDOWN=1) is mostly one foot and ankle unlabelled
// for ten frames after re-appearing (gym, actor 1, LANK LHEE LTOE), and ghosts taken for occluded
// markers (RTOE, LUPA).
INSTANTIATE_TEST_SUITE_P(Scenarios, TrackerScenario,
                         ::testing::Values("reach", "head", "walk", "gym", "mixed"));

TEST(TrackerScenarioDropout, ReacquiresAnActorWithinTwoFramesAfterAFullDropout) {
  sim::ScenarioOptions o = Options("walk");
  o.occlusion = 0.1;
  Result<sim::Scenario> scenario = sim::MakeScenario(o);
  ASSERT_TRUE(scenario.ok()) << scenario.status().message();
  std::vector<int> tracked;
  const int first = 300, last = 420;  // one second without actor 0
  Track(scenario.value(), first, last, &tracked);
  for (int f = first; f < last; ++f) EXPECT_FALSE(tracked[f]) << "frame " << f;
  for (int f = last + 1; f < scenario->frame_count; ++f)
    EXPECT_TRUE(tracked[f]) << "actor 0 not tracked at frame " << f << " after the dropout";
}

}  // namespace
}  // namespace mocap::tracker
