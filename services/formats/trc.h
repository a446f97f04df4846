// TRC: the tab-separated marker-trajectory text file of Motion Analysis that OpenSim reads
// (PathFileType 4, "(X/Y/Z)"), written and read.
//
// The file holds labelled marker positions in its own units, one row per frame, an empty cell for
// a missing marker. The reader matches header keys by name (some files shift a column) and
// accepts CRLF line ends, trailing tabs and short rows. The writer writes what OpenSim's
// TRCFileAdapter expects: five header lines, a blank line, then the rows.
//
//   TrcFile trc = TrcFromC3d(c3d.value());          // same labels, rate, units
//   if (Status s = WriteTrc("walk.trc", trc); !s.ok()) return s;
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "services/base/status.h"
#include "services/formats/c3d.h"

namespace mocap::formats {

struct TrcFile {
  std::string file_name;          // the name written on line 1 (informational)
  double data_rate_hz = 0;        // DataRate
  double camera_rate_hz = 0;      // CameraRate
  std::string units = "mm";       // Units: "mm" or "m"
  double orig_data_rate_hz = 0;   // OrigDataRate
  int orig_data_start_frame = 1;  // OrigDataStartFrame
  int orig_num_frames = 0;        // OrigNumFrames
  std::vector<std::string> labels;
  std::vector<int> frame_numbers;  // the Frame# column, one per frame
  std::vector<double> times_s;     // the Time column, one per frame
  // Frame-major: positions[frame × labels.size() + marker], in `units`; nullopt when missing.
  std::vector<std::optional<Eigen::Vector3d>> positions;

  int frame_count() const { return static_cast<int>(frame_numbers.size()); }
  int marker_count() const { return static_cast<int>(labels.size()); }
  const std::optional<Eigen::Vector3d>& Position(int frame, int marker) const {
    return positions[static_cast<size_t>(frame) * labels.size() + marker];
  }
  // Metres per unit (0.001 for "mm", 0.01 for "cm", 1 for "m").
  double MetresPerUnit() const;
};

// Reads a TRC file; errors name the file and the line.
Result<TrcFile> ReadTrc(const std::filesystem::path& path);
// Parses TRC text; `source` names it in messages.
Result<TrcFile> ParseTrc(std::string_view text, const std::string& source = "trc");

// Writes a TRC file (coordinates with 5 decimals, times with 5; "\n" line ends).
Status WriteTrc(const std::filesystem::path& path, const TrcFile& trc);
// The text WriteTrc writes.
Result<std::string> SerializeTrc(const TrcFile& trc);

// The marker trajectories of a C3D file as TRC: labels, rate, units, frame numbers from
// first_frame, time from 0; invalid samples become empty cells.
TrcFile TrcFromC3d(const C3dFile& c3d);

}  // namespace mocap::formats
