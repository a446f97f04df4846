// Flesh in the world for one frame: every actor's capsules posed by forward kinematics, and the
// test whether a camera's line of sight to a marker passes through any of them. Shared by the
// scenario (which markers at least two cameras see) and the blob renderer (which blobs a camera
// gets).
#pragma once

#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "services/sim/body.h"

namespace mocap::sim {

class WorldCapsules {
 public:
  void Clear();
  // Appends `body`'s capsules posed by `world_from_bone`, tagged with `actor`.
  void Add(const ActorBody& body, std::span<const Eigen::Isometry3d> world_from_bone, int actor);
  // True when the segment eye -> point passes through a capsule, ignoring the last `skin_m` of
  // the segment (the marker's own ball and base sit there).
  bool Blocks(const Eigen::Vector3d& eye, const Eigen::Vector3d& point, double skin_m) const;

  // The same test for many points seen from one eye: SetEye once (after the last Add), then
  // BlocksFromEye per point. Capsules off the sight line's cone are rejected with a dot
  // product, which makes this several times faster than Blocks.
  void SetEye(const Eigen::Vector3d& eye);
  bool BlocksFromEye(const Eigen::Vector3d& point, double skin_m) const;

  std::span<const Eigen::Vector3d> a() const { return a_; }
  std::span<const Eigen::Vector3d> b() const { return b_; }
  std::span<const double> r() const { return r_; }

 private:
  std::vector<Eigen::Vector3d> a_, b_;
  std::vector<double> r_;
  // Per actor: a bounding sphere of its capsules and the range [first, last) of them.
  struct Group {
    Eigen::Vector3d centre;
    double radius;
    int first, last;
  };
  std::vector<Group> groups_;
  // Per capsule as seen from the eye: unit direction to its bounding sphere, the distance to
  // the sphere's near side, and the cosine of the cone that contains the sphere.
  Eigen::Vector3d eye_ = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> eye_direction_;
  std::vector<double> eye_near_, eye_cos_;
};

// Squared distance between segments p0-p1 and q0-q1 (Ericson, Real-Time Collision Detection,
// 5.1.9).
double SegmentSegmentDistanceSquared(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                     const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

}  // namespace mocap::sim
