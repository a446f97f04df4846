// The C3D writer: the typed fields of a C3dFile are written into the parameters they own, the
// other parameters are kept as they are, and header, parameters and data are laid out in blocks.
#include <algorithm>
#include <cmath>
#include <fstream>

#include "services/formats/c3d.h"
#include "services/formats/c3d_internal.h"

namespace mocap::formats {
namespace {

using internal::C3dCodec;

constexpr size_t kBlock = 512;
constexpr size_t kMaxEntriesPerParameter = 255;  // a dimension is one byte

// Writes `values` as NAME, NAME2, NAME3 ... of at most 255 entries each, and removes stale parts.
void SetStringParts(C3dGroup& group, const std::string& name, const std::vector<std::string>& values) {
  const size_t parts = std::max<size_t>(1, (values.size() + kMaxEntriesPerParameter - 1) / kMaxEntriesPerParameter);
  for (size_t part = 0; part < parts; ++part) {
    const size_t begin = part * kMaxEntriesPerParameter;
    const size_t end = std::min(values.size(), begin + kMaxEntriesPerParameter);
    const std::vector<std::string> chunk(values.begin() + static_cast<std::ptrdiff_t>(begin),
                                         values.begin() + static_cast<std::ptrdiff_t>(end));
    group.Set(MakeStringsParameter(part == 0 ? name : name + std::to_string(part + 1), chunk, 1));
  }
  for (size_t part = parts + 1; group.Find(name + std::to_string(part)); ++part)
    group.Erase(name + std::to_string(part));
}

std::vector<std::string> Padded(std::vector<std::string> values, size_t count) {
  values.resize(count);
  return values;
}

Status Validate(const C3dFile& file, C3dStorage storage, double scale) {
  if (file.point_count < 0 || file.point_count > 65535)
    return InvalidArgument("C3D: point_count " + std::to_string(file.point_count) + " is outside 0-65535");
  if (file.frame_count < 0) return InvalidArgument("C3D: negative frame_count");
  if (file.points.size() != static_cast<size_t>(file.frame_count) * file.point_count)
    return InvalidArgument("C3D: " + std::to_string(file.points.size()) + " points for " +
                           std::to_string(file.frame_count) + " frames of " +
                           std::to_string(file.point_count) + " points");
  if (file.labels.size() > static_cast<size_t>(file.point_count))
    return InvalidArgument("C3D: more labels than points");
  if (!(scale > 0) || !std::isfinite(scale))
    return InvalidArgument("C3D: point_scale must be positive and finite, not " + std::to_string(scale));
  if (!(file.point_rate_hz >= 0) || !std::isfinite(file.point_rate_hz))
    return InvalidArgument("C3D: point_rate_hz must be finite and not negative");
  if (file.first_frame < 0) return InvalidArgument("C3D: negative first_frame");
  const C3dAnalog& a = file.analog;
  const size_t channels = a.labels.size();
  if (channels > kMaxEntriesPerParameter)
    return InvalidArgument("C3D: at most 255 analog channels can be written, not " + std::to_string(channels));
  if (channels > 0) {
    if (a.samples_per_frame <= 0) return InvalidArgument("C3D: analog channels with samples_per_frame 0");
    if (a.raw.size() != static_cast<size_t>(file.frame_count) * a.samples_per_frame * channels)
      return InvalidArgument("C3D: analog.raw holds " + std::to_string(a.raw.size()) + " values for " +
                             std::to_string(file.frame_count) + " frames × " +
                             std::to_string(a.samples_per_frame) + " samples × " +
                             std::to_string(channels) + " channels");
    if (a.scale.size() != channels || a.offset.size() != channels)
      return InvalidArgument("C3D: analog scale and offset need one entry per channel");
    if (static_cast<uint64_t>(a.samples_per_frame) * channels > 65535)
      return InvalidArgument("C3D: more than 65535 analog values per frame");
  }
  for (int f = 0; f < file.frame_count; ++f) {
    for (int i = 0; i < file.point_count; ++i) {
      const C3dPoint& p = file.Point(f, i);
      if (!p.valid) continue;
      const std::string where = "C3D: frame " + std::to_string(f) + ", point " + std::to_string(i) +
                                (static_cast<size_t>(i) < file.labels.size() ? " (" + file.labels[i] + ")" : "");
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        return InvalidArgument(where + " is valid but not finite");
      if (storage == C3dStorage::kInteger &&
          std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)}) / scale > 32767.0)
        return InvalidArgument(where + " does not fit int16 with POINT:SCALE " + std::to_string(scale) +
                               "; use float storage or a larger scale");
    }
  }
  return Status::Ok();
}

// Analog offsets are int16 by the specification; a float is kept only for non-integral values.
C3dParameter OffsetParameter(const C3dAnalog& a) {
  bool integral = true;
  for (double o : a.offset)
    integral = integral && o == std::round(o) && o >= (a.unsigned_samples ? 0 : -32768) &&
               o <= (a.unsigned_samples ? 65535 : 32767);
  if (!integral) return MakeFloatParameter("OFFSET", a.offset, {static_cast<int>(a.offset.size())});
  std::vector<int> values(a.offset.begin(), a.offset.end());
  return MakeInt16Parameter("OFFSET", values, {static_cast<int>(values.size())});
}

// The groups as written: the file's own, with the parameters the typed fields own replaced.
std::vector<C3dGroup> OwnedGroups(const C3dFile& file, C3dStorage storage, double scale, int data_start) {
  C3dFile copy;
  copy.groups = file.groups;
  C3dGroup& point = copy.Group("POINT");
  point.Set(MakeInt16Parameter("USED", {file.point_count}));
  point.Set(MakeFloatParameter("SCALE", {storage == C3dStorage::kFloat ? -scale : scale}));
  point.Set(MakeFloatParameter("RATE", {file.point_rate_hz}));
  point.Set(MakeInt16Parameter("DATA_START", {data_start}));
  point.Set(MakeInt16Parameter("FRAMES", {std::min(file.frame_count, 65535)}));
  point.Set(MakeStringParameter("UNITS", file.units));
  SetStringParts(point, "LABELS", Padded(file.labels, file.point_count));
  SetStringParts(point, "DESCRIPTIONS", Padded(file.descriptions, file.point_count));

  const C3dAnalog& a = file.analog;
  const int channels = a.channel_count();
  C3dGroup& analog = copy.Group("ANALOG");
  analog.Set(MakeInt16Parameter("USED", {channels}));
  analog.Set(MakeFloatParameter("RATE", {channels > 0 ? a.rate_hz : 0.0}));
  analog.Set(MakeFloatParameter("GEN_SCALE", {a.gen_scale}));
  analog.Set(MakeFloatParameter("SCALE", a.scale, {static_cast<int>(a.scale.size())}));
  analog.Set(OffsetParameter(a));
  SetStringParts(analog, "LABELS", a.labels);
  SetStringParts(analog, "DESCRIPTIONS", Padded(a.descriptions, channels));
  SetStringParts(analog, "UNITS", Padded(a.units, channels));
  if (a.unsigned_samples || analog.Find("FORMAT"))
    analog.Set(MakeStringParameter("FORMAT", a.unsigned_samples ? "UNSIGNED" : "SIGNED"));

  // 32-bit first and last frame numbers: needed past 65535 frames, kept current when present.
  C3dGroup* trial = copy.FindGroup("TRIAL");
  const int64_t first = file.first_frame, last = int64_t{file.first_frame} + file.frame_count - 1;
  if (file.frame_count > 65535 || last >= 65535 || (trial && trial->Find("ACTUAL_START_FIELD"))) {
    C3dGroup& t = copy.Group("TRIAL");
    auto split = [](int64_t v) {
      const uint32_t u = static_cast<uint32_t>(std::max<int64_t>(v, 0));
      return std::vector<int>{static_cast<int>(u & 0xffff), static_cast<int>(u >> 16)};
    };
    t.Set(MakeInt16Parameter("ACTUAL_START_FIELD", split(first), {2}));
    t.Set(MakeInt16Parameter("ACTUAL_END_FIELD", split(last), {2}));
  }
  return copy.groups;
}

void WriteHeader(const C3dFile& file, const C3dCodec& codec, C3dStorage storage, double scale,
                 int data_start, uint8_t* h) {
  const C3dAnalog& a = file.analog;
  const int analog_words = a.channel_count() * (a.channel_count() > 0 ? a.samples_per_frame : 0);
  const int64_t last = int64_t{file.first_frame} + file.frame_count - 1;
  h[0] = 2;
  h[1] = 0x50;
  codec.PutU16(h + 2, static_cast<uint16_t>(file.point_count));
  codec.PutU16(h + 4, static_cast<uint16_t>(analog_words));
  codec.PutU16(h + 6, static_cast<uint16_t>(std::min(file.first_frame, 65535)));
  codec.PutU16(h + 8, static_cast<uint16_t>(std::clamp<int64_t>(last, 0, 65535)));
  codec.PutU16(h + 10, static_cast<uint16_t>(std::clamp(file.max_interpolation_gap, 0, 65535)));
  codec.PutF32(h + 12, static_cast<float>(storage == C3dStorage::kFloat ? -scale : scale));
  codec.PutU16(h + 16, static_cast<uint16_t>(data_start));
  codec.PutU16(h + 18, static_cast<uint16_t>(a.channel_count() > 0 ? a.samples_per_frame : 0));
  codec.PutF32(h + 20, static_cast<float>(file.point_rate_hz));
}

// Rounds into [low, high]; clamping first keeps lround defined for any finite value.
long RoundClamped(double v, double low, double high) {
  if (std::isnan(v)) return 0;
  return std::lround(std::clamp(v, low, high));
}

int16_t ToInt16(double v) { return static_cast<int16_t>(std::isfinite(v) ? RoundClamped(v, -32768, 32767) : 0); }

void WriteData(const C3dFile& file, const C3dCodec& codec, C3dStorage storage, double scale, uint8_t* out) {
  const C3dAnalog& a = file.analog;
  const size_t analog_words = static_cast<size_t>(a.channel_count()) *
                              (a.channel_count() > 0 ? a.samples_per_frame : 0);
  for (int f = 0; f < file.frame_count; ++f) {
    for (int i = 0; i < file.point_count; ++i) {
      const C3dPoint& p = file.Point(f, i);
      // An infinite residual (a huge POINT:SCALE) saturates at 255, as it reads back.
      const int residual_byte = static_cast<int>(RoundClamped(std::max(0.0f, p.residual) / scale, 0, 255));
      // An int16 word holds 7 camera bits (the 8th is the sign); a float word holds all 8.
      const int mask = storage == C3dStorage::kInteger ? p.camera_mask & 0x7f : p.camera_mask;
      const int residual_word = p.valid ? (mask << 8) | residual_byte : -1;
      if (storage == C3dStorage::kInteger) {
        codec.PutI16(out, ToInt16(p.x / scale));
        codec.PutI16(out + 2, ToInt16(p.y / scale));
        codec.PutI16(out + 4, ToInt16(p.z / scale));
        codec.PutI16(out + 6, static_cast<int16_t>(residual_word));
        out += 8;
      } else {
        auto finite = [](double v) { return std::isfinite(v) ? static_cast<float>(v) : 0.0f; };
        codec.PutF32(out, finite(p.x));
        codec.PutF32(out + 4, finite(p.y));
        codec.PutF32(out + 8, finite(p.z));
        codec.PutF32(out + 12, static_cast<float>(residual_word));
        out += 16;
      }
    }
    const float* raw = a.raw.data() + static_cast<size_t>(f) * analog_words;
    for (size_t k = 0; k < analog_words; ++k) {
      if (storage == C3dStorage::kFloat) {
        codec.PutF32(out, raw[k]);
        out += 4;
      } else if (a.unsigned_samples) {
        codec.PutU16(out, static_cast<uint16_t>(RoundClamped(raw[k], 0, 65535)));
        out += 2;
      } else {
        codec.PutI16(out, ToInt16(raw[k]));
        out += 2;
      }
    }
  }
}

}  // namespace

Result<std::vector<uint8_t>> SerializeC3d(const C3dFile& file, const C3dWriteOptions& options) {
  const C3dStorage storage = options.storage.value_or(file.storage);
  // The file holds the scale as a float32: encode with exactly what a reader will decode with.
  const double scale = static_cast<float>(file.point_scale);
  if (Status s = Validate(file, storage, scale); !s.ok()) return s;
  const C3dCodec codec(options.processor);

  // DATA_START does not change the size of the records, so a first pass sizes the section.
  auto records = internal::SerializeParameterRecords(OwnedGroups(file, storage, scale, 0), codec);
  if (!records.ok()) return records.status();
  const size_t parameter_blocks = (4 + records->size() + 1 + kBlock - 1) / kBlock;
  if (parameter_blocks > 255)
    return InvalidArgument("C3D: the parameter section needs " + std::to_string(parameter_blocks) +
                           " blocks; at most 255 fit");
  const int data_start = static_cast<int>(2 + parameter_blocks);
  records = internal::SerializeParameterRecords(OwnedGroups(file, storage, scale, data_start), codec);
  if (!records.ok()) return records.status();

  const size_t word = storage == C3dStorage::kFloat ? 4 : 2;
  const size_t analog_words = static_cast<size_t>(file.analog.channel_count()) *
                              (file.analog.channel_count() > 0 ? file.analog.samples_per_frame : 0);
  const size_t frame_bytes = word * (4 * static_cast<size_t>(file.point_count) + analog_words);
  const size_t data_bytes = frame_bytes * file.frame_count;
  const size_t data_offset = (data_start - 1) * kBlock;
  std::vector<uint8_t> bytes(data_offset + (data_bytes + kBlock - 1) / kBlock * kBlock, 0);

  WriteHeader(file, codec, storage, scale, data_start, bytes.data());
  uint8_t* parameters = bytes.data() + kBlock;
  parameters[0] = 1;
  parameters[1] = 0x50;
  parameters[2] = static_cast<uint8_t>(parameter_blocks);
  parameters[3] = static_cast<uint8_t>(options.processor);
  std::copy(records->begin(), records->end(), parameters + 4);
  WriteData(file, codec, storage, scale, bytes.data() + data_offset);
  return bytes;
}

Status WriteC3d(const std::filesystem::path& path, const C3dFile& file, const C3dWriteOptions& options) {
  Result<std::vector<uint8_t>> bytes = SerializeC3d(file, options);
  if (!bytes.ok()) return bytes.status().WithContext(path.string());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Unavailable(path.string() + ": cannot open for writing");
  out.write(reinterpret_cast<const char*>(bytes->data()), static_cast<std::streamsize>(bytes->size()));
  out.close();
  if (!out) return DataLoss(path.string() + ": write failed");
  return Status::Ok();
}

}  // namespace mocap::formats
