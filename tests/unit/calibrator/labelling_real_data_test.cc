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

ShuffledRecording Shuffle(const formats::C3dFile& c3d, const std::string& source, uint64_t seed) {
  ShuffledRecording r;
  r.clouds.source = source;
  r.clouds.rate_hz = c3d.point_rate_hz;
  r.clouds.declared_points = c3d.point_count;
  r.labels = c3d.labels;
  r.samples_of_slot.assign(c3d.point_count, 0);
  std::mt19937_64 rng(seed);
  std::vector<int> order;
  for (int f = 0; f < c3d.frame_count; ++f) {
    order.clear();
    for (int i = 0; i < c3d.point_count; ++i)
      if (c3d.IsValid(f, i)) order.push_back(i);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<Eigen::Vector3d> cloud;
    std::vector<int> slots;
    for (int i : order) {
      cloud.push_back(c3d.PositionMetres(f, i));
      slots.push_back(i);
      ++r.samples_of_slot[i];
    }
    r.clouds.frames.push_back(std::move(cloud));
    r.slot.push_back(std::move(slots));
  }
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

}  // namespace
}  // namespace mocap::calibrator
