#include "services/sim/camera_rig.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "services/sim/random.h"

namespace mocap::sim {
namespace {

// Our projection against OpenCV's for the same camera, on points all over the view.
double MaxDifferenceToOpenCv(const v1::Camera& camera, int points, uint64_t seed) {
  const CameraModel model = CameraModel::FromProto(camera).value();
  Rng rng(seed);
  std::vector<cv::Point3d> world;
  std::vector<Eigen::Vector2d> ours;
  while (static_cast<int>(world.size()) < points) {
    const Eigen::Vector3d p(rng.Uniform(-2.5, 2.5), rng.Uniform(-2.5, 2.5), rng.Uniform(0, 2.2));
    Eigen::Vector2d pixel;
    if (!model.ProjectVisible(p, &pixel)) continue;
    world.emplace_back(p.x(), p.y(), p.z());
    ours.push_back(pixel);
  }
  cv::Mat r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.at<double>(i, j) = model.rotation()(i, j);
  cv::Mat rvec, tvec(3, 1, CV_64F);
  cv::Rodrigues(r, rvec);
  for (int i = 0; i < 3; ++i) tvec.at<double>(i) = model.translation()(i);
  const auto& in = camera.intrinsics();
  const cv::Matx33d k(in.fx(), 0, in.cx(), 0, in.fy(), in.cy(), 0, 0, 1);
  std::vector<double> dist(in.distortion().begin(), in.distortion().end());
  std::vector<cv::Point2d> theirs;
  cv::projectPoints(world, rvec, tvec, k, dist, theirs);
  double worst = 0;
  for (size_t i = 0; i < theirs.size(); ++i)
    worst = std::max(worst, std::hypot(theirs[i].x - ours[i].x(), theirs[i].y - ours[i].y()));
  return worst;
}

TEST(SimCameraRig, ProjectionEqualsCvProjectPoints) {
  const v1::CameraRig rig = MakeRig({}).value();
  ASSERT_EQ(rig.cameras_size(), 8);
  double worst = 0;
  for (const v1::Camera& c : rig.cameras()) worst = std::max(worst, MaxDifferenceToOpenCv(c, 500, 3));
  RecordProperty("max_difference_px", std::to_string(worst));
  EXPECT_LT(worst, 1e-9);
}

TEST(SimCameraRig, ProjectionEqualsCvProjectPointsWithRationalAndThinPrismTerms) {
  v1::Camera c = MakeRig({}).value().cameras(2);
  for (int coefficients : {4, 8, 12}) {
    c.mutable_intrinsics()->clear_distortion();
    const double d[12] = {-0.1, 0.02, 0.001, -0.0007, 0.003, 0.01, -0.004, 0.002,
                          0.0008, -0.0003, 0.0005, 0.0002};
    for (int i = 0; i < coefficients; ++i) c.mutable_intrinsics()->add_distortion(d[i]);
    EXPECT_LT(MaxDifferenceToOpenCv(c, 300, coefficients), 1e-9) << coefficients << " coefficients";
  }
}

TEST(SimCameraRig, CamerasSurroundTheVolumeAndEveryPointIsSeenByThree) {
  const v1::CameraRig rig = MakeRig({}).value();
  std::vector<CameraModel> cameras;
  for (const v1::Camera& c : rig.cameras()) {
    cameras.push_back(CameraModel::FromProto(c).value());
    EXPECT_NEAR(cameras.back().Centre().z(), 2.5, 0.2);
    EXPECT_GT(cameras.back().Centre().head<2>().norm(), 2.83);  // outside the 4 x 4 m volume
  }
  int fewest = 100;
  for (double x = -1.8; x <= 1.8; x += 0.3)
    for (double y = -1.8; y <= 1.8; y += 0.3)
      for (double z = 0.05; z <= 2.0; z += 0.3) {
        int seen = 0;
        Eigen::Vector2d pixel;
        for (const CameraModel& c : cameras) seen += c.ProjectVisible({x, y, z}, &pixel);
        fewest = std::min(fewest, seen);
      }
  EXPECT_GE(fewest, 3);
}

TEST(SimCameraRig, BadCamerasAndOptionsAreRefused) {
  v1::Camera c = MakeRig({}).value().cameras(0);
  c.mutable_intrinsics()->add_distortion(0.1);  // 6 coefficients
  const Result<CameraModel> bad = CameraModel::FromProto(c);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("cam0"), std::string::npos);
  RigOptions o;
  o.cameras = 0;
  EXPECT_FALSE(MakeRig(o).ok());
}

}  // namespace
}  // namespace mocap::sim
