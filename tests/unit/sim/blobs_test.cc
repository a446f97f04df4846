#include "services/sim/blobs.h"

#include <gtest/gtest.h>

#include "services/sim/blob_file.h"
#include "services/sim/ir_image.h"
#include "tests/util/test_paths.h"

namespace mocap::sim {
namespace {

Scenario Make(const std::string& name, double seconds, double ghost_rate = 0, double occlusion = 0) {
  ScenarioOptions o;
  o.name = name;
  o.seed = 21;
  o.seconds = seconds;
  o.ghost_rate = ghost_rate;
  o.occlusion = occlusion;
  return MakeScenario(o).value();
}

TEST(SimBlobs, CentroidsAreProjectionsWithTheNoiseAsked) {
  const Scenario s = Make("tpose", 1);
  BlobOptions o;
  o.centroid_noise_px = 0.2;
  o.drop_rate = 0;
  o.merge_factor = 0;  // keep every image separate to compare one to one
  BlobRenderer renderer(s, o);
  ASSERT_TRUE(renderer.status().ok());
  std::vector<v1::BlobFrame> frames;
  std::vector<std::vector<BlobTruth>> truth;
  double sum2 = 0;
  int n = 0;
  for (int f = 0; f < s.frame_count; f += 10) {
    renderer.Render(f, &frames, &truth);
    ASSERT_EQ(frames.size(), 8u);
    for (size_t c = 0; c < frames.size(); ++c) {
      EXPECT_EQ(frames[c].header().frame_number(), f);
      EXPECT_EQ(frames[c].camera_id(), "cam" + std::to_string(c));
      ASSERT_EQ(truth[c].size(), static_cast<size_t>(frames[c].blobs_size()));
      for (int b = 0; b < frames[c].blobs_size(); ++b) {
        const BlobTruth& t = truth[c][b];
        ASSERT_FALSE(t.ghost());
        Eigen::Vector2d pixel;
        ASSERT_TRUE(renderer.cameras()[c].Project(s.actors[t.actor].Marker(f, t.marker), &pixel));
        sum2 += (Eigen::Vector2d(frames[c].blobs(b).x(), frames[c].blobs(b).y()) - pixel).squaredNorm() / 2;
        ++n;
      }
    }
  }
  EXPECT_GT(n, 1000);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.2, 0.01);
}

TEST(SimBlobs, GhostDropAndOcclusionRatesMatchWhatIsAsked) {
  const Scenario s = Make("walk", 4, 0.1, 0.2);
  BlobOptions o;
  o.ghost_rate = 0.1;
  o.drop_rate = 0.05;
  BlobRenderer renderer(s, o);
  std::vector<v1::BlobFrame> frames;
  std::vector<std::vector<BlobTruth>> truth;
  int64_t ghosts = 0, real = 0;
  for (int f = 0; f < s.frame_count; ++f) {
    renderer.Render(f, &frames, &truth);
    for (const auto& camera : truth)
      for (const BlobTruth& t : camera) (t.ghost() ? ghosts : real)++;
  }
  const BlobSummary& sum = renderer.summary();
  EXPECT_NEAR(double(ghosts) / real, 0.1, 0.01);
  EXPECT_NEAR(double(sum.dropped) / (sum.in_view - sum.occluded), 0.05, 0.005);
  EXPECT_EQ(sum.ghosts, ghosts);
  EXPECT_EQ(sum.blobs, ghosts + real);
  // A marker the scenario hides at random (it has 2+ cameras but is missing) is in no camera.
  renderer.Render(100, &frames, &truth);
  const ActorTruth& a = s.actors[0];
  for (const auto& camera : truth)
    for (const BlobTruth& t : camera)
      if (!t.ghost() && t.merged == 1) {
        EXPECT_FALSE(!a.Observed(100, t.marker) && a.CameraCount(100, t.marker) >= 2);
      }
}

TEST(SimBlobs, OverlappingMarkersMergeIntoOneElongatedBlob) {
  // Markers a few cm apart (the wrist bar, the head) seen edge-on by a far camera fall onto each
  // other.
  Scenario s = Make("gym", 4);
  BlobOptions o;
  o.drop_rate = 0;
  o.merge_factor = 2.0;  // generous, so merges certainly happen
  BlobRenderer renderer(s, o);
  std::vector<v1::BlobFrame> frames;
  std::vector<std::vector<BlobTruth>> truth;
  int merged = 0;
  for (int f = 0; f < s.frame_count; ++f) {
    renderer.Render(f, &frames, &truth);
    for (size_t c = 0; c < frames.size(); ++c)
      for (int b = 0; b < frames[c].blobs_size(); ++b)
        if (truth[c][b].merged > 1) {
          ++merged;
          EXPECT_GT(frames[c].blobs(b).major_axis_px(), frames[c].blobs(b).minor_axis_px());
        }
  }
  EXPECT_GT(merged, 0);
  EXPECT_EQ(renderer.summary().merged_away > 0, true);
}

TEST(SimBlobs, BlobFileRoundTripsAndRefusesTruncation) {
  const Scenario s = Make("tpose", 0.5);
  BlobRenderer renderer(s, BlobOptions{});
  const auto path = testing::ScratchDir() / "blobs.pb";
  std::vector<v1::BlobFrame> written;
  {
    Result<BlobFileWriter> writer = BlobFileWriter::Create(path);
    ASSERT_TRUE(writer.ok());
    std::vector<v1::BlobFrame> frames;
    for (int f = 0; f < s.frame_count; ++f) {
      renderer.Render(f, &frames, nullptr);
      for (const auto& frame : frames) {
        ASSERT_TRUE(writer->Write(frame).ok());
        written.push_back(frame);
      }
    }
    ASSERT_TRUE(writer->Close().ok());
  }
  Result<std::vector<v1::BlobFrame>> read = ReadBlobFile(path);
  ASSERT_TRUE(read.ok()) << read.status().message();
  ASSERT_EQ(read->size(), written.size());
  for (size_t i = 0; i < written.size(); ++i)
    ASSERT_EQ(read.value()[i].SerializeAsString(), written[i].SerializeAsString());
  // Cut the file in the middle of a message.
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 7);
  Result<std::vector<v1::BlobFrame>> cut = ReadBlobFile(path);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().message().find("byte"), std::string::npos);
  EXPECT_FALSE(ReadBlobFile(testing::ScratchDir() / "absent.pb").ok());
}

TEST(SimIrImage, SpotsSitAtTheBlobCentroidsOnANoisyDarkBackground) {
  v1::BlobFrame frame;
  frame.set_width(200);
  frame.set_height(120);
  frame.set_camera_id("cam0");
  v1::Blob* b = frame.add_blobs();
  b->set_x(60.3);
  b->set_y(40.7);
  b->set_area_px(M_PI * 4 * 4);
  b->set_intensity(220 * b->area_px());
  IrImageOptions o;
  const v1::CameraImage image = RenderIrImage(frame, o, 1);
  ASSERT_EQ(image.pixels().size(), 200u * 120u);
  auto at = [&](int x, int y) { return static_cast<uint8_t>(image.pixels()[y * 200 + x]); };
  EXPECT_EQ(at(60, 41), 255);  // saturated centre
  // Thresholded centroid as a detector would compute it.
  double sx = 0, sy = 0, sw = 0, background = 0, background2 = 0;
  int nb = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 200; ++x) {
      const double v = at(x, y);
      if (v > 40) {
        sx += x * (v - 40);
        sy += y * (v - 40);
        sw += v - 40;
      } else if (std::hypot(x - 60.3, y - 40.7) > 15) {
        background += v;
        background2 += v * v;
        ++nb;
      }
    }
  EXPECT_NEAR(sx / sw, 60.3, 0.05);
  EXPECT_NEAR(sy / sw, 40.7, 0.05);
  const double mean = background / nb;
  EXPECT_NEAR(mean, o.background, 0.3);
  EXPECT_NEAR(std::sqrt(background2 / nb - mean * mean), o.read_noise, 0.3);
}

}  // namespace
}  // namespace mocap::sim
