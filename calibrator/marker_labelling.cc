#include "calibrator/marker_labelling.h"

#include "calibrator/fragment_joining.h"
#include "calibrator/fragment_tracking.h"
#include "calibrator/swap_cutting.h"

#include <algorithm>

namespace mocap::calibrator {

namespace {

double RateHz(const PointCloudSequence& clouds) {
  return clouds.rate_hz > 0 ? clouds.rate_hz : 120.0;
}

}  // namespace

size_t MaxFragments(int frames, double rate_hz) {
  // A take's markers break into fragments at every dropout, so their number grows with the take
  // (the studio's 41-marker gym motion: about 28 kept per second); the joining's statistics table
  // grows with its square (32 bytes a pair: 3000 fragments 288 MB), which bounds pathological
  // input (thousands of long ghost tracks).
  constexpr double kPerSecond = 75;
  constexpr size_t kFewest = 1500, kMost = 3000;
  const double per_take = kPerSecond * frames / rate_hz;
  return std::clamp(static_cast<size_t>(per_take), kFewest, kMost);
}

Result<LabelledSequence> LabelMarkers(const PointCloudSequence& clouds,
                                      const MarkerLabellingOptions& options,
                                      MarkerLabellingSummary* summary) {
  MarkerLabellingSummary local;
  MarkerLabellingSummary& s = summary ? *summary : local;
  s = MarkerLabellingSummary{};
  s.frames = clouds.frame_count();
  if (s.frames < options.min_fragment_frames * 2)
    return FailedPrecondition(clouds.source + ": " + std::to_string(s.frames) +
                              " frames are too few for skeleton calibration (need at least " +
                              std::to_string(options.min_fragment_frames * 2) + ")");
  for (const auto& frame : clouds.frames) {
    s.points += static_cast<long long>(frame.size());
    s.empty_frames += frame.empty();
    s.max_points_per_frame = std::max(s.max_points_per_frame, static_cast<int>(frame.size()));
  }
  std::vector<Fragment> all = TrackFragments(clouds, options, &s);
  s.swap_cuts = CutAtSwaps(&all, s.frames, options);
  s.fragments = static_cast<int>(all.size());
  std::vector<Fragment> kept;
  for (Fragment& f : all) {
    int seen = 0;
    for (const auto& p : f.positions) seen += IsPresent(p);
    if (seen >= options.min_fragment_frames) kept.push_back(std::move(f));
  }
  s.short_fragments = s.fragments - static_cast<int>(kept.size());
  const size_t max_fragments = MaxFragments(s.frames, RateHz(clouds));
  if (kept.size() > max_fragments) {
    std::sort(kept.begin(), kept.end(), [](const Fragment& a, const Fragment& b) {
      return a.positions.size() > b.positions.size();
    });
    s.warnings.push_back(clouds.source + ": " + std::to_string(kept.size()) +
                         " track fragments; only the longest " + std::to_string(max_fragments) +
                         " were considered (very noisy input?)");
    kept.resize(max_fragments);
  }
  LabelledSequence labelled =
      JoinFragments(std::move(kept), s.frames, RateHz(clouds), options, &s);
  labelled.rate_hz = clouds.rate_hz;
  if (labelled.marker_count() == 0)
    return FailedPrecondition(clouds.source + ": no marker was tracked over " +
                              std::to_string(static_cast<int>(options.min_coverage * 100)) +
                              "% of the frames");
  if (clouds.declared_points > labelled.marker_count())
    s.warnings.push_back(clouds.source + ": the file declares " +
                         std::to_string(clouds.declared_points) + " points but only " +
                         std::to_string(labelled.marker_count()) +
                         " markers were tracked (a marker never or rarely seen?)");
  return labelled;
}

}  // namespace mocap::calibrator
