#include "calibrator/one_axis_joints.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibrator/bone_motion.h"
#include "services/model/kinematics.h"

namespace mocap::calibrator {
namespace {

// Per bone, its motion: from its own markers when they give a frame, else from its markers and
// the centres of its joints (virtual markers appended to a copy of the sequence).
std::vector<BoneMotion> BoneFrames(const LabelledSequence& sequence,
                                   const std::vector<std::vector<int>>& markers_of_bone,
                                   const std::vector<JointEstimate>& joints) {
  std::vector<BoneMotion> frames;
  LabelledSequence work;
  bool copied = false;
  for (size_t b = 0; b < markers_of_bone.size(); ++b) {
    BoneMotion own = EstimateBoneMotion(sequence, markers_of_bone[b]);
    if (own.rigid) {
      frames.push_back(std::move(own));
      continue;
    }
    if (!copied) {
      work = sequence;
      copied = true;
    }
    std::vector<int> points = markers_of_bone[b];
    for (const JointEstimate& j : joints)
      if ((j.bone_a == static_cast<int>(b) || j.bone_b == static_cast<int>(b)) &&
          static_cast<int>(j.world.size()) == sequence.frame_count) {
        work.positions.push_back(j.world);
        points.push_back(work.marker_count() - 1);
      }
    frames.push_back(EstimateBoneMotion(work, points));
  }
  return frames;
}

// The spread of b's rotation relative to a about its mean, per principal axis (largest first),
// and the main axis in a's frame. False with fewer than `min_frames` frames.
bool RotationSpreads(const BoneMotion& fa, const BoneMotion& fb, int min_frames,
                     Eigen::Vector3d* spread, Eigen::Vector3d* axis) {
  std::vector<Eigen::Matrix3d> relative;
  for (size_t f = 0; f < fa.valid.size() && f < fb.valid.size(); ++f)
    if (fa.valid[f] && fb.valid[f])
      relative.push_back(fa.world_from_local[f].linear().transpose() *
                         fb.world_from_local[f].linear());
  if (static_cast<int>(relative.size()) < min_frames) return false;
  // The mean relative rotation: two steps of the Karcher mean from the first frame.
  Eigen::Matrix3d mean = relative[0];
  std::vector<Eigen::Vector3d> v(relative.size());
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < relative.size(); ++i) {
      v[i] =
          model::RotationVectorFromQuaternion(Eigen::Quaterniond(relative[i] * mean.transpose()));
      sum += v[i];
    }
    const Eigen::Vector3d step = sum / static_cast<double>(relative.size());
    if (pass == 2) break;
    mean = Eigen::AngleAxisd(step.norm(), step.norm() > 1e-12 ? Eigen::Vector3d(step.normalized())
                                                              : Eigen::Vector3d::UnitX())
               .toRotationMatrix() *
           mean;
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& x : v) centre += x;
  centre /= static_cast<double>(v.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& x : v) scatter += (x - centre) * (x - centre).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter / static_cast<double>(v.size()));
  for (int k = 0; k < 3; ++k) (*spread)[k] = std::sqrt(std::max(0.0, eig.eigenvalues()(2 - k)));
  *axis = eig.eigenvectors().col(2);
  return true;
}

// The child's far end in frame f: its one child joint, else the centroid of its markers when
// all are seen. False when unknown.
bool FarEnd(const LabelledSequence& s, const std::vector<int>& child_markers,
            const JointEstimate* distal, int f, Eigen::Vector3d* out) {
  if (distal) {
    if (!IsPresent(distal->world[f])) return false;
    *out = distal->world[f];
    return true;
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int m : child_markers) {
    if (!s.present(m, f)) return false;
    sum += s.positions[m][f];
  }
  *out = sum / static_cast<double>(child_markers.size());
  return !child_markers.empty();
}

// The child's markers' distances from `centre` (the parent's frame): the RMS over markers of
// each distance's standard deviation over the frames both are seen in, metres.
double DistanceSpread(const LabelledSequence& s, const BoneMotion& parent,
                      const std::vector<int>& child_markers, const Eigen::Vector3d& centre) {
  double sum = 0;
  int used = 0;
  for (int m : child_markers) {
    double d1 = 0, d2 = 0;
    int n = 0;
    for (int f = 0; f < s.frame_count; ++f) {
      if (!parent.valid[f] || !s.present(m, f)) continue;
      const double d = (parent.world_from_local[f].inverse() * s.positions[m][f] - centre).norm();
      d1 += d;
      d2 += d * d;
      ++n;
    }
    if (n < 2) continue;
    sum += std::max(0.0, d2 / n - (d1 / n) * (d1 / n));
    ++used;
  }
  return used == 0 ? -1 : std::sqrt(sum / used);
}

// The child joint that continues bone `b`'s limb, null when there is none or more than one: the
// far end of the limb is there.
const JointEstimate* DistalJoint(const std::vector<JointEstimate>& joints,
                                 const std::vector<std::vector<int>>& markers_of_bone, int b) {
  const JointEstimate* distal = nullptr;
  int distal_count = 0;
  // A child joint to a bone of one marker is no continuation of the limb (a marker the
  // clustering left alone, a finger): the far end is the one child of two markers or more.
  for (const JointEstimate& j : joints)
    if (j.bone_a == b && markers_of_bone[j.bone_b].size() >= 2) {
      distal = &j;
      ++distal_count;
    }
  if (distal_count != 1) distal = nullptr;
  return distal;
}

// Sums over the frames of a joint turned about the axis `u` (in the parent's frame) that place
// it on that axis.
struct AxisSums {
  // The centre in a's frame (the mean over the frames), and the offset of the far end from it
  // along the axis (summed).
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double along = 0;
  int n_centre = 0, n_along = 0;
  // The axis in b's frame (summed), to move the centre in the frames where only b is known.
  Eigen::Vector3d u_b = Eigen::Vector3d::Zero();
};

// The centre in a's frame, and the mean offset of the far end from it along the axis.
AxisSums SumAlongAxis(const LabelledSequence& sequence, const BoneMotion& fa,
                      const BoneMotion& fb, const JointEstimate& joint, const Eigen::Vector3d& u,
                      const std::vector<int>& child_markers, const JointEstimate* distal) {
  AxisSums s;
  for (int f = 0; f < sequence.frame_count; ++f) {
    if (!fa.valid[f] || !IsPresent(joint.world[f])) continue;
    const Eigen::Isometry3d a_from_world = fa.world_from_local[f].inverse();
    s.centre += a_from_world * joint.world[f];
    ++s.n_centre;
    if (fb.valid[f])
      s.u_b += fb.world_from_local[f].linear().transpose() * (fa.world_from_local[f].linear() * u);
    Eigen::Vector3d far;
    if (!FarEnd(sequence, child_markers, distal, f, &far)) continue;
    s.along += u.dot(a_from_world * far);
    ++s.n_along;
  }
  if (s.n_centre > 0) s.centre /= s.n_centre;
  return s;
}

// The move of the centre along the axis that puts the far end in its plane. A joint whose
// centre the data fix is no joint left free along its axis: `measured` is then no longer
// one-axis, and the move is not made.
double ShiftAlongAxis(const LabelledSequence& sequence, const BoneMotion& fa,
                      const std::vector<int>& child_markers, const Eigen::Vector3d& u,
                      const OneAxisJointOptions& options, const AxisSums& sums,
                      OneAxisJoint* measured) {
  if (measured->one_axis && sums.n_centre >= options.min_frames) {
    // Only where the data leave the centre free, as a hinge's: a knee that also turned about
    // its other axes (CMU 85_12's left knee, 0.66) has its place along the axis fixed by them,
    // and moving it there (46 mm) raised its joint cost from 5.1 to 12.7 mm.
    Eigen::Vector3d free_direction;
    measured->freedom = FreeDirection(sequence, fa, child_markers, sums.centre, &free_direction);
    if (measured->freedom < 0 || measured->freedom > options.max_freedom)
      measured->one_axis = false;
  }
  const Eigen::Vector3d& centre = sums.centre;
  const double shift =
      sums.n_along > 0 ? std::clamp(sums.along / sums.n_along - u.dot(centre),
                                    -options.max_shift_m, options.max_shift_m)
                       : 0;
  // A ball joint whose other axes turned enough to fix its centre (the studio's 40 s right hip,
  // 5.3 deg about each: its child's markers' distances spread 2.7 mm about the fitted centre,
  // 8.8 mm about the one 96 mm along the axis) is no joint left free there.
  if (measured->one_axis && sums.n_centre >= options.min_frames &&
      DistanceSpread(sequence, fa, child_markers, centre + shift * u) >
          options.max_cost_ratio * DistanceSpread(sequence, fa, child_markers, centre))
    measured->one_axis = false;
  return shift;
}

// Moves the joint `shift` along its axis, `u` in a's frame and `u_b` in b's, in every frame
// (by b's frame where a's is unknown) and in both bones' frames.
void MoveAlongAxis(const BoneMotion& fa, const BoneMotion& fb, const Eigen::Vector3d& u,
                   Eigen::Vector3d u_b, double shift, int frame_count, JointEstimate* joint) {
  u_b.normalize();
  for (int f = 0; f < frame_count; ++f) {
    if (!IsPresent(joint->world[f])) continue;
    if (fa.valid[f]) joint->world[f] += shift * (fa.world_from_local[f].linear() * u);
    else if (fb.valid[f]) joint->world[f] += shift * (fb.world_from_local[f].linear() * u_b);
  }
  joint->centre_in_a += shift * u;
  joint->centre_in_b += shift * u_b;
}

}  // namespace

std::string OneAxisWarning(const OneAxisJoint& joint, const std::string& name) {
  char text[256];
  std::snprintf(text, sizeof text,
                "the joint of %s moved about one axis only (RMS %.1f deg about it, %.1f deg about "
                "the next): its centre along that axis is estimated from the markers (moved "
                "%.0f mm)",
                name.c_str(), joint.spread_rad[0] * 180 / M_PI, joint.spread_rad[1] * 180 / M_PI,
                joint.shift_m * 1000);
  return text;
}

void PlaceOneAxisJoints(const LabelledSequence& sequence,
                        const std::vector<std::vector<int>>& markers_of_bone,
                        const OneAxisJointOptions& options, std::vector<JointEstimate>* joints,
                        OneAxisJointsSummary* summary) {
  OneAxisJointsSummary local;
  OneAxisJointsSummary& sum = summary ? *summary : local;
  sum = OneAxisJointsSummary{};
  const std::vector<BoneMotion> frames = BoneFrames(sequence, markers_of_bone, *joints);
  // Children first: a joint is placed relative to its child's far end, which may be a joint
  // placed by this rule itself (a shoulder by its elbow). Joints come parents first.
  for (auto it = joints->rbegin(); it != joints->rend(); ++it) {
    JointEstimate& joint = *it;
    const int a = joint.bone_a, b = joint.bone_b;
    if (a < 0 || b < 0 || static_cast<int>(joint.world.size()) != sequence.frame_count) continue;
    const BoneMotion& fa = frames[a];
    const BoneMotion& fb = frames[b];
    if (!fa.rigid || !fb.rigid) continue;
    OneAxisJoint measured;
    measured.bone_a = a;
    measured.bone_b = b;
    Eigen::Vector3d u;
    if (!RotationSpreads(fa, fb, options.min_frames, &measured.spread_rad, &u)) continue;
    measured.one_axis = !joint.hinge &&
                        measured.spread_rad[0] >= options.min_main_rotation_rad &&
                        measured.spread_rad[1] <=
                            options.max_second_axis_ratio * measured.spread_rad[0];
    const JointEstimate* distal = DistalJoint(*joints, markers_of_bone, b);
    AxisSums sums;
    if (measured.one_axis)
      sums = SumAlongAxis(sequence, fa, fb, joint, u, markers_of_bone[b], distal);
    const double shift =
        ShiftAlongAxis(sequence, fa, markers_of_bone[b], u, options, sums, &measured);
    if (measured.one_axis && sums.n_centre >= options.min_frames &&
        sums.n_along >= options.min_frames && sums.u_b.norm() > 0) {
      MoveAlongAxis(fa, fb, u, sums.u_b, shift, sequence.frame_count, &joint);
      measured.shift_m = shift;
      ++sum.placed;
      sum.warnings.push_back(OneAxisWarning(
          measured, "bones " + std::to_string(a) + " and " + std::to_string(b)));
    } else {
      measured.one_axis = false;
    }
    sum.joints.insert(sum.joints.begin(), measured);
  }
}

}  // namespace mocap::calibrator
