#include "services/sim/scenario.h"

#include <gtest/gtest.h>

#include <set>

#include "services/model/kinematics.h"
#include "services/sim/occlusion.h"

namespace mocap::sim {
namespace {

ScenarioOptions Options(const std::string& name, uint64_t seed = 1) {
  ScenarioOptions o;
  o.name = name;
  o.seed = seed;
  return o;
}

Scenario Make(const ScenarioOptions& o) {
  Result<Scenario> s = MakeScenario(o);
  EXPECT_TRUE(s.ok()) << s.status().message();
  return std::move(s).value();
}

TEST(SimScenario, NamesIncludeTheRequiredScenarios) {
  const std::vector<std::string> names = ScenarioNames();
  for (const char* n : {"tpose", "gym", "walk", "reach", "head", "wand", "mixed"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
}

TEST(SimScenario, BadNameOrParameterListsWhatIsValid) {
  Result<Scenario> bad = MakeScenario(Options("dance"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("dance"), std::string::npos);
  EXPECT_NE(bad.status().message().find("gym, walk"), std::string::npos);
  ScenarioOptions o = Options("gym");
  o.occlusion = 1.5;
  bad = MakeScenario(o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("--occlusion"), std::string::npos);
  EXPECT_NE(bad.status().message().find("0..0.9"), std::string::npos);
  o = Options("mixed");
  o.actors = 7;
  EXPECT_FALSE(MakeScenario(o).ok());
  o = Options("gym");
  o.marker_set = "vicon";
  bad = MakeScenario(o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("full41"), std::string::npos);
}

TEST(SimScenario, ObservedCloudCarriesItsTruthAndTheNoiseAsked) {
  ScenarioOptions o = Options("gym", 3);
  o.seconds = 5;
  const Scenario s = Make(o);
  ASSERT_EQ(s.frame_count, 600);
  ASSERT_EQ(s.actors.size(), 1u);
  const ActorTruth& a = s.actors[0];
  EXPECT_EQ(a.name(), "truth");
  double sum2 = 0;
  int64_t n = 0;
  for (int f = 0; f < s.frame_count; ++f) {
    std::set<int> seen;
    for (const ObservedPoint& p : s.observed[f]) {
      if (p.ghost()) continue;
      ASSERT_TRUE(a.Observed(f, p.marker));
      EXPECT_TRUE(seen.insert(p.marker).second) << "marker twice in frame " << f;
      sum2 += (p.position - a.Marker(f, p.marker)).squaredNorm() / 3;
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.0005, 0.00003);
}

TEST(SimScenario, OcclusionAndGhostRatesMatchWhatIsAsked) {
  for (const auto& [occlusion, ghosts] : {std::pair{0.2, 0.05}, std::pair{0.1, 0.1}}) {
    ScenarioOptions o = Options("walk", 5);
    o.occlusion = occlusion;
    o.ghost_rate = ghosts;
    o.seconds = 10;
    const Scenario s = Make(o);
    // Measured from the cloud itself, not from the summary.
    int64_t present = 0, ghost_points = 0, samples = 0;
    for (int f = 0; f < s.frame_count; ++f)
      for (const ObservedPoint& p : s.observed[f]) (p.ghost() ? ghost_points : present)++;
    for (const ActorTruth& a : s.actors) samples += int64_t(s.frame_count) * a.marker_count();
    const double missing = 1 - double(present) / samples;
    EXPECT_NEAR(missing, occlusion, 0.005) << "camera part " << s.summary.camera_occlusion_fraction();
    EXPECT_NEAR(double(ghost_points) / present, ghosts, 0.1 * ghosts);
    EXPECT_NEAR(s.summary.occlusion_fraction(), missing, 1e-12);
    RecordProperty("camera_occlusion", std::to_string(s.summary.camera_occlusion_fraction()));
  }
}

TEST(SimScenario, LimbDropoutsLastUpToASecond) {
  ScenarioOptions o = Options("gym", 8);
  o.occlusion = 0.2;
  o.limb_dropout_share = 1.0;
  o.camera_occlusion = false;
  o.seconds = 10;
  const Scenario s = Make(o);
  const ActorTruth& a = s.actors[0];
  // Longest run of frames in which a marker is missing.
  int longest = 0;
  for (int m = 0; m < a.marker_count(); ++m)
    for (int f = 0, run = 0; f < s.frame_count; ++f) {
      run = a.Observed(f, m) ? 0 : run + 1;
      longest = std::max(longest, run);
    }
  EXPECT_GT(longest, 30);
  EXPECT_NEAR(s.summary.occlusion_fraction(), 0.2, 0.002);
}

TEST(SimScenario, GhostsAreNearTheBody) {
  ScenarioOptions o = Options("reach", 2);
  o.ghost_rate = 0.1;
  o.seconds = 3;
  const Scenario s = Make(o);
  const ActorTruth& a = s.actors[0];
  int ghosts = 0;
  for (int f = 0; f < s.frame_count; ++f)
    for (const ObservedPoint& p : s.observed[f]) {
      if (!p.ghost()) continue;
      ++ghosts;
      double nearest = 1e9;
      for (int m = 0; m < a.marker_count(); ++m) nearest = std::min(nearest, (p.position - a.Marker(f, m)).norm());
      EXPECT_LT(nearest, 0.16);
    }
  EXPECT_GT(ghosts, 100);
}

TEST(SimScenario, SameSeedSameScenarioOtherSeedOtherScenario) {
  ScenarioOptions o = Options("mixed", 9);
  o.seconds = 2;
  o.occlusion = 0.1;
  o.ghost_rate = 0.05;
  const Scenario a = Make(o), b = Make(o);
  o.seed = 10;
  const Scenario c = Make(o);
  ASSERT_EQ(a.frame_count, b.frame_count);
  bool differs = false;
  for (int f = 0; f < a.frame_count; ++f) {
    ASSERT_EQ(a.observed[f].size(), b.observed[f].size());
    for (size_t i = 0; i < a.observed[f].size(); ++i) {
      ASSERT_EQ(a.observed[f][i].position, b.observed[f][i].position);
      ASSERT_EQ(a.observed[f][i].marker, b.observed[f][i].marker);
    }
    differs |= a.observed[f].size() != c.observed[f].size();
  }
  EXPECT_TRUE(differs);
  EXPECT_EQ(a.rig.SerializeAsString(), b.rig.SerializeAsString());
}

// Actors in one volume never touch: the smallest distance between the flesh of two actors.
TEST(SimScenario, ActorsDoNotCollide) {
  for (const auto& [name, actors] : {std::pair{"mixed", 4}, std::pair{"walk", 8},
                                     std::pair{"gym", 6}, std::pair{"reach", 4}}) {
    ScenarioOptions o = Options(name, 4);
    o.actors = actors;
    o.seconds = name == std::string("walk") ? 6 : 12;
    const Scenario s = Make(o);
    double closest = 1e9;
    std::vector<std::vector<Eigen::Isometry3d>> poses(s.actors.size());
    for (int f = 0; f < s.frame_count; f += 15) {
      for (size_t k = 0; k < s.actors.size(); ++k)
        model::ForwardKinematics(s.actors[k].skeleton(), s.actors[k].Parameters(f), &poses[k]);
      for (size_t i = 0; i < s.actors.size(); ++i)
        for (size_t j = i + 1; j < s.actors.size(); ++j)
          for (const Capsule& ci : s.actors[i].body.capsules)
            for (const Capsule& cj : s.actors[j].body.capsules) {
              const double d = std::sqrt(SegmentSegmentDistanceSquared(
                                   poses[i][ci.bone] * ci.a, poses[i][ci.bone] * ci.b,
                                   poses[j][cj.bone] * cj.a, poses[j][cj.bone] * cj.b)) -
                               ci.radius_m - cj.radius_m;
              closest = std::min(closest, d);
            }
    }
    EXPECT_GT(closest, 0.0) << name << " with " << actors << " actors";
  }
}

TEST(SimScenario, EveryMarkerSetMakesAScenario) {
  for (const std::string& set : MarkerSetNames()) {
    ScenarioOptions o = Options("gym", 6);
    o.articulation = set == "random" ? Articulation::kFull : Articulation::kObservable;
    o.seconds = 2;
    o.marker_set = set;
    o.random_markers_min = 3;
    const Scenario s = Make(o);
    ASSERT_EQ(s.actors.size(), 1u);
    EXPECT_GT(s.actors[0].marker_count(), 20) << set;
    // Markers sit on visible skin: the cameras alone hide few of them.
    EXPECT_LT(s.summary.camera_occlusion_fraction(), 0.05) << set;
    if (set == "random") {
      for (const auto& b : s.actors[0].skeleton().bones()) EXPECT_GE(b.markers.size(), 3u) << b.name;
    }
  }
  ScenarioOptions o = Options("gym");
  o.random_markers_min = 5;
  o.random_markers_max = 4;
  EXPECT_FALSE(MakeScenario(o).ok());
}

TEST(SimScenario, TwentySecondGymIsFast) {
  const Scenario s = Make(Options("gym"));
  EXPECT_EQ(s.frame_count, 2400);
  EXPECT_EQ(s.actors[0].marker_count(), 41);
  RecordProperty("generation_seconds", std::to_string(s.summary.generation_seconds));
  std::cout << "gym 20 s, 8 cameras: " << s.summary.generation_seconds << " s, camera occlusion "
            << s.summary.camera_occlusion_fraction() << "\n";
  EXPECT_LT(s.summary.generation_seconds, 5.0);
}

}  // namespace
}  // namespace mocap::sim
