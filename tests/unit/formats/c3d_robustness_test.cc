// Truncated and corrupted C3D files give a clear error (or a partial read with warnings), never a
// crash: cuts at every 512-byte block boundary of real files, random byte flips, and hand-made
// headers that lie.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "services/formats/c3d.h"
#include "tests/util/test_paths.h"

namespace mocap::formats {
namespace {

std::vector<uint8_t> Load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The invariants every successful read keeps, whatever the bytes were.
void ExpectConsistent(const C3dFile& f) {
  ASSERT_GE(f.point_count, 0);
  ASSERT_GE(f.frame_count, 0);
  ASSERT_EQ(f.points.size(), static_cast<size_t>(f.frame_count) * f.point_count);
  ASSERT_EQ(f.labels.size(), static_cast<size_t>(f.point_count));
  ASSERT_EQ(f.descriptions.size(), static_cast<size_t>(f.point_count));
  const C3dAnalog& a = f.analog;
  if (!a.raw.empty()) {
    ASSERT_EQ(a.raw.size(), static_cast<size_t>(f.frame_count) * a.samples_per_frame * a.channel_count());
  }
  ASSERT_EQ(a.scale.size(), a.labels.size());
  ASSERT_EQ(a.offset.size(), a.labels.size());
  for (const C3dPoint& p : f.points) {
    if (p.valid) {
      ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
    }
  }
}

class FormatsC3dTruncation : public ::testing::TestWithParam<const char*> {};

TEST_P(FormatsC3dTruncation, EveryBlockBoundaryGivesAnErrorOrAWarnedPartialRead) {
  MOCAP_REQUIRE_REAL_DATA(path, GetParam());
  const std::vector<uint8_t> bytes = Load(path);
  C3dReadOptions options;
  options.source_name = path.filename().string();
  auto whole = ParseC3d(bytes, options);
  ASSERT_TRUE(whole.ok()) << whole.status().message();
  const size_t word = whole->storage == C3dStorage::kFloat ? 4 : 2;
  const size_t frame_bytes = word * (4 * whole->point_count + whole->analog.raw.size() / std::max(1, whole->frame_count));
  const size_t data_end = bytes.size() - (bytes.size() % 512 == 0 ? 0 : 0);  // the file's own end
  int errors = 0;
  for (size_t cut = 0; cut < bytes.size(); cut += 512) {
    const std::span<const uint8_t> prefix(bytes.data(), cut);
    auto part = ParseC3d(prefix, options);
    if (!part.ok()) {
      ++errors;
      EXPECT_NE(part.status().message().find(options.source_name), std::string::npos)
          << "the error names no file: " << part.status().message();
      EXPECT_EQ(part.status().code(), StatusCode::kDataLoss) << part.status().message();
      continue;
    }
    ExpectConsistent(part.value());
    // A cut that removes frames is never silent.
    if (part->frame_count < whole->frame_count) {
      EXPECT_FALSE(part->warnings.empty()) << "cut at " << cut;
    }
    // Salvage mode keeps the complete frames.
  }
  EXPECT_GT(errors, 0);
  // Salvage: a cut in the middle of the data keeps the frames before it.
  C3dReadOptions salvage = options;
  salvage.allow_truncated_data = true;
  const size_t middle = bytes.size() - frame_bytes * (whole->frame_count / 2) - 3;
  auto half = ParseC3d(std::span<const uint8_t>(bytes.data(), middle), salvage);
  ASSERT_TRUE(half.ok()) << half.status().message();
  EXPECT_LT(half->frame_count, whole->frame_count);
  EXPECT_GT(half->frame_count, 0);
  EXPECT_FALSE(half->warnings.empty());
  for (int f = 0; f < half->frame_count; f += 5)
    for (int i = 0; i < half->point_count; ++i) ASSERT_EQ(half->Point(f, i).x, whole->Point(f, i).x);
  (void)data_end;
}

INSTANTIATE_TEST_SUITE_P(
    Formats, FormatsC3dTruncation,
    ::testing::Values("cmu/subject85_gapfilled/85_02.c3d", "format_conformance/c3d.org/sample01/Eb015vr.c3d",
                      "format_conformance/c3d.org/sample02/sgi_int.c3d", "other_systems/optitrack/mocap36.c3d",
                      "other_systems/phoenix/Dance.c3d", "format_conformance/edge_cases/parameterOverflow.c3d",
                      "plugin_gait/btk_functional/FunctionalStatic.c3d"),
    [](const auto& info) {
      std::string name = std::filesystem::path(info.param).stem().string();
      for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return name;
    });

TEST(FormatsC3dCorruption, RandomByteFlipsNeverCrash) {
  for (const char* relative : {"format_conformance/c3d.org/sample02/pc_int.c3d",
                               "format_conformance/c3d.org/sample02/Dec_real.c3d",
                               "format_conformance/c3d.org/sample02/sgi_real.c3d",
                               "format_conformance/edge_cases/badParameterOffset.c3d"}) {
    MOCAP_REQUIRE_REAL_DATA(path, relative);
    const std::vector<uint8_t> bytes = Load(path);
    std::mt19937 rng(2024);
    // Flips aimed at the header and parameter section, where a byte changes the structure.
    const size_t structure = std::min<size_t>(bytes.size(), 6 * 1024);
    int ok = 0, failed = 0;
    for (int trial = 0; trial < 1500; ++trial) {
      std::vector<uint8_t> mutated = bytes;
      const int flips = 1 + trial % 8;
      for (int k = 0; k < flips; ++k) {
        const size_t at = trial % 4 == 0 ? rng() % mutated.size() : rng() % structure;
        mutated[at] = trial % 3 == 0 ? static_cast<uint8_t>(rng()) : mutated[at] ^ (1u << (rng() % 8));
      }
      auto file = ParseC3d(mutated);
      if (file.ok()) {
        ++ok;
        ExpectConsistent(file.value());
      } else {
        ++failed;
        EXPECT_FALSE(file.status().message().empty());
      }
    }
    EXPECT_GT(ok, 0) << relative;
    EXPECT_GT(failed, 0) << relative;
  }
}

std::vector<uint8_t> SmallFile() {
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames(10, {Eigen::Vector3d(0.1, 0.2, 0.3)});
  auto bytes = SerializeC3d(MakeMarkerC3d({"A"}, 100, frames));
  EXPECT_TRUE(bytes.ok());
  return bytes.value();
}

TEST(FormatsC3dCorruption, HeadersThatLieGiveClearErrors) {
  C3dReadOptions options;
  options.source_name = "lying.c3d";
  auto message = [&](const std::vector<uint8_t>& bytes) {
    auto file = ParseC3d(bytes, options);
    EXPECT_FALSE(file.ok());
    return file.ok() ? std::string() : file.status().message();
  };
  EXPECT_NE(message({}).find("lying.c3d: 0 bytes; a C3D file starts with a 512-byte header"), std::string::npos);
  std::vector<uint8_t> bytes = SmallFile();
  auto no_parameters = bytes;
  no_parameters[0] = 0;
  EXPECT_NE(message(no_parameters).find("byte 1 of the header"), std::string::npos);
  auto far_parameters = bytes;
  far_parameters[0] = 200;
  EXPECT_NE(message(far_parameters).find("lies past the end of the file"), std::string::npos);
  auto processor = bytes;
  processor[512 + 3] = 99;
  EXPECT_NE(message(processor).find("processor type 99 at byte 515"), std::string::npos);
  auto no_data = bytes;
  no_data[16] = no_data[17] = 0;  // header DATA_START
  auto file = ParseC3d(no_data, options);  // POINT:DATA_START still says where
  ASSERT_TRUE(file.ok()) << file.status().message();
  EXPECT_FALSE(file->warnings.empty());
  auto truncated = std::vector<uint8_t>(bytes.begin(), bytes.end() - 512);
  const std::string m = message(truncated);
  EXPECT_NE(m.find("truncated"), std::string::npos) << m;
  EXPECT_NE(m.find("the file claims 10"), std::string::npos) << m;
}

}  // namespace
}  // namespace mocap::formats
