// A C3D file's frames as the bus sees 3D markers: each frame a mocap.v1.MarkerFrame of the valid
// points only, in metres, without labels, in a new random order every frame — what a
// reconstructor emits, so that a tracker fed from a file cannot lean on a point's slot (in a C3D
// file the slot is an identity). `mocap-c3d play` publishes these on `markers`.
//
//   C3dMarkerFrames frames(file, {.shuffle = true, .seed = 7});
//   v1::MarkerFrame message;
//   frames.Fill(f, /*frame_number=*/f, WallTimeNs(), &message);
//   frames.slots()[k];   // the POINT index of message.markers(k)
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "mocap/v1/markers.pb.h"
#include "services/formats/c3d.h"

namespace mocap::formats {

class C3dMarkerFrames {
 public:
  struct Options {
    // Shuffle the points of every frame anew; off: valid points in POINT order (what the
    // tracker's batch mode feeds, for comparing live with batch).
    bool shuffle = true;
    // Seed of the shuffle; the same seed gives the same orders.
    uint64_t seed = 1;
  };

  // `file` must outlive this object.
  C3dMarkerFrames(const C3dFile& file, Options options);

  // Fills `out` (reusing its storage) with frame `frame` (0-based) of the file: every valid
  // point converted to metres, residual in metres (0 when the file has none), the cameras of
  // its camera mask, no label. The header gets `frame_number` and `capture_time_ns`; the
  // publisher stamps sequence, stage and source.
  void Fill(int frame, int64_t frame_number, int64_t capture_time_ns, v1::MarkerFrame* out);

  // POINT index of each marker of the last filled frame, in message order.
  const std::vector<int>& slots() const { return slots_; }

 private:
  const C3dFile& file_;
  Options options_;
  std::mt19937_64 random_;
  std::vector<int> slots_;
};

}  // namespace mocap::formats
