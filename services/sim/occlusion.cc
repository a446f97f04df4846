#include "services/sim/occlusion.h"

#include <algorithm>

#include "services/sim/blobs.h"

namespace mocap::sim {

using Eigen::Vector3d;

double SegmentSegmentDistanceSquared(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0,
                                     const Vector3d& q1) {
  const Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s, t;
  if (a <= 1e-18 && e <= 1e-18) return r.squaredNorm();
  if (a <= 1e-18) {
    s = 0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p0 + d1 * s - (q0 + d2 * t)).squaredNorm();
}

void WorldCapsules::Clear() {
  a_.clear();
  b_.clear();
  r_.clear();
  groups_.clear();
}

void WorldCapsules::Add(const ActorBody& body, std::span<const Eigen::Isometry3d> world_from_bone,
                        int actor) {
  Group g;
  g.first = static_cast<int>(a_.size());
  Vector3d lo = Vector3d::Constant(1e30), hi = Vector3d::Constant(-1e30);
  for (const Capsule& c : body.capsules) {
    const Eigen::Isometry3d& x = world_from_bone[c.bone];
    a_.push_back(x * c.a);
    b_.push_back(x * c.b);
    r_.push_back(c.radius_m);
    lo = lo.cwiseMin(a_.back() - Vector3d::Constant(c.radius_m)).cwiseMin(b_.back() - Vector3d::Constant(c.radius_m));
    hi = hi.cwiseMax(a_.back() + Vector3d::Constant(c.radius_m)).cwiseMax(b_.back() + Vector3d::Constant(c.radius_m));
  }
  g.last = static_cast<int>(a_.size());
  g.centre = (lo + hi) / 2;
  g.radius = (hi - lo).norm() / 2;
  (void)actor;
  if (g.last > g.first) groups_.push_back(g);
}

bool WorldCapsules::Blocks(const Vector3d& eye, const Vector3d& point, double skin_m) const {
  const Vector3d d = point - eye;
  const double length = d.norm();
  if (length <= skin_m) return false;
  const Vector3d end = point - d * (skin_m / length);
  for (const Group& g : groups_) {
    // Cull actors whose bounding sphere the sight line misses.
    const Vector3d w = g.centre - eye;
    const double t = std::clamp(w.dot(d) / (length * length), 0.0, 1.0);
    if ((eye + t * d - g.centre).squaredNorm() > g.radius * g.radius) continue;
    for (int i = g.first; i < g.last; ++i)
      if (SegmentSegmentDistanceSquared(eye, end, a_[i], b_[i]) < r_[i] * r_[i]) return true;
  }
  return false;
}

void WorldCapsules::SetEye(const Vector3d& eye) {
  eye_ = eye;
  const size_t n = a_.size();
  eye_direction_.resize(n);
  eye_near_.resize(n);
  eye_cos_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Vector3d centre = (a_[i] + b_[i]) / 2;
    const double radius = (b_[i] - a_[i]).norm() / 2 + r_[i];
    const Vector3d to = centre - eye;
    const double d = to.norm();
    eye_direction_[i] = d > 0 ? Vector3d(to / d) : Vector3d::UnitZ();
    eye_near_[i] = d - radius;
    // Inside the sphere: every direction may hit (cosine -1 accepts all).
    eye_cos_[i] = d > radius ? std::sqrt(1 - (radius / d) * (radius / d)) : -1.0;
  }
}

bool WorldCapsules::BlocksFromEye(const Vector3d& point, double skin_m) const {
  const Vector3d d = point - eye_;
  const double length = d.norm();
  if (length <= skin_m) return false;
  const Vector3d u = d / length;
  const Vector3d end = point - u * skin_m;
  const double reach = length - skin_m;
  for (size_t i = 0; i < a_.size(); ++i) {
    if (eye_near_[i] > reach || u.dot(eye_direction_[i]) < eye_cos_[i]) continue;
    if (SegmentSegmentDistanceSquared(eye_, end, a_[i], b_[i]) < r_[i] * r_[i]) return true;
  }
  return false;
}

bool SegmentHitsCapsules(const Vector3d& eye, const Vector3d& point, std::span<const Vector3d> a,
                         std::span<const Vector3d> b, std::span<const double> r, double skin_m) {
  const Vector3d d = point - eye;
  const double length = d.norm();
  if (length <= skin_m) return false;
  const Vector3d end = point - d * (skin_m / length);
  for (size_t i = 0; i < a.size(); ++i)
    if (SegmentSegmentDistanceSquared(eye, end, a[i], b[i]) < r[i] * r[i]) return true;
  return false;
}

}  // namespace mocap::sim
