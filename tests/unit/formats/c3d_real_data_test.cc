// Every real C3D file of the test recordings reads with the numbers its provenance note gives
// (PROVENANCE.md of the data directory; where it is silent, the file's own parameters, checked
// for plausibility), the encodings of one c3d.org sample agree, and real files survive a rewrite.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "services/formats/c3d.h"
#include "tests/util/test_paths.h"

namespace mocap::formats {
namespace {

struct RealC3d {
  const char* path;
  int markers;
  int frames;
  double rate_hz;
  int first_frame;
  int analog_channels;     // -1: not checked
  const char* first_label;
  double missing;          // fraction; -1: not checked
  bool broken;             // a known malformed file: warnings expected
};

// Numbers: PROVENANCE.md where it states them (markers, frames, rate, missing), else the file.
const RealC3d kRealFiles[] = {
    {"cmu/subject01/01_01.c3d", 42, 2751, 120, 40, 0, "LBWT", 0.024, false},
    {"cmu/subject85_gapfilled/85_02.c3d", 41, 810, 120, 1, 0, "Male:LFWT", 0.0, false},
    {"cmu/subject85_gapfilled/85_12.c3d", 41, 4499, 120, 1, 0, "Male:LFWT", 0.0, false},
    {"plugin_gait/pycgm_Test/Static_trial.c3d", 179, 498, 120, 1, 69, "LFHD", -1, false},
    {"plugin_gait/pycgm_Test/Movement_trial.c3d", 239, 323, 120, 695, 69, "LBHD", -1, false},
    {"plugin_gait/pycgm_ROM_static_only/Sample_Static.c3d", 141, 275, 100, 1, 10, "LFHD", -1, false},
    {"plugin_gait/btk_functional/FunctionalStatic.c3d", 116, 655, 120, 16, 36, "LFHD", -1, false},
    // PROVENANCE says 0 % missing, counting the residual words only; its unrecorded points are
    // stored at the origin (FormatsC3dFunctional below).
    {"plugin_gait/btk_functional/FunctionalLHip.c3d", 74, 1577, 120, 165, 36, "LFHD", -1, false},
    {"plugin_gait/btk_functional/FunctionalWalk.c3d", 146, 438, 120, 480, 36, "LFHD", -1, false},
    {"plugin_gait/btk_PiG_BELT_C/PiG_Calibration-FlatFoot-Full.c3d", 137, 94, 100, 30, 38, "LFHD", -1, true},
    {"plugin_gait/btk_PiG_BELT_C/PiG_Motion-FlatFoot-Full.c3d", 193, 315, 100, 148, 38, "RFHD", -1, false},
    {"other_systems/optitrack/mocap36.c3d", 36, 1380, 100, 1, 0, "Skeleton_Hip2", 0.17, true},
    {"other_systems/phasespace/phasespace_sample.c3d", 40, 701, 30, 1, 0, "", -1, false},
    {"other_systems/phoenix/Dance.c3d", 40, 499, 65.0533447265625, 1, 8, "Channel101", -1, true},
    {"format_conformance/c3d.org/sample01/Eb015pi.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample01/Eb015pr.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample01/Eb015si.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample01/Eb015sr.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample01/Eb015vi.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample01/Eb015vr.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample02/DEC_INT.C3D", 36, 89, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample02/Dec_real.c3d", 36, 89, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample02/pc_int.c3d", 36, 89, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample02/pc_real.c3d", 36, 89, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample02/sgi_int.c3d", 36, 89, 50, 1, 16, "RFT1", -1, true},
    {"format_conformance/c3d.org/sample02/sgi_real.c3d", 36, 89, 50, 1, 16, "RFT1", -1, true},
    {"format_conformance/c3d.org/sample08/TESTAPI.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample08/TESTBPI.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample08/TESTCPI.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/c3d.org/sample08/TESTDPI.c3d", 26, 450, 50, 1, 16, "RFT1", -1, false},
    {"format_conformance/edge_cases/bad_parameter_section.c3d", 45, 332, 120, 1, 32, "P1", -1, true},
    {"format_conformance/edge_cases/badParameterOffset.c3d", 41, 111, 250, 1, 0, "Point    1", -1, true},
    {"format_conformance/edge_cases/parameterOverflow.c3d", 142, 101, 100, 1, 36, "LFHD", -1, true},
};

void PrintTo(const RealC3d& file, std::ostream* os) { *os << file.path; }

class FormatsC3dRealFile : public ::testing::TestWithParam<RealC3d> {};

TEST_P(FormatsC3dRealFile, ReadsWithTheProvenanceNumbers) {
  const RealC3d& expected = GetParam();
  MOCAP_REQUIRE_REAL_DATA(path, expected.path);
  auto file = ReadC3d(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  EXPECT_EQ(file->point_count, expected.markers);
  EXPECT_EQ(static_cast<int>(file->labels.size()), expected.markers);
  EXPECT_EQ(file->frame_count, expected.frames);
  EXPECT_EQ(file->point_rate_hz, expected.rate_hz);
  EXPECT_EQ(file->first_frame, expected.first_frame);
  EXPECT_EQ(file->units, "mm");
  if (expected.analog_channels >= 0) {
    EXPECT_EQ(file->analog.channel_count(), expected.analog_channels);
  }
  ASSERT_FALSE(file->labels.empty());
  EXPECT_EQ(file->labels[0], expected.first_label);
  EXPECT_EQ(file->points.size(), static_cast<size_t>(file->frame_count) * file->point_count);
  const C3dSummary summary = SummarizeC3d(file.value());
  if (expected.missing >= 0) {
    EXPECT_NEAR(summary.missing_fraction, expected.missing, 0.005);
  }
  EXPECT_LT(summary.missing_fraction, 0.9);
  if (expected.broken) {
    EXPECT_FALSE(file->warnings.empty());
  } else {
    EXPECT_TRUE(file->warnings.empty()) << file->warnings.front();
  }
  // Plausible human-scale coordinates: every valid marker within 10 m of the origin.
  for (int f = 0; f < file->frame_count; f += 7)
    for (int i = 0; i < file->point_count; ++i)
      if (file->IsValid(f, i) && file->FindParameter("POINT", "ANGLES") == nullptr) {
        ASSERT_LT(file->PositionMetres(f, i).norm(), 10.0) << f << " " << file->labels[i];
      }
}

// A real file written again (every processor, the file's own storage) reads back with the
// same values, and a second write gives the same bytes.
TEST_P(FormatsC3dRealFile, SurvivesARewrite) {
  const RealC3d& expected = GetParam();
  MOCAP_REQUIRE_REAL_DATA(path, expected.path);
  auto file = ReadC3d(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  for (C3dProcessor processor : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kSgi}) {
    C3dWriteOptions options;
    options.processor = processor;
    auto bytes = SerializeC3d(file.value(), options);
    ASSERT_TRUE(bytes.ok()) << bytes.status().message();
    auto again = ParseC3d(bytes.value());
    ASSERT_TRUE(again.ok()) << again.status().message();
    EXPECT_TRUE(again->warnings.empty()) << again->warnings.front();
    ASSERT_EQ(again->frame_count, file->frame_count);
    EXPECT_EQ(again->labels, file->labels);
    EXPECT_EQ(again->analog.labels, file->analog.labels);
    for (size_t i = 0; i < file->points.size(); ++i) {
      const C3dPoint& a = file->points[i];
      const C3dPoint& b = again->points[i];
      ASSERT_EQ(a.valid, b.valid) << i;
      if (!a.valid) continue;
      ASSERT_EQ(a.x, b.x) << i;
      ASSERT_EQ(a.y, b.y) << i;
      ASSERT_EQ(a.z, b.z) << i;
      ASSERT_EQ(a.residual, b.residual) << i;
      ASSERT_EQ(a.camera_mask, b.camera_mask) << i;
    }
    EXPECT_EQ(again->analog.raw, file->analog.raw);
    // Every group and parameter of the original is still there (the writer may add required ones).
    for (const C3dGroup& group : file->groups)
      for (const C3dParameter& parameter : group.parameters)
        ASSERT_NE(again->FindParameter(group.name, parameter.name), nullptr) << group.name << ":" << parameter.name;
    auto bytes_again = SerializeC3d(again.value(), options);
    ASSERT_TRUE(bytes_again.ok());
    EXPECT_EQ(bytes_again.value(), bytes.value()) << ProcessorName(processor);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, FormatsC3dRealFile, ::testing::ValuesIn(kRealFiles),
                         [](const auto& info) {
                           std::string name = std::filesystem::path(info.param.path).stem().string();
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

// The data directory holds no C3D file the table above does not list.
TEST(FormatsC3dRealFiles, TableListsEveryFile) {
  const auto dir = testing::DataDir();
  if (dir.empty()) GTEST_SKIP() << "real recordings absent";
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".c3d") continue;
    const std::string relative = std::filesystem::relative(entry.path(), dir).generic_string();
    const bool listed = std::any_of(std::begin(kRealFiles), std::end(kRealFiles),
                                    [&](const RealC3d& f) { return relative == f.path; });
    EXPECT_TRUE(listed) << relative << " is not in the table";
  }
}

void ExpectSameValues(const C3dFile& a, const C3dFile& b, double tolerance, const std::string& what,
                      int mask_tolerance = 0) {
  ASSERT_EQ(a.points.size(), b.points.size()) << what;
  double worst = 0;
  for (size_t i = 0; i < a.points.size(); ++i) {
    ASSERT_EQ(a.points[i].valid, b.points[i].valid) << what << " sample " << i;
    if (!a.points[i].valid) continue;
    worst = std::max({worst, std::fabs(a.points[i].x - b.points[i].x), std::fabs(a.points[i].y - b.points[i].y),
                      std::fabs(a.points[i].z - b.points[i].z)});
    ASSERT_LE(std::abs(a.points[i].camera_mask - b.points[i].camera_mask), mask_tolerance) << what << " sample " << i;
    ASSERT_NEAR(a.points[i].residual, b.points[i].residual, tolerance + 1e-6) << what << " sample " << i;
  }
  EXPECT_LE(worst, tolerance) << what;
  ASSERT_EQ(a.analog.raw.size(), b.analog.raw.size()) << what;
  for (size_t i = 0; i < a.analog.raw.size(); ++i) {
    const int channel = static_cast<int>(i % a.analog.channel_count());
    const double va = (a.analog.raw[i] - a.analog.offset[channel]) * a.analog.scale[channel] * a.analog.gen_scale;
    const double vb = (b.analog.raw[i] - b.analog.offset[channel]) * b.analog.scale[channel] * b.analog.gen_scale;
    ASSERT_NEAR(va, vb, 1e-5 * (1 + std::fabs(va))) << what << " analog " << i;
  }
}

// The six encodings of one trial (PC/SGI/DEC × integer/real) give identical values; integer and
// real agree within half the integer quantum.
void CheckSample(const std::string& dir, const std::vector<std::string>& integer,
                 const std::vector<std::string>& real) {
  std::vector<C3dFile> ints, reals;
  for (const auto& name : integer) {
    MOCAP_REQUIRE_REAL_DATA(path, dir + name);
    auto f = ReadC3d(path);
    ASSERT_TRUE(f.ok()) << f.status().message();
    EXPECT_EQ(f->storage, C3dStorage::kInteger) << name;
    ints.push_back(std::move(f.value()));
  }
  for (const auto& name : real) {
    MOCAP_REQUIRE_REAL_DATA(path, dir + name);
    auto f = ReadC3d(path);
    ASSERT_TRUE(f.ok()) << f.status().message();
    EXPECT_EQ(f->storage, C3dStorage::kFloat) << name;
    reals.push_back(std::move(f.value()));
  }
  EXPECT_EQ(ints[0].processor, C3dProcessor::kIntel);
  EXPECT_EQ(ints[1].processor, C3dProcessor::kSgi);
  EXPECT_EQ(ints[2].processor, C3dProcessor::kDec);
  for (size_t i = 1; i < 3; ++i) {
    // sample02's DEC_INT.C3D was quantised apart from its siblings: some coordinates lie one
    // quantum off and 96 camera masks one above, in the file itself.
    const bool dec_int = integer[i] == "DEC_INT.C3D";
    ExpectSameValues(ints[0], ints[i], dec_int ? ints[0].point_scale * (1 + 1e-6) : 0.0, integer[i],
                     dec_int ? 1 : 0);
    ExpectSameValues(reals[0], reals[i], 0.0, real[i]);
  }
  // The integer files are quantised from the same trial: within one POINT:SCALE quantum.
  ExpectSameValues(ints[0], reals[0], ints[0].point_scale * (1 + 1e-6), "integer vs real");
}

TEST(FormatsC3dConformance, Sample01EncodingsAgree) {
  CheckSample("format_conformance/c3d.org/sample01/", {"Eb015pi.c3d", "Eb015si.c3d", "Eb015vi.c3d"},
              {"Eb015pr.c3d", "Eb015sr.c3d", "Eb015vr.c3d"});
}

TEST(FormatsC3dConformance, Sample02EncodingsAgree) {
  CheckSample("format_conformance/c3d.org/sample02/", {"pc_int.c3d", "sgi_int.c3d", "DEC_INT.C3D"},
              {"pc_real.c3d", "sgi_real.c3d", "Dec_real.c3d"});
}

// sample08: the same trial with the parameter and data sections moved; only the header's
// pointers say where.
TEST(FormatsC3dConformance, Sample08HeaderPointersAreFollowed) {
  MOCAP_REQUIRE_REAL_DATA(reference_path, "format_conformance/c3d.org/sample01/Eb015pi.c3d");
  auto reference = ReadC3d(reference_path);
  ASSERT_TRUE(reference.ok());
  for (const char* name : {"TESTAPI.c3d", "TESTBPI.c3d", "TESTCPI.c3d", "TESTDPI.c3d"}) {
    MOCAP_REQUIRE_REAL_DATA(path, std::string("format_conformance/c3d.org/sample08/") + name);
    auto file = ReadC3d(path);
    ASSERT_TRUE(file.ok()) << file.status().message();
    ExpectSameValues(reference.value(), file.value(), 0.0, name);
  }
}

TEST(FormatsC3dCmu, Subject01MissingSamplesAndGhostTrack) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject01/01_01.c3d");
  auto file = ReadC3d(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  EXPECT_NEAR(SummarizeC3d(file.value()).missing_fraction, 0.024, 0.0005);
  // RBAC-1 is a ghost track valid in 8 of the 2751 frames.
  const int ghost = file->FindLabel("RBAC-1");
  ASSERT_GE(ghost, 0);
  int valid = 0;
  for (int f = 0; f < file->frame_count; ++f) valid += file->IsValid(f, ghost);
  EXPECT_EQ(valid, 8);
  // RBAC has one gap of 30 frames.
  const int rbac = file->FindLabel("RBAC");
  int longest = 0, run = 0;
  for (int f = 0; f < file->frame_count; ++f) {
    run = file->IsValid(f, rbac) ? 0 : run + 1;
    longest = std::max(longest, run);
  }
  EXPECT_EQ(longest, 30);
  // Raw Vicon data: the residual byte is filled on nearly every valid sample.
  size_t with_residual = 0, valid_samples = 0;
  for (const C3dPoint& p : file->points) {
    valid_samples += p.valid;
    with_residual += p.valid && p.residual > 0;
  }
  EXPECT_GT(with_residual, 0.98 * valid_samples);
}

TEST(FormatsC3dCmu, GapFilledSubject85IsComplete) {
  MOCAP_REQUIRE_REAL_DATA(path, "cmu/subject85_gapfilled/85_02.c3d");
  auto file = ReadC3d(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  EXPECT_EQ(SummarizeC3d(file.value()).missing_fraction, 0.0);
  // A standing subject: the head markers are between 1.4 and 2.1 m above the floor (Z up).
  const int head = file->FindLabel("Male:LFHD");
  ASSERT_GE(head, 0);
  EXPECT_GT(file->PositionMetres(0, head).z(), 1.4);
  EXPECT_LT(file->PositionMetres(0, head).z(), 2.1);
}

// The functional hip trial records the pelvis and legs only: the upper body, SACR, the medial
// knee and ankle markers and the computed hip centres are stored as (0, 0, 0) with a residual
// byte set in every frame, and read as missing.
TEST(FormatsC3dFunctional, PointsStoredAtTheOriginAreMissing) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/btk_functional/FunctionalLHip.c3d");
  auto file = ReadC3d(path);
  ASSERT_TRUE(file.ok()) << file.status().message();
  const auto frames_valid = [&](const char* label) {
    const int i = file->FindLabel(label);
    EXPECT_GE(i, 0) << label;
    int valid = 0;
    for (int f = 0; i >= 0 && f < file->frame_count; ++f) valid += file->IsValid(f, i);
    return valid;
  };
  for (const char* label : {"LFHD", "C7", "SACR", "LKNEin", "LeftHipCenter", "LFEP"})
    EXPECT_EQ(frames_valid(label), 0) << label;
  for (const char* label : {"LASI", "RPSI", "LKNE", "LT03"})
    EXPECT_EQ(frames_valid(label), file->frame_count) << label;
  for (int f = 0; f < file->frame_count; f += 50)
    for (int i = 0; i < file->point_count; ++i) {
      if (file->IsValid(f, i)) {
        ASSERT_GT(file->PositionMetres(f, i).norm(), 0.01) << file->labels[i];
      }
    }
}

TEST(FormatsC3dAnalog, ProvenanceAnalogRates) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/pycgm_Test/Static_trial.c3d");
  auto file = ReadC3d(path);
  ASSERT_TRUE(file.ok());
  EXPECT_EQ(file->analog.rate_hz, 1080);
  EXPECT_EQ(file->analog.samples_per_frame, 9);
  MOCAP_REQUIRE_REAL_DATA(functional, "plugin_gait/btk_functional/FunctionalStatic.c3d");
  auto dec = ReadC3d(functional);
  ASSERT_TRUE(dec.ok());
  EXPECT_EQ(dec->processor, C3dProcessor::kDec);
  EXPECT_EQ(dec->storage, C3dStorage::kFloat);
  EXPECT_EQ(dec->analog.rate_hz, 1080);
}

TEST(FormatsC3dEdgeCases, BrokenFilesSayWhatWasWrong) {
  auto warned = [](const C3dFile& f, const std::string& needle) {
    return std::any_of(f.warnings.begin(), f.warnings.end(),
                       [&](const std::string& w) { return w.find(needle) != std::string::npos; });
  };
  MOCAP_REQUIRE_REAL_DATA(optitrack, "other_systems/optitrack/mocap36.c3d");
  auto o = ReadC3d(optitrack);
  ASSERT_TRUE(o.ok());
  EXPECT_TRUE(warned(o.value(), "LABELS has no description-length byte"));
  EXPECT_TRUE(warned(o.value(), "mocap36.c3d: parameter section, byte "));
  MOCAP_REQUIRE_REAL_DATA(dance, "other_systems/phoenix/Dance.c3d");
  auto d = ReadC3d(dance);
  ASSERT_TRUE(d.ok());
  EXPECT_TRUE(warned(d.value(), "POINT:FRAMES (500) does not fit"));
  EXPECT_EQ(d->descriptions.size(), 40u);
  MOCAP_REQUIRE_REAL_DATA(bad, "format_conformance/edge_cases/bad_parameter_section.c3d");
  auto b = ReadC3d(bad);
  ASSERT_TRUE(b.ok());
  EXPECT_TRUE(warned(b.value(), "record LABELS: offset 199 leads to byte 5771, where no record starts"));
  MOCAP_REQUIRE_REAL_DATA(offset, "format_conformance/edge_cases/badParameterOffset.c3d");
  auto bo = ReadC3d(offset);
  ASSERT_TRUE(bo.ok());
  EXPECT_TRUE(warned(bo.value(), "UNITS: its 128 bytes of data run past"));
  MOCAP_REQUIRE_REAL_DATA(overflow, "format_conformance/edge_cases/parameterOverflow.c3d");
  auto ov = ReadC3d(overflow);
  ASSERT_TRUE(ov.ok());
  EXPECT_TRUE(warned(ov.value(), "past the 46 blocks"));
  // The parameter outside the declared section is still read.
  EXPECT_NE(ov->FindParameter("ANALYSIS", "VALUES"), nullptr);
}

// Read speed of the largest real file, printed for the record (a test never gates on time).
TEST(FormatsC3dSpeed, LargestFileReadRate) {
  MOCAP_REQUIRE_REAL_DATA(path, "plugin_gait/btk_functional/FunctionalLHip.c3d");
  const auto size = std::filesystem::file_size(path);
  const auto start = std::chrono::steady_clock::now();
  int reads = 0;
  while (std::chrono::steady_clock::now() - start < std::chrono::milliseconds(500) || reads < 3) {
    auto file = ReadC3d(path);
    ASSERT_TRUE(file.ok());
    ++reads;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("read %s: %.1f MB/s (%d reads of %.2f MB)\n", path.filename().c_str(),
              reads * size / 1e6 / seconds, reads, size / 1e6);
}

}  // namespace
}  // namespace mocap::formats
