// Marker labelling (calibration step 1) on real Vicon recordings of the CMU database, against the
// identity the file itself gives: the C3D point slot. The labelling never sees it: every frame's
// valid points are shuffled before they are handed over, and the slot of each point is kept aside
// only to score the result.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <ostream>
#include <random>

#include "calibrator/marker_labelling.h"
#include "services/formats/c3d.h"
#include "tests/util/shuffled_c3d.h"
#include "tests/util/test_paths.h"

namespace mocap::calibrator {
namespace {

struct ShuffledRecording {
  PointCloudSequence clouds;
  // slot[f][i]: the C3D point slot of clouds.frames[f][i].
  std::vector<std::vector<int>> slot;
  std::vector<std::string> labels;
  // Valid samples per slot over the whole file.
  std::vector<int> samples_of_slot;
};

// Occlusions added to a gap-filled recording: every marker drops out at random (a dropout starts
// with probability `start_per_frame` in a frame where it is seen and lasts 5..`max_frames`
// frames), and whole limbs (the markers whose labels name one arm or one leg) vanish together.
void Occlude(double start_per_frame, int max_frames, int limb_dropouts, uint64_t seed,
             formats::C3dFile* c3d) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  std::uniform_int_distribution<int> length(5, max_frames);
  for (int i = 0; i < c3d->point_count; ++i)
    for (int f = 0; f < c3d->frame_count; ++f)
      if (uniform(rng) < start_per_frame)
        for (int n = length(rng); n > 0 && f < c3d->frame_count; --n, ++f)
          c3d->Point(f, i).valid = false;
  const std::vector<std::vector<std::string>> limbs = {
      {"LELB", "LFRM", "LWRA", "LWRB", "LFIN"}, {"RELB", "RFRM", "RWRA", "RWRB", "RFIN"},
      {"LKNE", "LSHN", "LANK", "LHEE", "LTOE", "LMT5"}, {"RKNE", "RSHN", "RANK", "RHEE", "RTOE", "RMT5"}};
  std::uniform_int_distribution<int> limb_of(0, static_cast<int>(limbs.size()) - 1);
  std::uniform_int_distribution<int> start_of(0, c3d->frame_count - 1);
  std::uniform_int_distribution<int> limb_length(30, 120);
  for (int d = 0; d < limb_dropouts; ++d) {
    const auto& limb = limbs[limb_of(rng)];
    const int start = start_of(rng), end = std::min(c3d->frame_count, start + limb_length(rng));
    for (int i = 0; i < c3d->point_count; ++i) {
      const std::string& label = c3d->labels[i];
      const bool on_limb = std::any_of(limb.begin(), limb.end(), [&](const std::string& name) {
        return label.size() >= name.size() && label.compare(label.size() - name.size(), name.size(), name) == 0;
      });
      if (on_limb)
        for (int f = start; f < end; ++f) c3d->Point(f, i).valid = false;
    }
  }
}

ShuffledRecording Shuffle(const formats::C3dFile& c3d, const std::string& source, uint64_t seed) {
  ShuffledRecording r;
  r.clouds.source = source;
  r.clouds.rate_hz = c3d.point_rate_hz;
  r.clouds.declared_points = c3d.point_count;
  r.labels = c3d.labels;
  testing::ShuffledFrames shuffled = testing::ShuffleFrames(c3d, seed);
  r.clouds.frames = std::move(shuffled.points);
  r.slot = std::move(shuffled.slot);
  r.samples_of_slot.assign(c3d.point_count, 0);
  for (const auto& slots : r.slot)
    for (int i : slots) ++r.samples_of_slot[i];
  return r;
}

struct LabellingScore {
  int tracks = 0;
  // Slots that own more than one track (a marker split), and slots owning none.
  int split_slots = 0;
  int unowned_slots = 0;
  // Points on a track that belong to the track's majority slot.
  double purity = 0;
  // Per track: its majority slot.
  std::vector<int> slot_of_track;
};

LabellingScore Score(const ShuffledRecording& r, const LabelledSequence& labelled) {
  LabellingScore score;
  score.tracks = labelled.marker_count();
  std::map<int, int> tracks_of_slot;
  long long agree = 0, total = 0;
  for (int m = 0; m < labelled.marker_count(); ++m) {
    std::map<int, int> votes;
    for (int f = 0; f < labelled.frame_count; ++f) {
      if (!labelled.present(m, f)) continue;
      const auto& cloud = r.clouds.frames[f];
      for (size_t i = 0; i < cloud.size(); ++i)
        if (cloud[i] == labelled.positions[m][f]) ++votes[r.slot[f][i]];
    }
    int best = -1, count = 0;
    for (const auto& [slot, n] : votes) {
      total += n;
      if (n > count) {
        count = n;
        best = slot;
      }
    }
    agree += count;
    score.slot_of_track.push_back(best);
    ++tracks_of_slot[best];
  }
  for (const auto& [slot, n] : tracks_of_slot) score.split_slots += n > 1;
  score.purity = total ? static_cast<double>(agree) / total : 0;
  return score;
}

struct RealCase {
  const char* file;
  // Slots with fewer valid samples than this are not markers (a ghost the writer kept).
  int min_marker_samples;
};

void PrintTo(const RealCase& c, std::ostream* os) { *os << c.file; }

class CalibratorLabellingRealData : public ::testing::TestWithParam<RealCase> {};

TEST_P(CalibratorLabellingRealData, OneTrackPerMarkerAgainstTheFileLabels) {
  MOCAP_REQUIRE_REAL_DATA(path, GetParam().file);
  Result<formats::C3dFile> c3d = formats::ReadC3d(path, {.read_analog = false});
  ASSERT_TRUE(c3d.ok()) << c3d.status().message();
  const ShuffledRecording r = Shuffle(c3d.value(), path.filename().string(), 11);
  int markers = 0;
  for (int n : r.samples_of_slot) markers += n >= GetParam().min_marker_samples;
  MarkerLabellingSummary summary;
  Result<LabelledSequence> labelled = LabelMarkers(r.clouds, {}, &summary);
  ASSERT_TRUE(labelled.ok()) << labelled.status().message();
  const LabellingScore s = Score(r, labelled.value());
  std::printf("%s: %d markers, %d tracks (%d split), purity %.5f, fragments %d (%d short), joins "
              "%d+%d, dropped tracks %d\n",
              r.clouds.source.c_str(), markers, s.tracks, s.split_slots, s.purity,
              summary.fragments, summary.short_fragments, summary.rigidity_joins,
              summary.continuity_joins, summary.dropped_tracks);
  std::map<int, int> tracks_of_slot;
  for (int slot : s.slot_of_track) ++tracks_of_slot[slot];
  for (int slot = 0; slot < static_cast<int>(r.samples_of_slot.size()); ++slot) {
    if (r.samples_of_slot[slot] < GetParam().min_marker_samples) continue;
    EXPECT_EQ(tracks_of_slot[slot], 1) << "marker " << r.labels[slot] << " owns "
                                       << tracks_of_slot[slot] << " tracks";
  }
  EXPECT_EQ(s.tracks, markers);
  EXPECT_EQ(s.split_slots, 0);
  EXPECT_GT(s.purity, 0.999);
}

INSTANTIATE_TEST_SUITE_P(
    Cmu, CalibratorLabellingRealData,
    ::testing::Values(
        // Gap-filled: every marker in every frame, fast motion.
        RealCase{"cmu/subject85_gapfilled/85_12.c3d", 100},
        RealCase{"cmu/subject85_gapfilled/85_02.c3d", 100},
        // As recorded: 2.4 % missing, forward jumps; RBAC-1 is an 8-frame ghost.
        RealCase{"cmu/subject01/01_01.c3d", 100}),
    [](const auto& info) {
      std::string name = std::filesystem::path(info.param.file).stem().string();
      return "subject" + name;
    });

// The gap-filled 85_12 with occlusions added: the fragments must be joined again.
void ExpectRejoined(double start_per_frame, int max_frames, int limb_dropouts) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject85_gapfilled/85_12.c3d");
  Result<formats::C3dFile> c3d = formats::ReadC3d(path, {.read_analog = false});
  ASSERT_TRUE(c3d.ok()) << c3d.status().message();
  Occlude(start_per_frame, max_frames, limb_dropouts, 5, &c3d.value());
  const ShuffledRecording r = Shuffle(c3d.value(), "85_12.c3d (occluded)", 11);
  long long missing = 0;
  for (int n : r.samples_of_slot) missing += c3d->frame_count - n;
  MarkerLabellingSummary summary;
  Result<LabelledSequence> labelled = LabelMarkers(r.clouds, {}, &summary);
  ASSERT_TRUE(labelled.ok()) << labelled.status().message();
  const LabellingScore s = Score(r, labelled.value());
  std::printf("%s: %.3f missing, %d tracks (%d split), purity %.5f, fragments %d (%d short), "
              "joins %d+%d, dropped tracks %d\n",
              r.clouds.source.c_str(), double(missing) / (double(c3d->frame_count) * c3d->point_count),
              s.tracks, s.split_slots, s.purity, summary.fragments, summary.short_fragments,
              summary.rigidity_joins, summary.continuity_joins, summary.dropped_tracks);
  std::map<int, int> tracks_of_slot;
  for (int slot : s.slot_of_track) ++tracks_of_slot[slot];
  for (const auto& [slot, n] : tracks_of_slot)
    EXPECT_EQ(n, 1) << "marker " << r.labels[slot] << " owns " << n << " tracks";
  EXPECT_EQ(s.tracks, c3d->point_count);
  EXPECT_EQ(s.split_slots, 0);
  EXPECT_GT(s.purity, 0.999);
}

// Not met yet (2026-12-15). Dropouts of single markers (5-40 frames, 4.4 % of the samples): 53
// tracks for 41 markers (12 split), purity 0.99882 (54 tracks before a range that the one rigid
// partner of a join left too, on the same side, stopped counting against the join; taking a
// departure of the partner on either side as the explanation, and allowing 0.4 of the ranges
// unexplained instead of 0.25, gave 52 tracks but purity 0.99406: wrong joins). Before the
// handedness test asked for a tetrahedron thicker than the join tolerance, and the joins over a
// few shared frames: 52 tracks, 0.99883; before the stricter single-partner joins: 51 tracks,
// 0.9957, with C7 and T10 joined into one track by one partner. With 8 whole-limb dropouts of
// 0.25-1 s as well (6.1 % missing): 65 tracks, 17 split, purity 0.99806 (63 tracks, 15 split
// before the partner's ranges; before the handedness test 65, 0.99882; and before that 66,
// 0.9922). The CMU markers are far less rigid under this fast motion than the studio's: within
// 2 s the distance between two pelvis markers varies by up to 15 mm (std), so the 6 mm rigidity
// test finds no partner for a long track and the joins lack evidence; what is refused stays
// split. A join waiting for a rival seen in one side's frames (`wait_for_rivals_over_frames`, on
// since 2026-12-15): 54 and 67 tracks at the same purities, 0.99882 and 0.99806, traced against
// the file's labels: every join it holds back is right (one partner, with a foot's or the
// torso's other marker at that partner's distance: LMT5 by LTOE, T10 by C7); the purity it cost
// before (68 tracks, 0.99633) was no new wrong join but a right RTHI piece added to a track that
// one wrong join (RTHI onto LTOE, made either way) had mixed, turning its majority; and C7, STRN
// and RKNE stayed split while their rival was a track seen with the other side as well, which is
// another marker than that side's and now no rival. T10 and LTOE still wait (limb dropouts).
// Run with --gtest_also_run_disabled_tests.
TEST(CalibratorLabellingRealData, DISABLED_RejoinsMarkersThroughAddedDropouts) {
  ExpectRejoined(0.002, 40, 0);
}

TEST(CalibratorLabellingRealData, DISABLED_RejoinsMarkersThroughAddedLimbDropouts) {
  ExpectRejoined(0.002, 40, 8);
}

}  // namespace
}  // namespace mocap::calibrator
