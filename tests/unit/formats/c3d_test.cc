// C3D on files this code writes: exact float conversions, bit-exact round trips for every
// storage and processor, parameters kept, limits (LABELS2, >65535 frames) and writer errors.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "services/formats/c3d.h"
#include "services/formats/c3d_codec.h"
#include "tests/util/test_paths.h"

namespace mocap::formats {
namespace {

using internal::C3dCodec;

// A few seconds of markers moving on circles, one of them occluded in every third frame.
C3dFile MovingMarkers(int markers, int frames, C3dStorage storage = C3dStorage::kFloat) {
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("M" + std::to_string(m));
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> samples(frames);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < markers; ++m) {
      const double t = f / 120.0 + m;
      if (m == 1 && f % 3 == 0) samples[f].push_back(std::nullopt);
      else samples[f].push_back(Eigen::Vector3d(1.5 * std::cos(t), 1.5 * std::sin(t), 0.1 + 0.01 * m));
    }
  }
  MarkerC3dOptions options;
  options.storage = storage;
  options.residual_m = 0.0012;
  return MakeMarkerC3d(labels, 120.0, samples, options);
}

// Adds two analog channels of known samples, 4 per frame.
void AddAnalog(C3dFile* file, C3dStorage storage) {
  C3dAnalog& a = file->analog;
  a.labels = {"FZ1", "EMG1"};
  a.units = {"N", "V"};
  a.descriptions = {"force", "emg"};
  a.scale = {0.5, 0.001};
  a.offset = {10, -3};
  a.gen_scale = 2.0;
  a.samples_per_frame = 4;
  a.rate_hz = file->point_rate_hz * 4;
  for (int k = 0; k < file->frame_count * 4 * 2; ++k)
    a.raw.push_back(storage == C3dStorage::kFloat ? 0.25f * (k % 1000) - 100 : static_cast<float>(k % 3000 - 1500));
}

std::vector<uint8_t> Serialize(const C3dFile& file, C3dStorage storage, C3dProcessor processor) {
  C3dWriteOptions options;
  options.storage = storage;
  options.processor = processor;
  auto bytes = SerializeC3d(file, options);
  EXPECT_TRUE(bytes.ok()) << bytes.status().message();
  return bytes.ok() ? bytes.value() : std::vector<uint8_t>{};
}

C3dFile Parse(const std::vector<uint8_t>& bytes) {
  auto file = ParseC3d(bytes);
  EXPECT_TRUE(file.ok()) << file.status().message();
  return file.ok() ? file.value() : C3dFile{};
}

TEST(FormatsC3dCodec, VaxFloatKnownBitsAndExactRoundTrip) {
  // VAX 1.0 = 0.5 × 2^1: exponent 129, fraction 0, words swapped in the file.
  const C3dCodec dec(C3dProcessor::kDec);
  uint8_t bytes[4];
  dec.PutF32(bytes, 1.0f);
  EXPECT_EQ(bytes[0], 0x80);
  EXPECT_EQ(bytes[1], 0x40);
  EXPECT_EQ(bytes[2], 0x00);
  EXPECT_EQ(bytes[3], 0x00);
  EXPECT_EQ(dec.F32(bytes), 1.0f);
  std::mt19937 rng(7);
  std::uniform_int_distribution<uint32_t> bits;
  int tested = 0;
  while (tested < 100000) {
    float v;
    const uint32_t b = bits(rng);
    std::memcpy(&v, &b, 4);
    // VAX covers IEEE's normal range below 2^127 and down to 2^-128 exactly.
    if (!std::isfinite(v) || std::fabs(v) >= 1.7e38f || std::fabs(v) < 3e-39f) continue;
    dec.PutF32(bytes, v);
    ASSERT_EQ(dec.F32(bytes), v) << v;
    ++tested;
  }
  for (C3dProcessor p : {C3dProcessor::kIntel, C3dProcessor::kSgi}) {
    const C3dCodec codec(p);
    codec.PutF32(bytes, -123.456f);
    EXPECT_EQ(codec.F32(bytes), -123.456f);
    codec.PutI16(bytes, -12345);
    EXPECT_EQ(codec.I16(bytes), -12345);
  }
  const C3dCodec sgi(C3dProcessor::kSgi);
  sgi.PutI16(bytes, 0x0102);
  EXPECT_EQ(bytes[0], 0x01);  // big-endian
}

struct Encoding {
  C3dStorage storage;
  C3dProcessor processor;
};

void PrintTo(const Encoding& e, std::ostream* os) { *os << StorageName(e.storage) << " " << ProcessorName(e.processor); }

class FormatsC3dRoundTrip : public ::testing::TestWithParam<Encoding> {};

TEST_P(FormatsC3dRoundTrip, WriteReadWriteIsBitExactAndValuesSurvive) {
  const auto [storage, processor] = GetParam();
  C3dFile original = MovingMarkers(5, 301, storage);
  AddAnalog(&original, storage);
  original.Point(7, 2).camera_mask = 0x55;
  C3dGroup& vendor = original.Group("VENDOR_X");
  vendor.description = "unknown to us";
  vendor.Set(MakeFloatParameter("MATRIX", {1, 2, 3, 4, 5, 6}, {3, 2}));
  vendor.Set(MakeStringsParameter("NAMES", {"a", "bb", "ccc"}));
  vendor.Set(MakeInt16Parameter("COUNTS", {-1, 32767, -32768}));
  C3dParameter bytes_param;
  bytes_param.name = "FLAGS";
  bytes_param.type = C3dType::kByte;
  bytes_param.dimensions = {4};
  bytes_param.data = {1, 2, 0xfe, 0};
  bytes_param.locked = true;
  bytes_param.description = "flags";
  vendor.Set(bytes_param);

  const auto first = Serialize(original, storage, processor);
  ASSERT_FALSE(first.empty());
  EXPECT_EQ(first.size() % 512, 0u);
  const C3dFile read = Parse(first);
  EXPECT_EQ(read.processor, processor);
  EXPECT_EQ(read.storage, storage);
  const auto second = Serialize(read, storage, processor);
  EXPECT_EQ(first, second) << "write → read → write changed the bytes";

  ASSERT_EQ(read.frame_count, original.frame_count);
  ASSERT_EQ(read.point_count, original.point_count);
  EXPECT_EQ(read.labels, original.labels);
  EXPECT_EQ(read.point_rate_hz, original.point_rate_hz);
  EXPECT_EQ(read.first_frame, 1);
  EXPECT_EQ(read.units, "mm");
  EXPECT_EQ(read.point_scale, original.point_scale);
  for (int f = 0; f < read.frame_count; ++f) {
    for (int m = 0; m < read.point_count; ++m) {
      const C3dPoint& a = original.Point(f, m);
      const C3dPoint& b = read.Point(f, m);
      ASSERT_EQ(a.valid, b.valid) << f << " " << m;
      if (!a.valid) continue;
      // MakeMarkerC3d already holds the values as the file stores them: exact.
      ASSERT_EQ(a.x, b.x);
      ASSERT_EQ(a.y, b.y);
      ASSERT_EQ(a.z, b.z);
      ASSERT_EQ(a.residual, b.residual);
      ASSERT_EQ(a.camera_mask, b.camera_mask);
    }
  }
  EXPECT_FALSE(read.IsValid(0, 1));
  EXPECT_TRUE(read.IsValid(1, 1));
  EXPECT_NEAR(read.Point(3, 0).residual, 1.2, read.point_scale);  // 1.2 mm
  EXPECT_EQ(read.analog.raw, original.analog.raw);
  EXPECT_EQ(read.analog.labels, original.analog.labels);
  EXPECT_EQ(read.analog.units, original.analog.units);
  EXPECT_EQ(read.analog.samples_per_frame, 4);
  EXPECT_DOUBLE_EQ(read.analog.Value(2, 1, 0), (original.analog.raw[(2 * 4 + 1) * 2] - 10) * 0.5 * 2.0);

  const C3dParameter* matrix = read.FindParameter("VENDOR_X", "MATRIX");
  ASSERT_NE(matrix, nullptr);
  EXPECT_EQ(matrix->dimensions, (std::vector<int>{3, 2}));
  EXPECT_EQ(matrix->Numbers(), (std::vector<double>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(read.FindParameter("VENDOR_X", "NAMES")->Strings(), (std::vector<std::string>{"a", "bb", "ccc"}));
  EXPECT_EQ(read.FindParameter("vendor_x", "counts")->Numbers(), (std::vector<double>{-1, 32767, -32768}));
  const C3dParameter* flags = read.FindParameter("VENDOR_X", "FLAGS");
  ASSERT_NE(flags, nullptr);
  EXPECT_TRUE(flags->locked);
  EXPECT_EQ(flags->description, "flags");
  EXPECT_EQ(flags->data, bytes_param.data);
  EXPECT_EQ(read.FindGroup("VENDOR_X")->description, "unknown to us");
  EXPECT_TRUE(read.warnings.empty()) << read.warnings.front();
}

INSTANTIATE_TEST_SUITE_P(
    Formats, FormatsC3dRoundTrip,
    ::testing::Values(Encoding{C3dStorage::kFloat, C3dProcessor::kIntel},
                      Encoding{C3dStorage::kFloat, C3dProcessor::kDec},
                      Encoding{C3dStorage::kFloat, C3dProcessor::kSgi},
                      Encoding{C3dStorage::kInteger, C3dProcessor::kIntel},
                      Encoding{C3dStorage::kInteger, C3dProcessor::kDec},
                      Encoding{C3dStorage::kInteger, C3dProcessor::kSgi}),
    [](const auto& info) {
      return std::string(StorageName(info.param.storage)) + ProcessorName(info.param.processor);
    });

TEST(FormatsC3dRoundTrip, EncodingsOfOneFileGiveTheSameValues) {
  const C3dFile original = MovingMarkers(4, 50);
  const C3dFile intel = Parse(Serialize(original, C3dStorage::kFloat, C3dProcessor::kIntel));
  for (C3dProcessor p : {C3dProcessor::kDec, C3dProcessor::kSgi}) {
    const C3dFile other = Parse(Serialize(original, C3dStorage::kFloat, p));
    ASSERT_EQ(other.points.size(), intel.points.size());
    for (size_t i = 0; i < intel.points.size(); ++i) {
      EXPECT_EQ(other.points[i].x, intel.points[i].x);
      EXPECT_EQ(other.points[i].valid, intel.points[i].valid);
    }
  }
  // Integer storage quantises to POINT:SCALE.
  const C3dFile integer = Parse(Serialize(original, C3dStorage::kInteger, C3dProcessor::kIntel));
  for (size_t i = 0; i < intel.points.size(); ++i) {
    if (!intel.points[i].valid) continue;
    EXPECT_NEAR(integer.points[i].x, intel.points[i].x, 0.5 * intel.point_scale + 1e-9);
    EXPECT_NEAR(integer.points[i].z, intel.points[i].z, 0.5 * intel.point_scale + 1e-9);
  }
}

TEST(FormatsC3dMarkers, MakeMarkerC3dHoldsMetresInMillimetres) {
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames = {
      {Eigen::Vector3d(0.1, -0.2, 1.3), std::nullopt},
      {Eigen::Vector3d(0.1, -0.2, 1.4), Eigen::Vector3d(2, 2, 0.5)},
      {Eigen::Vector3d(0.1, -0.2, 1.5)},  // short frame: second marker missing
  };
  const C3dFile file = MakeMarkerC3d({"LFHD", "RFHD"}, 100.0, frames);
  ASSERT_EQ(file.frame_count, 3);
  ASSERT_EQ(file.point_count, 2);
  EXPECT_EQ(file.units, "mm");
  EXPECT_NEAR(file.Point(0, 0).z, 1300.0, 1e-4);
  EXPECT_TRUE(file.PositionMetres(1, 1).isApprox(Eigen::Vector3d(2, 2, 0.5), 1e-7));
  EXPECT_FALSE(file.IsValid(0, 1));
  EXPECT_TRUE(file.IsValid(1, 1));
  EXPECT_FALSE(file.IsValid(2, 1));
  EXPECT_NEAR(file.point_scale, 2000.0 / 32000.0, 1e-6);
  EXPECT_EQ(file.FindLabel("RFHD"), 1);
  const auto cloud = file.FrameMetres(0);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_TRUE(cloud[0]->isApprox(Eigen::Vector3d(0.1, -0.2, 1.3), 1e-7));
  EXPECT_FALSE(cloud[1].has_value());

  const auto dir = testing::ScratchDir();
  ASSERT_TRUE(WriteC3d(dir / "truth.c3d", file).ok());
  auto back = ReadC3d(dir / "truth.c3d");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->PositionMetres(1, 1), file.PositionMetres(1, 1));
  EXPECT_EQ(SummarizeC3d(back.value()).missing_fraction, 2.0 / 6.0);

  MarkerC3dOptions metres;
  metres.units = "m";
  const C3dFile in_metres = MakeMarkerC3d({"A", "B"}, 100.0, frames, metres);
  EXPECT_EQ(in_metres.units, "m");
  EXPECT_NEAR(in_metres.Point(0, 0).z, 1.3, 1e-6);
  EXPECT_TRUE(in_metres.PositionMetres(0, 0).isApprox(file.PositionMetres(0, 0), 1e-6));
}

TEST(FormatsC3dLimits, MoreThan255LabelsUseLabels2) {
  const C3dFile original = MovingMarkers(300, 3);
  const auto bytes = Serialize(original, C3dStorage::kFloat, C3dProcessor::kIntel);
  const C3dFile read = Parse(bytes);
  ASSERT_EQ(read.point_count, 300);
  EXPECT_EQ(read.labels, original.labels);
  const C3dParameter* labels = read.FindParameter("POINT", "LABELS");
  const C3dParameter* labels2 = read.FindParameter("POINT", "LABELS2");
  ASSERT_NE(labels, nullptr);
  ASSERT_NE(labels2, nullptr);
  EXPECT_EQ(labels->dimensions[1], 255);
  EXPECT_EQ(labels2->dimensions[1], 45);
  // Fewer labels again: the stale LABELS2 goes.
  C3dFile fewer = MovingMarkers(10, 3);
  fewer.groups = read.groups;
  const C3dFile reread = Parse(Serialize(fewer, C3dStorage::kFloat, C3dProcessor::kIntel));
  EXPECT_EQ(reread.FindParameter("POINT", "LABELS2"), nullptr);
  EXPECT_EQ(reread.point_count, 10);
}

TEST(FormatsC3dLimits, MoreThan65535FramesUseTrialFields) {
  const C3dFile original = MovingMarkers(1, 70000);
  const auto bytes = Serialize(original, C3dStorage::kInteger, C3dProcessor::kIntel);
  const C3dFile read = Parse(bytes);
  EXPECT_EQ(read.frame_count, 70000);
  const C3dParameter* end = read.FindParameter("TRIAL", "ACTUAL_END_FIELD");
  ASSERT_NE(end, nullptr);
  const auto words = end->Unsigned16s();
  EXPECT_EQ(words[0] | (words[1] << 16), 70000u);
  EXPECT_EQ(read.FindParameter("POINT", "FRAMES")->Unsigned16s()[0], 65535u);
  EXPECT_EQ(Serialize(read, C3dStorage::kInteger, C3dProcessor::kIntel), bytes);
}

TEST(FormatsC3dWriter, RefusesWhatC3dCannotHold) {
  C3dFile file = MovingMarkers(2, 3, C3dStorage::kInteger);
  file.point_scale = 0.001;  // 1.5 m / 0.001 mm overflows int16
  C3dWriteOptions options;
  auto bytes = SerializeC3d(file, options);
  ASSERT_FALSE(bytes.ok());
  EXPECT_NE(bytes.status().message().find("frame 0, point 0 (M0)"), std::string::npos)
      << bytes.status().message();
  options.storage = C3dStorage::kFloat;  // floats hold it
  EXPECT_TRUE(SerializeC3d(file, options).ok());

  C3dFile nan = MovingMarkers(1, 2);
  nan.Point(1, 0).x = std::nan("");
  EXPECT_FALSE(SerializeC3d(nan).ok());
  C3dFile short_points = MovingMarkers(2, 2);
  short_points.points.pop_back();
  EXPECT_FALSE(SerializeC3d(short_points).ok());
  const auto status = WriteC3d(testing::ScratchDir() / "no" / "such" / "dir.c3d", MovingMarkers(1, 1));
  EXPECT_FALSE(status.ok());
}

TEST(FormatsC3dReader, PointsCanBeSkippedAnalogDropped) {
  C3dFile original = MovingMarkers(3, 20);
  AddAnalog(&original, C3dStorage::kFloat);
  const auto bytes = Serialize(original, C3dStorage::kFloat, C3dProcessor::kIntel);
  C3dReadOptions options;
  options.read_analog = false;
  auto read = ParseC3d(bytes, options);
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(read->analog.channel_count(), 0);
  EXPECT_TRUE(read->analog.raw.empty());
  EXPECT_EQ(read->Point(5, 2).x, original.Point(5, 2).x);  // the points are unaffected
  // Written again: a file without analog data that reads back cleanly.
  const C3dFile points_only = Parse(Serialize(read.value(), C3dStorage::kFloat, C3dProcessor::kIntel));
  EXPECT_EQ(points_only.analog.channel_count(), 0);
  EXPECT_EQ(points_only.FindParameter("ANALOG", "USED")->Numbers()[0], 0);
  EXPECT_EQ(points_only.points.size(), original.points.size());
}

TEST(FormatsC3dReader, AllZeroWithZeroResidualCountsAsMissing) {
  C3dFile file = MovingMarkers(2, 2);
  C3dPoint& p = file.Point(1, 0);
  p.x = p.y = p.z = 0;
  p.residual = 0;
  const C3dFile read = Parse(Serialize(file, C3dStorage::kFloat, C3dProcessor::kIntel));
  EXPECT_FALSE(read.IsValid(1, 0));
  EXPECT_TRUE(read.IsValid(1, 1));
}

}  // namespace
}  // namespace mocap::formats
