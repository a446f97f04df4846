// TRC text: parsing by key names and tab-separated cells, writing in OpenSim's layout.
#include "services/formats/trc.h"
#include "services/formats/text_file.h"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

namespace mocap::formats {
namespace {

std::vector<std::string_view> SplitTabs(std::string_view line) {
  std::vector<std::string_view> cells;
  size_t start = 0;
  while (true) {
    const size_t tab = line.find('\t', start);
    cells.push_back(line.substr(start, tab == std::string_view::npos ? std::string_view::npos : tab - start));
    if (tab == std::string_view::npos) break;
    start = tab + 1;
  }
  return cells;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> NonEmpty(const std::vector<std::string_view>& cells) {
  std::vector<std::string_view> out;
  for (auto c : cells)
    if (!Trim(c).empty()) out.push_back(Trim(c));
  return out;
}

bool ParseDouble(std::string_view text, double* value) {
  text = Trim(text);
  if (text.empty()) return false;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return error == std::errc() && end == text.data() + text.size();
}

std::string Shortest(double value) {
  char buffer[64];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return error == std::errc() ? std::string(buffer, end) : "0";
}

struct Lines {
  std::vector<std::string_view> lines;
  explicit Lines(std::string_view text) {
    size_t start = 0;
    while (start <= text.size()) {
      const size_t end = text.find('\n', start);
      std::string_view line = text.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      lines.push_back(line);
      if (end == std::string_view::npos) break;
      start = end + 1;
    }
  }
};

}  // namespace

double TrcFile::MetresPerUnit() const {
  if (units == "m") return 1.0;
  if (units == "cm") return 0.01;
  return 0.001;
}

Result<TrcFile> ParseTrc(std::string_view text, const std::string& source) {
  const Lines all(text);
  const auto& lines = all.lines;
  auto at = [&](size_t line) { return source + ": line " + std::to_string(line + 1) + ": "; };
  if (lines.size() < 5) return DataLoss(source + ": " + std::to_string(lines.size()) +
                                        " lines; a TRC file has 5 header lines");
  if (lines[0].rfind("PathFileType", 0) != 0)
    return DataLoss(at(0) + "does not start with PathFileType; not a TRC file");
  TrcFile trc;
  const auto first = NonEmpty(SplitTabs(lines[0]));
  if (first.size() >= 4) trc.file_name = std::string(first[3]);

  // Keys and values paired by position among the non-empty cells.
  const auto keys = NonEmpty(SplitTabs(lines[1]));
  const auto values = NonEmpty(SplitTabs(lines[2]));
  std::map<std::string, std::string, std::less<>> header;
  for (size_t i = 0; i < keys.size() && i < values.size(); ++i) header[std::string(keys[i])] = std::string(values[i]);
  auto number = [&](const char* key, double fallback) {
    double v;
    auto it = header.find(key);
    return it != header.end() && ParseDouble(it->second, &v) ? v : fallback;
  };
  trc.data_rate_hz = number("DataRate", 0);
  trc.camera_rate_hz = number("CameraRate", trc.data_rate_hz);
  trc.orig_data_rate_hz = number("OrigDataRate", trc.data_rate_hz);
  trc.orig_data_start_frame = static_cast<int>(number("OrigDataStartFrame", 1));
  trc.orig_num_frames = static_cast<int>(number("OrigNumFrames", 0));
  if (auto it = header.find("Units"); it != header.end()) trc.units = it->second;
  const double declared_markers = number("NumMarkers", -1);

  const auto names = SplitTabs(lines[3]);
  if (names.size() < 2 || Trim(names[0]) != "Frame#")
    return DataLoss(at(3) + "expected 'Frame#', 'Time' and the marker names");
  for (size_t i = 2; i < names.size(); ++i)
    if (!Trim(names[i]).empty()) trc.labels.emplace_back(Trim(names[i]));
  if (declared_markers >= 0 && static_cast<size_t>(declared_markers) != trc.labels.size())
    return DataLoss(at(3) + std::to_string(trc.labels.size()) + " marker names, NumMarkers says " +
                    std::to_string(static_cast<int>(declared_markers)));

  const size_t markers = trc.labels.size();
  for (size_t l = 5; l < lines.size(); ++l) {
    if (Trim(lines[l]).empty()) continue;
    const auto cells = SplitTabs(lines[l]);
    double frame = 0, time = 0;
    if (!ParseDouble(cells[0], &frame) || cells.size() < 2 || !ParseDouble(cells[1], &time))
      return DataLoss(at(l) + "expected a frame number and a time");
    trc.frame_numbers.push_back(static_cast<int>(frame));
    trc.times_s.push_back(time);
    for (size_t m = 0; m < markers; ++m) {
      const size_t c = 2 + 3 * m;
      auto cell = [&](size_t k) { return c + k < cells.size() ? Trim(cells[c + k]) : std::string_view(); };
      if (cell(0).empty() && cell(1).empty() && cell(2).empty()) {
        trc.positions.emplace_back();
        continue;
      }
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k)
        if (!ParseDouble(cell(k), &p[k]))
          return DataLoss(at(l) + "marker " + trc.labels[m] + ": column " + std::to_string(c + k + 1) + " '" +
                          std::string(cell(k)) + "' is not a number");
      trc.positions.push_back(p);
    }
  }
  return trc;
}

Result<TrcFile> ReadTrc(const std::filesystem::path& path) {
  Result<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseTrc(text.value(), path.string());
}

Result<std::string> SerializeTrc(const TrcFile& trc) {
  const size_t markers = trc.labels.size();
  const size_t frames = trc.frame_numbers.size();
  if (trc.times_s.size() != frames || trc.positions.size() != frames * markers)
    return InvalidArgument("TRC: " + std::to_string(trc.positions.size()) + " positions and " +
                           std::to_string(trc.times_s.size()) + " times for " + std::to_string(frames) +
                           " frames of " + std::to_string(markers) + " markers");
  for (const auto& label : trc.labels)
    if (label.empty() || label.find_first_of("\t\r\n") != std::string::npos)
      return InvalidArgument("TRC: marker label '" + label + "' is empty or holds a tab or line break");
  std::string out;
  out += "PathFileType\t4\t(X/Y/Z)\t" + trc.file_name + "\n";
  out += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out += Shortest(trc.data_rate_hz) + "\t" + Shortest(trc.camera_rate_hz) + "\t" + std::to_string(frames) + "\t" +
         std::to_string(markers) + "\t" + trc.units + "\t" + Shortest(trc.orig_data_rate_hz) + "\t" +
         std::to_string(trc.orig_data_start_frame) + "\t" + std::to_string(trc.orig_num_frames) + "\n";
  out += "Frame#\tTime";
  for (const auto& label : trc.labels) out += "\t" + label + "\t\t";
  out += "\n\t";
  for (size_t m = 1; m <= markers; ++m) {
    const std::string n = std::to_string(m);
    out += "\tX" + n + "\tY" + n + "\tZ" + n;
  }
  out += "\n\n";
  char cell[1024];  // %.5f of the largest double takes 315 characters
  for (size_t f = 0; f < frames; ++f) {
    std::snprintf(cell, sizeof cell, "%d\t%.5f", trc.frame_numbers[f], trc.times_s[f]);
    out += cell;
    for (size_t m = 0; m < markers; ++m) {
      const auto& p = trc.positions[f * markers + m];
      if (!p || !p->allFinite()) {
        out += "\t\t\t";
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        std::snprintf(cell, sizeof cell, "\t%.5f", (*p)[k]);
        out += cell;
      }
    }
    out += "\n";
  }
  return out;
}

Status WriteTrc(const std::filesystem::path& path, const TrcFile& trc) {
  Result<std::string> text = SerializeTrc(trc);
  if (!text.ok()) return text.status().WithContext(path.string());
  return WriteTextFile(path, text.value());
}

TrcFile TrcFromC3d(const C3dFile& c3d) {
  TrcFile trc;
  trc.data_rate_hz = trc.camera_rate_hz = trc.orig_data_rate_hz = c3d.point_rate_hz;
  trc.units = c3d.units;
  trc.orig_data_start_frame = c3d.first_frame;
  trc.orig_num_frames = c3d.frame_count;
  for (int i = 0; i < c3d.point_count; ++i) {
    const std::string& label = static_cast<size_t>(i) < c3d.labels.size() ? c3d.labels[i] : "";
    trc.labels.push_back(label.empty() ? "M" + std::to_string(i + 1) : label);
  }
  for (int f = 0; f < c3d.frame_count; ++f) {
    trc.frame_numbers.push_back(c3d.first_frame + f);
    trc.times_s.push_back(c3d.point_rate_hz > 0 ? f / c3d.point_rate_hz : 0.0);
    for (int i = 0; i < c3d.point_count; ++i) {
      const C3dPoint& p = c3d.Point(f, i);
      if (p.valid) trc.positions.emplace_back(Eigen::Vector3d(p.x, p.y, p.z));
      else trc.positions.emplace_back();
    }
  }
  return trc;
}

}  // namespace mocap::formats
