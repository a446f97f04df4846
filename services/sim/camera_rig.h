// The studio's cameras: a synthetic rig (mocap.v1.CameraRig, what rig.json holds) and the
// pinhole-plus-OpenCV-distortion projection that every stage of the system agrees on.
//
// The projection is OpenCV's (cv::projectPoints) written out, so that the truth does not depend
// on the library it judges, and tested against it to 1e-9 px:
//   x' = (R X + t).xy / z;  r² = |x'|²
//   x'' = x' (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶) + tangential(p1, p2)
//         + thin prism (s1..s4)
//   u = fx x''.x + cx,  v = fy x''.y + cy
//
//   Result<v1::CameraRig> rig = MakeRig({.cameras = 8});
//   Result<CameraModel> cam = CameraModel::FromProto(rig->cameras(0));
//   Eigen::Vector2d pixel;
//   if (cam->Project(Eigen::Vector3d(0, 0, 1), &pixel)) ...
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>

#include "mocap/v1/rig.pb.h"
#include "services/base/status.h"

namespace mocap::sim {

struct RigOptions {
  // Number of cameras, 1..64: placed evenly on a ring around the volume, starting at a corner.
  int cameras = 8;
  // Side of the square capture volume centred on the world origin, metres (floor at z = 0).
  double volume_side_m = 4.0;
  // Height of the cameras, metres; each aims at the point `aim_height_m` above the volume centre.
  double mount_height_m = 2.5;
  double aim_height_m = 0.9;
  // Distance of the ring from the volume centre, metres; 0 = the volume's half diagonal + 0.6 m.
  double ring_radius_m = 0;
  // Sensor (a 2.2 MP machine-vision IR camera) and lens: ~78° horizontal field of view.
  int width_px = 2048;
  int height_px = 1088;
  double focal_px = 1250;
  // Barrel distortion of a wide lens (OpenCV k1, k2, p1, p2, k3); each camera's coefficients and
  // focal length vary by up to `lens_spread` (relative), seeded.
  std::array<double, 5> distortion = {-0.08, 0.012, 0.0004, -0.0003, 0.0};
  double lens_spread = 0.05;
  // Random mounting error of each camera: aim (radians) and position (metres).
  double aim_jitter_rad = 0.02;
  double position_jitter_m = 0.05;
  double frame_rate_hz = 120;
  uint64_t seed = 1;

  Status Validate() const;
};

// Camera ids are "cam0", "cam1", ...; the description names the options and seed.
Result<v1::CameraRig> MakeRig(const RigOptions& options);

// One camera, unpacked for fast projection.
class CameraModel {
 public:
  CameraModel() = default;
  // Accepts 0, 4, 5, 8 or 12 distortion coefficients (OpenCV's order; 14 = tilted sensor is
  // refused); errors name the camera.
  static Result<CameraModel> FromProto(const v1::Camera& camera);

  const std::string& id() const { return id_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  // camera_from_world rotation and translation (OpenCV's R, t).
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  // The optical centre in the world.
  Eigen::Vector3d Centre() const { return -rotation_.transpose() * translation_; }

  // Camera coordinates of a world point.
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& world) const {
    return rotation_ * world + translation_;
  }
  // Distorted pixel of a point in camera coordinates; false (pixel untouched) when z ≤ 1 cm.
  bool ProjectCamera(const Eigen::Vector3d& camera, Eigen::Vector2d* pixel) const;
  bool Project(const Eigen::Vector3d& world, Eigen::Vector2d* pixel) const {
    return ProjectCamera(ToCamera(world), pixel);
  }
  // Projects a world point that the camera really images: in front, within the lens's field
  // (a polynomial distortion folds points far outside the field back into the image; those are
  // refused), and inside the image with `margin_px` to spare.
  bool ProjectVisible(const Eigen::Vector3d& world, Eigen::Vector2d* pixel,
                      double margin_px = 0) const;
  // Inside the image with `margin_px` to spare (pixel centres run 0..width-1).
  bool InImage(const Eigen::Vector2d& pixel, double margin_px = 0) const {
    return pixel.x() >= -0.5 + margin_px && pixel.y() >= -0.5 + margin_px &&
           pixel.x() <= width_ - 0.5 - margin_px && pixel.y() <= height_ - 0.5 - margin_px;
  }

 private:
  std::string id_;
  int width_ = 0, height_ = 0;
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
  // k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4, zero-filled.
  std::array<double, 12> d_{};
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_ = Eigen::Vector3d::Zero();
};

}  // namespace mocap::sim
