// The C3D reader: header, parameter section, then the data section, each bounded by the bytes
// that are really there. Every decision that departs from the file's own claims leaves a warning.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "services/formats/c3d.h"
#include "services/formats/c3d_internal.h"

namespace mocap::formats {
namespace {

using internal::C3dCodec;

constexpr size_t kBlock = 512;

// Header block fields (1-based word numbers of the specification).
struct C3dHeader {
  int parameter_block = 0;   // byte 1
  uint32_t points = 0;       // word 2
  uint32_t analog_words = 0; // word 3: analog measurements per 3D frame
  uint32_t first_frame = 0;  // word 4
  uint32_t last_frame = 0;   // word 5
  uint32_t max_gap = 0;      // word 6
  float scale = 0;           // words 7-8
  uint32_t data_start = 0;   // word 9
  uint32_t analog_per_frame = 0;  // word 10
  float rate = 0;            // words 11-12
};

C3dHeader ReadHeader(std::span<const uint8_t> b, const C3dCodec& codec) {
  C3dHeader h;
  h.parameter_block = b[0];
  h.points = codec.U16(&b[2]);
  h.analog_words = codec.U16(&b[4]);
  h.first_frame = codec.U16(&b[6]);
  h.last_frame = codec.U16(&b[8]);
  h.max_gap = codec.U16(&b[10]);
  h.scale = codec.F32(&b[12]);
  h.data_start = codec.U16(&b[16]);
  h.analog_per_frame = codec.U16(&b[18]);
  h.rate = codec.F32(&b[20]);
  return h;
}

// Reads the typed fields out of the parameter groups, with the header as fallback.
class FieldReader {
 public:
  FieldReader(const C3dFile& file, const std::string& source, std::vector<std::string>* warnings)
      : file_(file), source_(source), warnings_(warnings) {}

  const C3dParameter* Find(std::string_view group, std::string_view name) const {
    return file_.FindParameter(group, name);
  }
  std::optional<double> Number(std::string_view group, std::string_view name) const {
    const C3dParameter* p = Find(group, name);
    if (!p || p->type == C3dType::kChar) return std::nullopt;
    const auto values = p->Numbers();
    if (values.empty() || !std::isfinite(values[0])) return std::nullopt;
    return values[0];
  }
  std::optional<uint32_t> Count(std::string_view group, std::string_view name) const {
    const C3dParameter* p = Find(group, name);
    if (!p || p->type == C3dType::kChar) return std::nullopt;
    const auto values = p->Unsigned16s();
    if (values.empty()) return std::nullopt;
    return values[0];
  }
  // LABELS, LABELS2, LABELS3 ... concatenated, cut or padded (with a warning) to `count`.
  std::vector<std::string> Strings(std::string_view group, const std::string& name, size_t count) const {
    std::vector<std::string> all;
    for (int part = 1; part < 1000; ++part) {
      const std::string key = part == 1 ? name : name + std::to_string(part);
      const C3dParameter* p = Find(group, key);
      if (!p) break;
      const auto strings = p->Strings();
      all.insert(all.end(), strings.begin(), strings.end());
    }
    if (all.size() < count && count > 0 && !all.empty() && name == "LABELS")
      Warn(std::string(group) + ":" + name + " has " + std::to_string(all.size()) + " entries for " +
           std::to_string(count) + "; the rest are blank");
    all.resize(count);
    return all;
  }
  void Warn(const std::string& message) const { warnings_->push_back(source_ + ": " + message); }

 private:
  const C3dFile& file_;
  const std::string& source_;
  std::vector<std::string>* warnings_;
};

// The numbers of frames the file claims: from the parameters (POINT:FRAMES, TRIAL:*,
// POINT:LONG_FRAMES) and from the header's first and last frame.
struct FrameClaims {
  int64_t parameters = 0;  // the preferred claim
  int64_t header = 0;
  bool header_saturated = false;   // a 16-bit header frame number at 65535 says nothing
  std::optional<int64_t> trial_first;  // TRIAL:ACTUAL_START_FIELD (32-bit)
};

FrameClaims ClaimedFrames(const C3dHeader& h, const FieldReader& fields) {
  FrameClaims claims;
  claims.header = h.last_frame >= h.first_frame ? int64_t{h.last_frame} - h.first_frame + 1 : 0;
  int64_t frames = claims.header;
  if (auto f = fields.Count("POINT", "FRAMES"); f && *f > 0) frames = *f;
  // Past 65535 frames the 16-bit fields saturate; TRIAL holds 32-bit start and end fields.
  const C3dParameter* start = fields.Find("TRIAL", "ACTUAL_START_FIELD");
  const C3dParameter* end = fields.Find("TRIAL", "ACTUAL_END_FIELD");
  if (start && end && start->type == C3dType::kInt16 && end->type == C3dType::kInt16) {
    const auto s = start->Unsigned16s(), e = end->Unsigned16s();
    if (s.size() >= 2 && e.size() >= 2) {
      const int64_t first = s[0] | (int64_t{s[1]} << 16), last = e[0] | (int64_t{e[1]} << 16);
      if (last >= first && last - first + 1 > frames && frames >= 65535) frames = last - first + 1;
      claims.trial_first = first;
    }
  }
  if (auto f = fields.Number("POINT", "LONG_FRAMES"); f && *f > frames && *f < 4.0e9)
    frames = static_cast<int64_t>(*f);
  claims.parameters = frames;
  claims.header_saturated = h.first_frame == 65535 || h.last_frame == 65535;
  return claims;
}

void ReadPointFields(const C3dHeader& h, const FieldReader& fields, C3dFile* file) {
  const uint32_t used = fields.Count("POINT", "USED").value_or(h.points);
  if (used != h.points)
    fields.Warn("header says " + std::to_string(h.points) + " points, POINT:USED " +
                std::to_string(used) + "; POINT:USED is used");
  file->point_count = static_cast<int>(used);
  const double scale = fields.Number("POINT", "SCALE").value_or(h.scale);
  // The sign of the header's scale says how the data is stored.
  const double sign_source = h.scale != 0 && std::isfinite(h.scale) ? h.scale : scale;
  file->storage = sign_source < 0 ? C3dStorage::kFloat : C3dStorage::kInteger;
  file->point_scale = std::isfinite(scale) ? std::fabs(scale) : 0.0;
  if (file->point_scale == 0 && file->storage == C3dStorage::kInteger) {
    fields.Warn("POINT:SCALE is 0 for integer data; 1 is used");
    file->point_scale = 1.0;
  }
  const double rate = fields.Number("POINT", "RATE").value_or(h.rate);
  file->point_rate_hz = std::isfinite(rate) && rate > 0 ? rate : (std::isfinite(h.rate) ? h.rate : 0);
  file->first_frame = static_cast<int>(h.first_frame);
  file->max_interpolation_gap = static_cast<int>(h.max_gap);
  file->labels = fields.Strings("POINT", "LABELS", used);
  file->descriptions = fields.Strings("POINT", "DESCRIPTIONS", used);
  if (const C3dParameter* units = fields.Find("POINT", "UNITS")) {
    const auto strings = units->Strings();
    if (!strings.empty() && !strings[0].empty()) file->units = strings[0];
  }
  if (file->units != "mm" && file->units != "m" && file->units != "cm")
    fields.Warn("POINT:UNITS '" + file->units + "' is not mm, cm or m; coordinates are taken as mm");
}

// Channel metadata; `analog_words` (header word 3) fixes the layout of the data section.
void ReadAnalogFields(const C3dHeader& h, const FieldReader& fields, C3dFile* file) {
  C3dAnalog& a = file->analog;
  const uint32_t channels = fields.Count("ANALOG", "USED").value_or(0);
  if (channels == 0 || h.analog_words == 0) {
    if (h.analog_words > 0)
      fields.Warn("header holds " + std::to_string(h.analog_words) +
                  " analog values per frame but ANALOG:USED is 0; they are skipped");
    return;
  }
  if (h.analog_words % channels != 0) {
    fields.Warn("header word 3 (" + std::to_string(h.analog_words) +
                " analog values per frame) is not a multiple of ANALOG:USED (" +
                std::to_string(channels) + "); the analog data is skipped");
    return;
  }
  a.samples_per_frame = static_cast<int>(h.analog_words / channels);
  a.rate_hz = fields.Number("ANALOG", "RATE").value_or(file->point_rate_hz * a.samples_per_frame);
  a.labels = fields.Strings("ANALOG", "LABELS", channels);
  a.descriptions = fields.Strings("ANALOG", "DESCRIPTIONS", channels);
  a.units = fields.Strings("ANALOG", "UNITS", channels);
  if (const C3dParameter* format = fields.Find("ANALOG", "FORMAT")) {
    const auto s = format->Strings();
    a.unsigned_samples = !s.empty() && internal::EqualsIgnoreCase(s[0], "UNSIGNED");
  }
  a.gen_scale = fields.Number("ANALOG", "GEN_SCALE").value_or(1.0);
  a.scale.assign(channels, 1.0);
  a.offset.assign(channels, 0.0);
  if (const C3dParameter* scale = fields.Find("ANALOG", "SCALE")) {
    const auto v = scale->Numbers();
    std::copy_n(v.begin(), std::min<size_t>(v.size(), channels), a.scale.begin());
    if (v.size() < channels) fields.Warn("ANALOG:SCALE has fewer entries than channels; 1 for the rest");
  }
  if (const C3dParameter* offset = fields.Find("ANALOG", "OFFSET")) {
    std::vector<double> v;
    if (offset->type == C3dType::kInt16 && a.unsigned_samples) {
      for (uint32_t u : offset->Unsigned16s()) v.push_back(u);
    } else {
      v = offset->Numbers();
    }
    std::copy_n(v.begin(), std::min<size_t>(v.size(), channels), a.offset.begin());
    if (v.size() < channels) fields.Warn("ANALOG:OFFSET has fewer entries than channels; 0 for the rest");
  }
}

void ReadEvents(const FieldReader& fields, C3dFile* file) {
  const C3dParameter* times = fields.Find("EVENT", "TIMES");
  if (!times) return;
  const auto t = times->Numbers();
  const size_t n = t.size() / 2;
  const auto labels = fields.Strings("EVENT", "LABELS", n);
  const auto contexts = fields.Strings("EVENT", "CONTEXTS", n);
  for (size_t i = 0; i < n; ++i)  // TIMES is [2, n]: minutes, seconds
    file->events.push_back({contexts[i], labels[i], t[2 * i] * 60.0 + t[2 * i + 1]});
}

// Decodes one 3D sample; `words` is 4 int16 or 4 float32 values in the file's encoding.
inline C3dPoint DecodePoint(const uint8_t* p, const C3dCodec& codec, C3dStorage storage, double scale) {
  C3dPoint point;
  int32_t residual_word;
  if (storage == C3dStorage::kInteger) {
    point.x = codec.I16(p) * scale;
    point.y = codec.I16(p + 2) * scale;
    point.z = codec.I16(p + 4) * scale;
    residual_word = codec.I16(p + 6);
  } else {
    const float x = codec.F32(p), y = codec.F32(p + 4), z = codec.F32(p + 8), r = codec.F32(p + 12);
    point.x = x;
    point.y = y;
    point.z = z;
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !std::isfinite(r) || r < 0) {
      residual_word = -1;
    } else {
      residual_word = static_cast<int32_t>(std::min(r, 65535.0f));
    }
  }
  if (residual_word < 0) return point;  // invalid: residual -1, mask 0
  const uint8_t residual_byte = static_cast<uint8_t>(residual_word & 0xff);
  point.camera_mask = static_cast<uint8_t>((residual_word >> 8) & 0xff);
  point.residual = static_cast<float>(residual_byte * scale);
  // A sample exactly at the origin is a writer's mark of a missing point whatever its residual
  // word: some (Plug-in Gait files rewritten by BTK) store every unrecorded marker and virtual
  // point as (0, 0, 0) with a nonzero residual. No marker of a real capture sits on the
  // origin to the last bit of all three coordinates.
  point.valid = !(point.x == 0 && point.y == 0 && point.z == 0);
  return point;
}

// Chooses the first byte of the data section: the header's pointer, else POINT:DATA_START.
Result<size_t> DataOffset(const C3dHeader& h, const FieldReader& fields, size_t parameter_offset,
                          size_t file_size, const std::string& source) {
  const uint32_t from_parameter = fields.Count("POINT", "DATA_START").value_or(0);
  auto usable = [&](uint32_t block) {
    return block > 0 && (block - 1) * kBlock != parameter_offset && (block - 1) * kBlock <= file_size;
  };
  if (usable(h.data_start)) {
    if (from_parameter != 0 && from_parameter != h.data_start)
      fields.Warn("header data start block " + std::to_string(h.data_start) + " and POINT:DATA_START " +
                  std::to_string(from_parameter) + " differ; the header is used");
    return (h.data_start - 1) * kBlock;
  }
  if (usable(from_parameter)) {
    fields.Warn("header data start block " + std::to_string(h.data_start) +
                " is unusable; POINT:DATA_START " + std::to_string(from_parameter) + " is used");
    return (from_parameter - 1) * kBlock;
  }
  return DataLoss(source + ": no usable data start (header word 9 = " + std::to_string(h.data_start) +
                  ", POINT:DATA_START = " + std::to_string(from_parameter) + ", file of " +
                  std::to_string(file_size) + " bytes)");
}

Status ReadData(std::span<const uint8_t> bytes, size_t data_offset, const C3dHeader& h,
                const C3dCodec& codec, const C3dReadOptions& options, const FrameClaims& claims,
                C3dFile* file) {
  const std::string& source = options.source_name;
  const size_t word = file->storage == C3dStorage::kFloat ? 4 : 2;
  const size_t point_bytes = 4 * word * static_cast<size_t>(file->point_count);
  const size_t frame_bytes = point_bytes + word * h.analog_words;
  const size_t available_bytes = bytes.size() > data_offset ? bytes.size() - data_offset : 0;
  auto fits = [&](int64_t n) { return static_cast<uint64_t>(n) * frame_bytes <= available_bytes; };
  int64_t frames = claims.parameters;
  if (claims.header != frames && claims.header > 0 && !claims.header_saturated) {
    const std::string range = "header frames " + std::to_string(h.first_frame) + "-" +
                              std::to_string(h.last_frame) + " (" + std::to_string(claims.header) + ")";
    if (!fits(frames) && fits(claims.header)) {
      // PhoeniX Dance.c3d: POINT:FRAMES is one more than the frames written.
      file->warnings.push_back(source + ": POINT:FRAMES (" + std::to_string(frames) +
                               ") does not fit the data section; the " + range + " does and is used");
      frames = claims.header;
    } else {
      file->warnings.push_back(source + ": " + range + " disagree with POINT:FRAMES (" +
                               std::to_string(frames) + "); POINT:FRAMES is used");
    }
  }
  if (frame_bytes > 0 && !fits(frames)) {
    const int64_t complete = static_cast<int64_t>(available_bytes / frame_bytes);
    const std::string message =
        "data section at byte " + std::to_string(data_offset) + " holds " + std::to_string(complete) +
        " complete frames of " + std::to_string(frame_bytes) + " bytes, the file claims " +
        std::to_string(frames) + " (the file ends at byte " + std::to_string(bytes.size()) + ")";
    if (!options.allow_truncated_data) return DataLoss(source + ": truncated: " + message);
    file->warnings.push_back(source + ": " + message + "; the complete frames are kept");
    frames = complete;
  }
  if (frames > std::numeric_limits<int>::max()) return DataLoss(source + ": too many frames");
  file->frame_count = static_cast<int>(frames);
  file->points.resize(static_cast<size_t>(frames) * file->point_count);
  C3dAnalog& analog = file->analog;
  const bool keep_analog = options.read_analog && analog.channel_count() > 0;
  if (keep_analog) analog.raw.resize(static_cast<size_t>(frames) * h.analog_words);
  const double scale = file->point_scale;
  for (int64_t f = 0; f < frames; ++f) {
    const uint8_t* frame = bytes.data() + data_offset + f * frame_bytes;
    C3dPoint* out = file->points.data() + f * file->point_count;
    for (int i = 0; i < file->point_count; ++i)
      out[i] = DecodePoint(frame + 4 * word * i, codec, file->storage, scale);
    if (!keep_analog) continue;
    const uint8_t* a = frame + point_bytes;
    float* raw = analog.raw.data() + f * h.analog_words;
    if (file->storage == C3dStorage::kFloat) {
      for (uint32_t k = 0; k < h.analog_words; ++k) raw[k] = codec.F32(a + 4 * k);
    } else if (analog.unsigned_samples) {
      for (uint32_t k = 0; k < h.analog_words; ++k) raw[k] = codec.U16(a + 2 * k);
    } else {
      for (uint32_t k = 0; k < h.analog_words; ++k) raw[k] = codec.I16(a + 2 * k);
    }
  }
  if (!options.read_analog) analog = C3dAnalog{};
  return Status::Ok();
}

}  // namespace

Result<C3dFile> ParseC3d(std::span<const uint8_t> bytes, const C3dReadOptions& options) {
  const std::string& source = options.source_name;
  if (bytes.size() < kBlock)
    return DataLoss(source + ": " + std::to_string(bytes.size()) +
                    " bytes; a C3D file starts with a 512-byte header block");
  const size_t parameter_block = bytes[0];
  if (parameter_block == 0)
    return DataLoss(source + ": byte 1 of the header (first block of the parameter section) is 0");
  const size_t parameter_offset = (parameter_block - 1) * kBlock;
  if (parameter_offset + 4 > bytes.size())
    return DataLoss(source + ": the parameter section at block " + std::to_string(parameter_block) +
                    " (byte " + std::to_string(parameter_offset) + ") lies past the end of the file (" +
                    std::to_string(bytes.size()) + " bytes)");
  const uint8_t processor = bytes[parameter_offset + 3];
  if (processor < 84 || processor > 86)
    return DataLoss(source + ": processor type " + std::to_string(processor) + " at byte " +
                    std::to_string(parameter_offset + 3) +
                    " is not 84 (Intel), 85 (DEC) or 86 (MIPS/SGI); not a C3D file?");
  C3dFile file;
  file.processor = static_cast<C3dProcessor>(processor);
  const C3dCodec codec(file.processor);
  if (bytes[1] != 0x50)
    file.warnings.push_back(source + ": header byte 2 is " + std::to_string(bytes[1]) +
                            ", not the C3D key 80");
  const C3dHeader header = ReadHeader(bytes, codec);

  internal::ParameterSpan span;
  span.begin = parameter_offset + 4;
  const size_t declared_blocks = std::max<size_t>(bytes[parameter_offset + 2], 1);
  span.declared_end = std::min(bytes.size(), parameter_offset + declared_blocks * kBlock);
  // Records may spill past the declared blocks (BTK parameterOverflow.c3d) but never into data.
  const size_t header_data = header.data_start > 0 ? (header.data_start - 1) * size_t{kBlock} : 0;
  span.end = header_data > parameter_offset ? std::min(header_data, bytes.size()) : bytes.size();
  span.end = std::min(span.end, parameter_offset + 256 * kBlock);
  if (span.end < span.declared_end) span.end = span.declared_end;
  file.groups = internal::ParseParameterRecords(bytes, span, codec, source, &file.warnings);

  const FieldReader fields(file, source, &file.warnings);
  ReadPointFields(header, fields, &file);
  ReadAnalogFields(header, fields, &file);
  ReadEvents(fields, &file);
  const Result<size_t> data_offset = DataOffset(header, fields, parameter_offset, bytes.size(), source);
  if (!data_offset.ok()) return data_offset.status();
  const FrameClaims frames = ClaimedFrames(header, fields);
  if (frames.header_saturated && frames.trial_first && *frames.trial_first <= std::numeric_limits<int>::max())
    file.first_frame = static_cast<int>(*frames.trial_first);
  if (Status s = ReadData(bytes, data_offset.value(), header, codec, options, frames, &file); !s.ok())
    return s;
  return file;
}

Result<C3dFile> ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options) {
  C3dReadOptions named = options;
  named.source_name = path.string();
  // The file is mapped, not copied: a fresh buffer costs more in page faults than the parse.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return NotFound(path.string() + ": cannot open: " + std::strerror(errno));
  struct stat info {};
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    ::close(fd);
    return NotFound(path.string() + ": not a regular file");
  }
  const size_t size = static_cast<size_t>(info.st_size);
  if (size == 0) {
    ::close(fd);
    return ParseC3d({}, named);
  }
  void* mapped = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (mapped == MAP_FAILED) return DataLoss(path.string() + ": cannot map: " + std::strerror(errno));
  Result<C3dFile> file = ParseC3d(std::span<const uint8_t>(static_cast<const uint8_t*>(mapped), size), named);
  ::munmap(mapped, size);
  return file;
}

}  // namespace mocap::formats
