// BVH (Biovision Hierarchy): a skeleton's joint tree and its motion as Euler angles, the file
// animation tools (Blender, MotionBuilder, Maya) import. Written for them, read back for tests.
//
// A BvhFile is plain data: joints in depth-first order (a parent before its children), each
// with its offset from the parent in the rest pose and its channels; one row of channel values
// per frame, in joint order. The file stores exactly these numbers:
//   - units: whatever the caller put in (the file has none). Animation tools assume
//     centimetres; the convenience constructors below take metres and write centimetres.
//   - axes: as given. This system's world is Z up; most animation tools expect Y up, so
//     ZUpToYUp() turns positions (and, conjugated, rotations) before they go in. The tracker's
//     --bvh output is Y up, centimetres.
//   - rotations: Euler angles in degrees, applied in the order the channels are listed
//     (intrinsic). The default, and what MotionBuilder writes, is Zrotation Xrotation Yrotation:
//     R = Rz(z) · Rx(x) · Ry(y).
//
//   BvhFile bvh;
//   bvh.frame_time_s = 1.0 / 120;
//   bvh.joints.push_back(MakeBvhJoint("Hips", -1, {0, 0, 0}, /*root=*/true));
//   bvh.joints.push_back(MakeBvhJoint("Spine", 0, {0, 10, 0}));
//   bvh.joints[1].end_site = Eigen::Vector3d(0, 10, 0);
//   bvh.frames.push_back({0, 95, 0, /*hips zxy*/ 0, 0, 0, /*spine zxy*/ 5, 0, 0});
//   Status s = WriteBvh("take.bvh", bvh);
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "services/base/status.h"

namespace mocap::formats {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

// "Xposition" ... "Zrotation".
const char* BvhChannelName(BvhChannel channel);

struct BvhJoint {
  std::string name;
  int parent = -1;                    // index of the parent joint; -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // from the parent, rest pose
  std::vector<BvhChannel> channels;   // in file order
  std::optional<Eigen::Vector3d> end_site;  // a leaf's "End Site" offset
};

struct BvhFile {
  std::vector<BvhJoint> joints;       // depth-first: a parent before its children
  double frame_time_s = 1.0 / 120;
  std::vector<std::vector<double>> frames;  // one value per channel, joints in order

  // Sum of the joints' channel counts: the length of each frame.
  int ChannelCount() const;
  // Index in a frame of `joint`'s `channel`; -1 when the joint has no such channel.
  int ChannelIndex(int joint, BvhChannel channel) const;
  // Index of the joint with this name, or -1.
  int FindJoint(std::string_view name) const;
};

// A joint with the usual channels: a root gets Xposition Yposition Zposition Zrotation
// Xrotation Yrotation, any other joint Zrotation Xrotation Yrotation.
BvhJoint MakeBvhJoint(std::string name, int parent, const Eigen::Vector3d& offset, bool root = false);

// Writes BVH text (6 decimals, tabs for indentation, "\n" line ends). Fails on a hierarchy that
// is not depth-first, a frame of the wrong length or a non-finite value.
Status WriteBvh(const std::filesystem::path& path, const BvhFile& bvh);
Result<std::string> SerializeBvh(const BvhFile& bvh);

// Reads BVH text (hierarchy and motion); errors name the source and the line.
Result<BvhFile> ReadBvh(const std::filesystem::path& path);
Result<BvhFile> ParseBvh(std::string_view text, const std::string& source = "bvh");

// Euler angles in degrees (z, x, y) with R = Rz(z) · Rx(x) · Ry(y), x in [-90, 90].
Eigen::Vector3d EulerZxyDegrees(const Eigen::Matrix3d& rotation);
Eigen::Matrix3d RotationFromEulerZxyDegrees(const Eigen::Vector3d& zxy_degrees);

// The change of axes from this system's Z-up world to the Y-up frame of animation tools:
// a rotation of −90° about X (x stays, y ← z, z ← −y). Rotations transform as C · R · Cᵀ.
Eigen::Matrix3d ZUpToYUp();

}  // namespace mocap::formats
