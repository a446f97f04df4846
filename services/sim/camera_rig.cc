#include "services/sim/camera_rig.h"

#include <cmath>

#include "services/model/skeleton.h"
#include "services/sim/random.h"

namespace mocap::sim {

using Eigen::Vector3d;

Status RigOptions::Validate() const {
  auto bad = [](const std::string& what, double v, const std::string& range) {
    return InvalidArgument("rig " + what + " " + std::to_string(v) + " out of range (" + range + ")");
  };
  if (cameras < 1 || cameras > 64) return bad("cameras", cameras, "1..64");
  if (!(volume_side_m >= 0.5 && volume_side_m <= 50)) return bad("volume_side_m", volume_side_m, "0.5..50 m");
  if (!(mount_height_m > 0.2 && mount_height_m <= 20)) return bad("mount_height_m", mount_height_m, "0.2..20 m");
  if (!(aim_height_m >= 0 && aim_height_m <= 20)) return bad("aim_height_m", aim_height_m, "0..20 m");
  if (!(ring_radius_m >= 0 && ring_radius_m <= 100)) return bad("ring_radius_m", ring_radius_m, "0..100 m");
  if (width_px < 16 || width_px > 16384) return bad("width_px", width_px, "16..16384");
  if (height_px < 16 || height_px > 16384) return bad("height_px", height_px, "16..16384");
  if (!(focal_px > 10 && focal_px < 1e5)) return bad("focal_px", focal_px, "10..1e5");
  for (double d : distortion)
    if (!std::isfinite(d) || std::abs(d) > 1) return bad("distortion coefficient", d, "-1..1");
  if (!(lens_spread >= 0 && lens_spread <= 0.5)) return bad("lens_spread", lens_spread, "0..0.5");
  if (!(aim_jitter_rad >= 0 && aim_jitter_rad <= 0.3)) return bad("aim_jitter_rad", aim_jitter_rad, "0..0.3");
  if (!(position_jitter_m >= 0 && position_jitter_m <= 1)) return bad("position_jitter_m", position_jitter_m, "0..1 m");
  if (!(frame_rate_hz > 0 && frame_rate_hz <= 2000)) return bad("frame_rate_hz", frame_rate_hz, "0..2000 Hz");
  return Status::Ok();
}

Result<v1::CameraRig> MakeRig(const RigOptions& o) {
  if (Status s = o.Validate(); !s.ok()) return s;
  Rng rng(MixSeed(o.seed, kSeedRig));
  const double ring =
      o.ring_radius_m > 0 ? o.ring_radius_m : o.volume_side_m / std::sqrt(2.0) + 0.6;
  v1::CameraRig rig;
  for (int i = 0; i < o.cameras; ++i) {
    const double angle = M_PI / 4 + 2 * M_PI * i / o.cameras;
    const Vector3d centre = Vector3d(ring * std::cos(angle), ring * std::sin(angle), o.mount_height_m) +
                            o.position_jitter_m * Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) / std::sqrt(3.0);
    Vector3d target(0, 0, o.aim_height_m);
    const Vector3d forward0 = (target - centre).normalized();
    // Aim error: tilt the optical axis by a small random rotation.
    const Vector3d tilt = o.aim_jitter_rad * Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) / std::sqrt(3.0);
    const Vector3d forward =
        (tilt.norm() > 0 ? Eigen::AngleAxisd(tilt.norm(), tilt.normalized()) * forward0 : forward0).normalized();
    const Vector3d right = forward.cross(Vector3d::UnitZ()).normalized();
    const Vector3d down = forward.cross(right);
    Eigen::Matrix3d r;
    r.row(0) = right;
    r.row(1) = down;
    r.row(2) = forward;
    const Vector3d t = -r * centre;

    v1::Camera* cam = rig.add_cameras();
    cam->set_id("cam" + std::to_string(i));
    cam->set_frame_rate_hz(o.frame_rate_hz);
    v1::CameraIntrinsics* in = cam->mutable_intrinsics();
    in->set_width(o.width_px);
    in->set_height(o.height_px);
    const double f = o.focal_px * (1 + o.lens_spread * 0.2 * std::clamp(rng.Normal(), -2.0, 2.0));
    in->set_fx(f);
    in->set_fy(f * (1 + 1e-3 * std::clamp(rng.Normal(), -2.0, 2.0)));
    in->set_cx((o.width_px - 1) / 2.0 + 4 * std::clamp(rng.Normal(), -2.0, 2.0));
    in->set_cy((o.height_px - 1) / 2.0 + 4 * std::clamp(rng.Normal(), -2.0, 2.0));
    for (double d : o.distortion)
      in->add_distortion(d * (1 + o.lens_spread * std::clamp(rng.Normal(), -2.0, 2.0)));
    model::ToProto(Eigen::Quaterniond(r).normalized(), cam->mutable_extrinsics()->mutable_rotation());
    model::ToProto(t, cam->mutable_extrinsics()->mutable_translation());
  }
  char description[200];
  std::snprintf(description, sizeof description,
                "mocap-sim rig: %d cameras on a %.2f m ring, %.2f m high, around a %.1f x %.1f m "
                "volume; seed %llu",
                o.cameras, ring, o.mount_height_m, o.volume_side_m, o.volume_side_m,
                static_cast<unsigned long long>(o.seed));
  rig.set_description(description);
  rig.set_reprojection_rms_px(0);
  return rig;
}

Result<CameraModel> CameraModel::FromProto(const v1::Camera& camera) {
  CameraModel m;
  m.id_ = camera.id();
  const std::string where = "camera '" + camera.id() + "'";
  const v1::CameraIntrinsics& in = camera.intrinsics();
  if (in.width() == 0 || in.height() == 0) return InvalidArgument(where + ": zero image size");
  if (!(in.fx() > 0 && in.fy() > 0) || !std::isfinite(in.fx()) || !std::isfinite(in.fy()))
    return InvalidArgument(where + ": focal lengths must be positive");
  if (!std::isfinite(in.cx()) || !std::isfinite(in.cy()))
    return InvalidArgument(where + ": principal point not finite");
  const int n = in.distortion_size();
  if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12)
    return InvalidArgument(where + ": " + std::to_string(n) +
                           " distortion coefficients (valid: 0, 4, 5, 8 or 12)");
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(in.distortion(i))) return InvalidArgument(where + ": distortion not finite");
    m.d_[i] = in.distortion(i);
  }
  m.width_ = static_cast<int>(in.width());
  m.height_ = static_cast<int>(in.height());
  m.fx_ = in.fx();
  m.fy_ = in.fy();
  m.cx_ = in.cx();
  m.cy_ = in.cy();
  const v1::Quaternion& q = camera.extrinsics().rotation();
  const double qn = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (!std::isfinite(qn) || (qn != 0 && std::abs(qn - 1) > 1e-3))
    return InvalidArgument(where + ": extrinsic rotation is not a unit quaternion (norm " +
                           std::to_string(qn) + ")");
  m.rotation_ = model::ToEigen(q).toRotationMatrix();
  m.translation_ = model::ToEigen(camera.extrinsics().translation());
  if (!m.translation_.allFinite()) return InvalidArgument(where + ": translation not finite");
  return m;
}

bool CameraModel::ProjectCamera(const Eigen::Vector3d& c, Eigen::Vector2d* pixel) const {
  if (!(c.z() > 0.01)) return false;
  const double x = c.x() / c.z(), y = c.y() / c.z();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + d_[0] * r2 + d_[1] * r4 + d_[4] * r6) /
                        (1 + d_[5] * r2 + d_[6] * r4 + d_[7] * r6);
  const double xd = x * radial + 2 * d_[2] * x * y + d_[3] * (r2 + 2 * x * x) + d_[8] * r2 + d_[9] * r4;
  const double yd = y * radial + d_[2] * (r2 + 2 * y * y) + 2 * d_[3] * x * y + d_[10] * r2 + d_[11] * r4;
  *pixel = Eigen::Vector2d(fx_ * xd + cx_, fy_ * yd + cy_);
  return true;
}

bool CameraModel::ProjectVisible(const Eigen::Vector3d& world, Eigen::Vector2d* pixel,
                                 double margin_px) const {
  const Vector3d c = ToCamera(world);
  if (!(c.z() > 0.01)) return false;
  // 1.25 x the half field of the image's corners, in undistorted normalised coordinates.
  const double hx = 1.25 * std::max(cx_, width_ - cx_) / fx_;
  const double hy = 1.25 * std::max(cy_, height_ - cy_) / fy_;
  if (std::abs(c.x()) > hx * c.z() || std::abs(c.y()) > hy * c.z()) return false;
  Eigen::Vector2d p;
  ProjectCamera(c, &p);
  if (!InImage(p, margin_px)) return false;
  *pixel = p;
  return true;
}

}  // namespace mocap::sim
