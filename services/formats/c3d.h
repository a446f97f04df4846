// C3D: the biomechanics and motion-capture interchange file of labelled 3D marker trajectories
// (plus analog channels such as force plates and EMG), read and written from the C3D.ORG
// specification.
//
// A C3dFile is plain data: labels, rate, units, every (frame, point) sample with its residual and
// camera mask, the analog samples, and the whole parameter section as groups of parameters, so a
// file read and written again keeps the parameters this code does not know about. The reader
// accepts every encoding the specification defines (integer or float storage; Intel, DEC and
// MIPS/SGI processors) and survives the broken files real writers produce: it reads what can be
// read, records what it had to work around in `warnings`, and refuses the rest with a Status that
// names the file and the byte offset. It never crashes on bad bytes (fuzzed; see tests/fuzz).
//
// Writing the output of a simulator or a tracker takes one call:
//
//   std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames;   // [frame][marker], metres
//   frames.push_back({Eigen::Vector3d(0.1, 0.2, 1.0), std::nullopt});   // marker 2 occluded
//   C3dFile file = MakeMarkerC3d({"LFHD", "RFHD"}, 120.0, frames);
//   if (Status s = WriteC3d("truth.c3d", file); !s.ok()) return s;
//
// and reading one back as point clouds in metres:
//
//   Result<C3dFile> c3d = ReadC3d("truth.c3d");
//   if (!c3d.ok()) return c3d.status();
//   for (int f = 0; f < c3d->frame_count; ++f)
//     for (int i = 0; i < c3d->point_count; ++i)
//       if (c3d->IsValid(f, i)) Use(c3d->PositionMetres(f, i));
//   // or, per frame: std::vector<std::optional<Eigen::Vector3d>> cloud = c3d->FrameMetres(f);
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "services/base/status.h"

namespace mocap::formats {

// The processor byte of the parameter section: byte order of every int16 and format of every
// float in the file.
enum class C3dProcessor : uint8_t {
  kIntel = 84,  // little-endian, IEEE floats
  kDec = 85,    // little-endian 16-bit words, VAX F-floats
  kSgi = 86,    // MIPS/SGI: big-endian, IEEE floats
};

// How the data section stores coordinates and analog samples.
enum class C3dStorage : uint8_t {
  kInteger,  // int16 multiplied by POINT:SCALE (positive SCALE in the file)
  kFloat,    // float32 already in POINT:UNITS (negative SCALE in the file)
};

// The type byte of a parameter.
enum class C3dType : int8_t { kChar = -1, kByte = 1, kInt16 = 2, kFloat = 4 };

// "Intel", "DEC", "SGI" / "integer", "float": for messages and `mocap-c3d info`.
const char* ProcessorName(C3dProcessor processor);
const char* StorageName(C3dStorage storage);

// One parameter of the parameter section. Its values are kept as bytes in one canonical encoding
// (little-endian int16, IEEE float32) whatever the processor of the file, so a file read from a
// DEC file and written for Intel keeps every value exactly.
struct C3dParameter {
  std::string name;          // as in the file (normally upper case)
  std::string description;
  bool locked = false;       // a negative name length in the file
  C3dType type = C3dType::kInt16;
  std::vector<int> dimensions;  // FORTRAN order (first fastest); empty for a scalar
  std::vector<uint8_t> data;    // ElementCount() × |type| bytes, canonical encoding

  // Product of the dimensions (1 for a scalar, 0 when a dimension is 0).
  size_t ElementCount() const;
  // Numeric values (int16 signed, byte signed, float) as doubles; chars give their codes.
  std::vector<double> Numbers() const;
  // int16 values read as unsigned 16-bit (counts that may pass 32767: POINT:USED, FRAMES ...).
  std::vector<uint32_t> Unsigned16s() const;
  // A char array of dimensions [length, n, ...] as its strings, trailing blanks and NULs removed;
  // a one-dimensional array or a scalar gives one string.
  std::vector<std::string> Strings() const;
};

C3dParameter MakeInt16Parameter(std::string name, const std::vector<int>& values,
                                std::vector<int> dimensions = {});
C3dParameter MakeFloatParameter(std::string name, const std::vector<double>& values,
                                std::vector<int> dimensions = {});
// Strings padded with blanks to the longest (at least `min_width`): dimensions [width, n].
C3dParameter MakeStringsParameter(std::string name, const std::vector<std::string>& values,
                                  int min_width = 1);
// One string: dimensions [length].
C3dParameter MakeStringParameter(std::string name, const std::string& value);

// A group of parameters (POINT, ANALOG, TRIAL, ... and whatever a vendor adds).
struct C3dGroup {
  std::string name;
  std::string description;
  bool locked = false;
  std::vector<C3dParameter> parameters;

  // Case-insensitive look-up; nullptr when absent.
  const C3dParameter* Find(std::string_view parameter) const;
  C3dParameter* Find(std::string_view parameter);
  // Replaces the parameter of the same name (keeping its description and lock) or appends it.
  void Set(C3dParameter parameter);
  // Removes the parameter if present.
  void Erase(std::string_view parameter);
};

// One 3D sample of one point in one frame.
struct C3dPoint {
  double x = 0, y = 0, z = 0;  // in the file's POINT:UNITS
  float residual = -1;         // mean residual in units; -1 when the point is invalid
  uint8_t camera_mask = 0;     // bit k set: camera k+1 saw the marker (7 usable bits)
  bool valid = false;          // false: residual word < 0, or x = y = z = 0 with residual 0
};

// The analog channels (force plates, EMG ...) sampled `samples_per_frame` times per 3D frame.
struct C3dAnalog {
  std::vector<std::string> labels;        // one per channel
  std::vector<std::string> descriptions;  // one per channel
  std::vector<std::string> units;         // one per channel ("V", "N", "Nmm" ...)
  std::vector<double> scale;              // ANALOG:SCALE per channel
  std::vector<double> offset;             // ANALOG:OFFSET per channel (stored units)
  double gen_scale = 1.0;                 // ANALOG:GEN_SCALE
  double rate_hz = 0;                     // ANALOG:RATE
  int samples_per_frame = 0;              // analog samples per channel per 3D frame
  bool unsigned_samples = false;          // ANALOG:FORMAT "UNSIGNED": stored as uint16
  // The stored values exactly as in the file (int16/uint16 values or floats), sample-major:
  // index ((frame × samples_per_frame) + sample) × channel_count() + channel.
  std::vector<float> raw;

  int channel_count() const { return static_cast<int>(labels.size()); }
  // The value in the channel's units: (raw − offset) × scale × gen_scale.
  double Value(int frame, int sample, int channel) const;
};

// An event of the EVENT group (foot strike ...), read only for information; the writer keeps it
// through the parameter groups.
struct C3dEvent {
  std::string context;  // "Left", "Right", "General"
  std::string label;    // "Foot Strike"
  double time_s = 0;
};

struct C3dFile {
  std::vector<std::string> labels;        // POINT:LABELS (+LABELS2 ...), one per point
  std::vector<std::string> descriptions;  // POINT:DESCRIPTIONS, one per point
  double point_rate_hz = 0;               // 3D frames per second
  int first_frame = 1;                    // number of the first frame (1-based in most files)
  std::string units = "mm";               // POINT:UNITS: "mm", "cm" or "m"
  double point_scale = 0.1;               // |POINT:SCALE|: int16 quantum and residual unit
  C3dStorage storage = C3dStorage::kFloat;
  C3dProcessor processor = C3dProcessor::kIntel;  // as read; the writer chooses its own
  int max_interpolation_gap = 0;          // header word 6 (frames)
  int frame_count = 0;
  int point_count = 0;
  std::vector<C3dPoint> points;           // frame-major: points[frame × point_count + point]
  C3dAnalog analog;
  std::vector<C3dEvent> events;
  // The whole parameter section, in file order. The writer overwrites the parameters that the
  // fields above own (POINT:USED/SCALE/RATE/DATA_START/FRAMES/LABELS*/DESCRIPTIONS*/UNITS,
  // ANALOG:USED/RATE/SCALE/OFFSET/GEN_SCALE/LABELS*/DESCRIPTIONS*/UNITS, TRIAL:ACTUAL_*_FIELD)
  // and writes every other one as it is.
  std::vector<C3dGroup> groups;
  // What the reader worked around ("POINT:LABELS has no description byte ..."), each naming
  // the file and the byte offset.
  std::vector<std::string> warnings;

  const C3dPoint& Point(int frame, int index) const {
    return points[static_cast<size_t>(frame) * point_count + index];
  }
  C3dPoint& Point(int frame, int index) {
    return points[static_cast<size_t>(frame) * point_count + index];
  }
  bool IsValid(int frame, int index) const { return Point(frame, index).valid; }
  // The point in metres (units converted); meaningful only when IsValid.
  Eigen::Vector3d PositionMetres(int frame, int index) const;
  // Frame `frame` as a point cloud in metres: one entry per point (slot = POINT index), nullopt
  // where the sample is invalid. The inverse of what MakeMarkerC3d takes.
  std::vector<std::optional<Eigen::Vector3d>> FrameMetres(int frame) const;
  // Metres per POINT:UNITS (0.001 for "mm"; unknown units count as mm).
  double MetresPerUnit() const;
  // Index of the point with this label (exact match), or -1.
  int FindLabel(std::string_view label) const;

  // Case-insensitive group look-up; nullptr when absent.
  const C3dGroup* FindGroup(std::string_view group) const;
  C3dGroup* FindGroup(std::string_view group);
  // The group, created (appended) when absent.
  C3dGroup& Group(std::string_view group);
  const C3dParameter* FindParameter(std::string_view group, std::string_view parameter) const;
};

struct C3dReadOptions {
  // Skip the analog samples (their parameters are still kept in `groups`): faster, and a file
  // written from the result has no analog channels.
  bool read_analog = true;
  // A data section shorter than the frame count: keep the complete frames (with a warning)
  // instead of refusing the file.
  bool allow_truncated_data = false;
  // Name used in messages for ParseC3d (ReadC3d uses the file name).
  std::string source_name = "c3d";
};

struct C3dWriteOptions {
  // Storage of coordinates and analog samples; unset: the file's own `storage`.
  std::optional<C3dStorage> storage;
  // Processor (byte order and float format) of the written file.
  C3dProcessor processor = C3dProcessor::kIntel;
};

// Reads a C3D file. Errors name the file and the byte offset of the problem.
Result<C3dFile> ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options = {});
// Parses C3D bytes already in memory (the fuzzing entry point).
Result<C3dFile> ParseC3d(std::span<const uint8_t> bytes, const C3dReadOptions& options = {});

// Writes a C3D file; the bytes depend only on `file` and `options` (same input, same bytes).
Status WriteC3d(const std::filesystem::path& path, const C3dFile& file,
                const C3dWriteOptions& options = {});
// The bytes WriteC3d would write.
Result<std::vector<uint8_t>> SerializeC3d(const C3dFile& file, const C3dWriteOptions& options = {});

struct MarkerC3dOptions {
  // POINT:UNITS of the written coordinates ("mm" or "m"); inputs are always metres.
  std::string units = "mm";
  // Number of the first frame.
  int first_frame = 1;
  // Storage of the coordinates; float keeps the metres to float precision.
  C3dStorage storage = C3dStorage::kFloat;
  // Residual of every present sample, metres (0 means "not measured" in C3D's convention).
  double residual_m = 0.0;
  // Optional POINT:DESCRIPTIONS, one per label (empty: blank descriptions).
  std::vector<std::string> descriptions;
};

// A C3dFile of labelled marker trajectories: `frames[f][m]` is marker m (of `labels`) in frame f
// in metres, nullopt when it is missing. POINT:SCALE is chosen from the largest coordinate
// (max / 32000), so the file can also be written with integer storage. Frames shorter than
// `labels` count the rest as missing. See the example at the top of this header.
C3dFile MakeMarkerC3d(const std::vector<std::string>& labels, double rate_hz,
                      const std::vector<std::vector<std::optional<Eigen::Vector3d>>>& frames,
                      const MarkerC3dOptions& options = {});

// What `mocap-c3d info` prints.
struct C3dSummary {
  int markers = 0;                // POINT:USED
  std::vector<std::string> labels;
  int frames = 0;
  double rate_hz = 0;
  int first_frame = 0;
  std::string units;
  double missing_fraction = 0;    // invalid (frame, point) samples / all samples
  int analog_channels = 0;
  double analog_rate_hz = 0;
  C3dStorage storage = C3dStorage::kFloat;
  C3dProcessor processor = C3dProcessor::kIntel;
  int model_outputs = 0;          // points named in POINT:ANGLES/FORCES/MOMENTS/POWERS/MODELED_MARKERS
};
C3dSummary SummarizeC3d(const C3dFile& file);

}  // namespace mocap::formats
