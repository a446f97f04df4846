// Small hand-built skeletons whose kinematics can be worked out on paper.
#pragma once

#include "mocap/v1/skeleton.pb.h"

namespace mocap::model::testing {

// A planar arm: root "Base" at the origin, "Upper" 0.3 m along +x (ball), "Lower" 0.25 m further
// along +x (hinge about z), one marker at the end of each bone.
inline v1::SkeletonModel PlanarArm() {
  v1::SkeletonModel m;
  m.set_name("arm");
  auto* base = m.add_bones();
  base->set_name("Base");
  auto* upper = m.add_bones();
  upper->set_name("Upper");
  upper->set_parent("Base");
  upper->set_joint(v1::JOINT_TYPE_BALL);
  upper->mutable_rest_offset()->set_x(0.0);
  auto* lower = m.add_bones();
  lower->set_name("Lower");
  lower->set_parent("Upper");
  lower->set_joint(v1::JOINT_TYPE_HINGE);
  lower->mutable_rest_offset()->set_x(0.3);
  lower->add_axes()->set_z(1.0);
  auto* limit = lower->add_limits();
  limit->set_min_rad(0.0);
  limit->set_max_rad(2.5);
  auto* mu = m.add_markers();
  mu->set_name("elbow");
  mu->set_bone("Upper");
  mu->mutable_offset()->set_x(0.3);
  auto* ml = m.add_markers();
  ml->set_name("wrist");
  ml->set_bone("Lower");
  ml->mutable_offset()->set_x(0.25);
  return m;
}

}  // namespace mocap::model::testing
