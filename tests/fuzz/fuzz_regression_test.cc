// The fuzz targets' entry functions over a corpus in the normal test run: every real C3D, TRC
// and BVH-like input, cuts of them at every 512-byte block and at random bytes, and mutated
// copies (bit flips, random bytes, overwritten 16-bit words), plus the files in corpus/ (inputs
// a fuzzer once found). Deterministic: the mutations come from fixed seeds.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <span>

#include "services/formats/bvh.h"
#include "services/formats/c3d.h"
#include "tests/fuzz/fuzz_entries.h"
#include "tests/util/test_paths.h"

namespace mocap::fuzz {
namespace {

namespace fs = std::filesystem;
using Check = std::string (*)(const uint8_t*, size_t);

std::vector<uint8_t> Load(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> Files(const fs::path& dir, const std::vector<std::string>& extensions) {
  std::vector<fs::path> files;
  if (dir.empty() || !fs::is_directory(dir)) return files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (std::find(extensions.begin(), extensions.end(), ext) != extensions.end()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

void ExpectClean(Check check, std::span<const uint8_t> bytes, const std::string& what) {
  const std::string problem = check(bytes.data(), bytes.size());
  EXPECT_TRUE(problem.empty()) << what << ": " << problem;
}

// Mutations a fuzzer starts with, applied in place and undone after the check: the structure
// of these formats sits in the first blocks, so most edits land in `focus` bytes.
void CheckMutation(Check check, std::vector<uint8_t>& bytes, std::mt19937& rng, size_t focus,
                   const std::string& what) {
  if (bytes.empty()) return;
  std::vector<std::pair<size_t, uint8_t>> undo;
  auto set = [&](size_t at, uint8_t value) {
    undo.emplace_back(at, bytes[at]);
    bytes[at] = value;
  };
  const size_t region = std::min(bytes.size(), std::max<size_t>(focus, 1));
  const int kind = static_cast<int>(rng() % 4);
  const int edits = 1 + static_cast<int>(rng() % 6);
  for (int e = 0; e < edits; ++e) {
    const size_t at = (rng() % 3 == 0 ? rng() % bytes.size() : rng() % region);
    switch (kind) {
      case 0: set(at, bytes[at] ^ static_cast<uint8_t>(1u << (rng() % 8))); break;
      case 1: set(at, static_cast<uint8_t>(rng())); break;
      case 2: {  // a 16-bit word set to an edge value
        static const uint16_t edge[] = {0, 1, 0x7fff, 0x8000, 0xffff, 0x00ff, 0xff00};
        const uint16_t v = edge[rng() % 7];
        set(at, static_cast<uint8_t>(v));
        if (at + 1 < bytes.size()) set(at + 1, static_cast<uint8_t>(v >> 8));
        break;
      }
      default: {  // a short range copied from elsewhere
        const size_t from = rng() % bytes.size();
        const size_t length = std::min<size_t>(1 + rng() % 64, bytes.size() - std::max(at, from));
        std::vector<uint8_t> piece(bytes.begin() + from, bytes.begin() + from + length);
        for (size_t i = 0; i < length; ++i) set(at + i, piece[i]);
      }
    }
  }
  ExpectClean(check, bytes, what);
  for (auto it = undo.rbegin(); it != undo.rend(); ++it) bytes[it->first] = it->second;
}

void RunCorpus(Check check, const std::vector<fs::path>& files, size_t focus, int mutations, bool every_block) {
  std::mt19937 rng(12345);
  for (const auto& path : files) {
    std::vector<uint8_t> bytes = Load(path);
    const std::string name = path.filename().string();
    const std::span<const uint8_t> all(bytes);
    ExpectClean(check, all, name);
    if (every_block)
      for (size_t cut = 0; cut < bytes.size(); cut += 512) ExpectClean(check, all.first(cut), name + " cut at " + std::to_string(cut));
    for (int k = 0; k < 20 && !bytes.empty(); ++k) {
      const size_t cut = rng() % bytes.size();
      ExpectClean(check, all.first(cut), name + " cut at " + std::to_string(cut));
    }
    // A mutation that still parses costs a full write and read: fewer for the large files.
    const int count = std::clamp<int>(static_cast<int>(40'000'000 / std::max<size_t>(bytes.size(), 1)), std::min(20, mutations), mutations);
    for (int k = 0; k < count; ++k) CheckMutation(check, bytes, rng, focus, name + " mutation " + std::to_string(k));
  }
}

fs::path CorpusDir(const std::string& kind) {
  const char* source = std::getenv("MOCAP_SOURCE_DIR");
  return fs::path(source ? source : ".") / "tests" / "fuzz" / "corpus" / kind;
}

TEST(FormatsFuzzRegression, C3dCorpus) {
  const auto data = testing::DataDir();
  if (data.empty()) GTEST_SKIP() << "real recordings absent";
  auto files = Files(data, {".c3d"});
  ASSERT_GT(files.size(), 30u);
  RunCorpus(CheckC3d, files, 8 * 1024, 150, true);
}

TEST(FormatsFuzzRegression, C3dFoundInputs) {
  const auto files = Files(CorpusDir("c3d"), {".c3d", ".bin"});
  for (const auto& path : files) ExpectClean(CheckC3d, Load(path), path.filename().string());
  // Files this code writes, in all six encodings, and mutations of them.
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> frames(40, {Eigen::Vector3d(0.1, 0.2, 0.3), std::nullopt});
  for (auto storage : {formats::C3dStorage::kInteger, formats::C3dStorage::kFloat})
    for (auto processor : {formats::C3dProcessor::kIntel, formats::C3dProcessor::kDec, formats::C3dProcessor::kSgi}) {
      auto bytes = formats::SerializeC3d(formats::MakeMarkerC3d({"A", "B"}, 100, frames), {storage, processor});
      ASSERT_TRUE(bytes.ok());
      ExpectClean(CheckC3d, bytes.value(), "written");
      std::mt19937 rng(static_cast<unsigned>(bytes->size()));
      for (int k = 0; k < 300; ++k) CheckMutation(CheckC3d, bytes.value(), rng, 2048, "written mutation " + std::to_string(k));
    }
}

TEST(FormatsFuzzRegression, TrcAndBvhCorpus) {
  RunCorpus(CheckTrc, Files(testing::DataDir(), {".trc"}), 2048, 200, false);
  RunCorpus(CheckTrc, Files(CorpusDir("trc"), {".trc"}), 2048, 0, false);
  RunCorpus(CheckBvh, Files(CorpusDir("bvh"), {".bvh"}), 2048, 0, false);
  formats::BvhFile bvh;
  bvh.joints.push_back(formats::MakeBvhJoint("Hips", -1, {0, 0, 0}, true));
  bvh.joints.push_back(formats::MakeBvhJoint("Spine", 0, {0, 10, 0}));
  bvh.frames.assign(3, std::vector<double>(9, 1.5));
  const std::string text = formats::SerializeBvh(bvh).value();
  std::vector<uint8_t> bytes(text.begin(), text.end());
  ExpectClean(CheckBvh, bytes, "written bvh");
  std::mt19937 rng(99);
  for (int k = 0; k < 500; ++k) CheckMutation(CheckBvh, bytes, rng, bytes.size(), "bvh mutation " + std::to_string(k));
  for (size_t cut = 0; cut < bytes.size(); cut += 7) ExpectClean(CheckBvh, std::span<const uint8_t>(bytes).first(cut), "bvh cut");
}

}  // namespace
}  // namespace mocap::fuzz
