// The calibrator's input and the labelled form it turns it into.
//
// A PointCloudSequence is what a C3D file or the live `markers` topic gives: per frame an
// unordered, unlabelled set of 3D points in metres. The order of points within a frame carries no
// identity (evaluations shuffle it). Marker labelling (marker_labelling.h) turns it into a
// LabelledSequence: one trajectory per physical marker, NaN where the marker was not seen.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace mocap::calibrator {

struct PointCloudSequence {
  // Where the frames came from, for messages ("gym1.c3d").
  std::string source;
  // Frames per second.
  double rate_hz = 120.0;
  // frames[f] is the point cloud of frame f, metres, in no particular order.
  std::vector<std::vector<Eigen::Vector3d>> frames;
  // Number of point slots the source declared (C3D POINT:USED); 0 when unknown. Only used to
  // warn that some slot never held a marker.
  int declared_points = 0;

  int frame_count() const { return static_cast<int>(frames.size()); }
};

inline Eigen::Vector3d MissingPoint() {
  return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
}
inline bool IsPresent(const Eigen::Vector3d& p) { return !std::isnan(p.x()); }

// Marker trajectories over a whole sequence: positions[m][f] is marker m in frame f (metres), or
// MissingPoint() when it was not seen.
struct LabelledSequence {
  double rate_hz = 120.0;
  int frame_count = 0;
  std::vector<std::vector<Eigen::Vector3d>> positions;

  int marker_count() const { return static_cast<int>(positions.size()); }
  bool present(int marker, int frame) const { return IsPresent(positions[marker][frame]); }
};

}  // namespace mocap::calibrator
