#include "skeleton_tracker/tracker_batch.h"

#include <chrono>
#include <fstream>
#include <optional>

#include "services/formats/bvh.h"
#include "services/formats/c3d.h"
#include "services/model/skeleton_io.h"
#include "skeleton_tracker/skeleton_tracker.h"

namespace mocap::tracker {
namespace {

// One actor's motion as BVH, a frame per tracked frame. A BVH joint's rotation turns a frame
// parallel to the world at rest, while a bone frame of the model carries its rest rotation; with
// R_b the bone's rest rotation in the world (the product of rest_rotation down the chain) and
// W_b its world rotation in a frame, the BVH joint's world rotation is G_b = W_b R_b^T and its
// channel rotation G_parent^T G_b. Everything goes through the Z-up -> Y-up change C and into cm.
class BvhRecorder {
 public:
  BvhRecorder(const model::Skeleton& skeleton, double frame_time_s) : skeleton_(skeleton) {
    const int bones = skeleton.bone_count();
    rest_world_.resize(bones);
    global_.resize(bones);
    bvh_joint_.assign(bones, -1);
    bvh_.frame_time_s = frame_time_s;
    for (int b = 0; b < bones; ++b) {
      const model::BoneDef& bone = skeleton.bone(b);
      const Eigen::Matrix3d rest = bone.rest_rotation.normalized().toRotationMatrix();
      rest_world_[b] = bone.parent < 0 ? rest : Eigen::Matrix3d(rest_world_[bone.parent] * rest);
    }
    for (int b = 0; b < bones; ++b)
      if (skeleton.bone(b).parent < 0) AddJoint(b);
  }

  void Add(const ActorFrame& frame) {
    const Eigen::Matrix3d c = formats::ZUpToYUp();
    std::vector<double>& row = bvh_.frames.emplace_back();
    row.reserve(bvh_.ChannelCount());
    for (int b : order_) {
      const model::BoneDef& bone = skeleton_.bone(b);
      global_[b] = frame.world_from_bone[b].rotation() * rest_world_[b].transpose();
      const Eigen::Matrix3d local =
          bone.parent < 0 ? global_[b] : Eigen::Matrix3d(global_[bone.parent].transpose() * global_[b]);
      if (bone.parent < 0) {
        const Eigen::Vector3d x = 100.0 * c * frame.world_from_bone[b].translation();
        row.insert(row.end(), {x.x(), x.y(), x.z()});
      }
      const Eigen::Vector3d zxy = formats::EulerZxyDegrees(c * local * c.transpose());
      row.insert(row.end(), {zxy.x(), zxy.y(), zxy.z()});
    }
  }

  const formats::BvhFile& file() const { return bvh_; }

 private:
  // Appends bone `b` and, depth first, its children.
  void AddJoint(int b) {
    const model::BoneDef& bone = skeleton_.bone(b);
    const Eigen::Matrix3d c = formats::ZUpToYUp();
    const int parent = bone.parent < 0 ? -1 : bvh_joint_[bone.parent];
    const Eigen::Vector3d offset =
        bone.parent < 0 ? Eigen::Vector3d::Zero()
                        : Eigen::Vector3d(100.0 * c * rest_world_[bone.parent] * bone.rest_offset);
    bvh_joint_[b] = static_cast<int>(bvh_.joints.size());
    order_.push_back(b);
    bvh_.joints.push_back(formats::MakeBvhJoint(bone.name, parent, offset, bone.parent < 0));
    if (bone.children.empty()) bvh_.joints.back().end_site = 100.0 * c * EndDirection(b);
    for (int child : bone.children) AddJoint(child);
  }

  // A leaf's far end in world axes at rest: towards its markers' centroid, else on along the
  // parent-to-joint direction, at the bone's length (10 cm when it has none).
  Eigen::Vector3d EndDirection(int b) const {
    const model::BoneDef& bone = skeleton_.bone(b);
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
    for (int m : bone.markers) direction += skeleton_.marker(m).offset;
    direction = rest_world_[b] * direction;
    if (direction.norm() < 1e-6 && bone.parent >= 0)
      direction = rest_world_[bone.parent] * bone.rest_offset;
    if (direction.norm() < 1e-6) direction = Eigen::Vector3d::UnitZ();
    const double length = bone.length_m > 0 ? bone.length_m : 0.1;
    return direction.normalized() * length;
  }

  const model::Skeleton& skeleton_;
  std::vector<Eigen::Matrix3d> rest_world_, global_;
  std::vector<int> bvh_joint_;  // per bone: its BVH joint
  std::vector<int> order_;      // per BVH joint: its bone
  formats::BvhFile bvh_;
};

}  // namespace

std::filesystem::path BvhPathForActor(const std::filesystem::path& bvh, const std::string& actor,
                                      int actor_count) {
  if (actor_count <= 1) return bvh;
  std::filesystem::path out = bvh;
  out.replace_extension();
  out += "." + actor + ".bvh";
  return out;
}

Status RunBatch(const BatchOptions& options, BatchSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  *summary = {};
  if (options.skeletons.empty()) return InvalidArgument("mocap-tracker: no --skeleton given");
  std::vector<model::Skeleton> skeletons;
  for (const auto& path : options.skeletons) {
    Result<model::Skeleton> s = model::ReadSkeleton(path);
    if (!s.ok()) return s.status();
    skeletons.push_back(std::move(s).value());
    // DESIGN.md: the actor's name is the file's, whatever the file says inside.
    skeletons.back().set_name(model::SkeletonNameFromPath(path));
  }
  Result<formats::C3dFile> c3d = formats::ReadC3d(options.input);
  if (!c3d.ok()) return c3d.status();
  Result<std::unique_ptr<SkeletonTracker>> created = SkeletonTracker::Create(skeletons, options.tracker);
  if (!created.ok()) return created.status();
  SkeletonTracker& tracker = *created.value();

  std::ofstream labels, joints;
  if (!options.labels_csv.empty()) {
    labels.open(options.labels_csv, std::ios::trunc);
    if (!labels) return Unavailable(options.labels_csv.string() + ": cannot write");
    labels << "frame,point,marker\n";
  }
  if (!options.joints_csv.empty()) {
    joints.open(options.joints_csv, std::ios::trunc);
    if (!joints) return Unavailable(options.joints_csv.string() + ": cannot write");
    joints << "frame,joint,x,y,z,valid\n";
  }
  std::vector<std::string> out_labels;
  for (const auto& s : skeletons)
    for (const auto& m : s.markers()) out_labels.push_back(s.name() + ":" + m.name);
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> out_frames;
  std::vector<BvhRecorder> bvh;
  if (!options.output_bvh.empty()) {
    if (!(c3d->point_rate_hz > 0))
      return InvalidArgument(options.input.string() + ": POINT:RATE " +
                             std::to_string(c3d->point_rate_hz) + " gives no BVH frame time");
    for (const auto& s : skeletons) bvh.emplace_back(s, 1.0 / c3d->point_rate_hz);
  }

  const int actors = static_cast<int>(skeletons.size());
  summary->actors.resize(actors);
  summary->tracked_frames.assign(actors, 0);
  summary->labelled_markers.assign(actors, 0);
  for (int a = 0; a < actors; ++a) summary->actors[a] = skeletons[a].name();
  std::vector<Eigen::Vector3d> points;
  std::vector<int> slot;  // input index -> POINT index
  TrackedFrame frame;
  double total_us = 0;
  char buffer[160];
  for (int f = 0; f < c3d->frame_count; ++f) {
    points.clear();
    slot.clear();
    for (int i = 0; i < c3d->point_count; ++i)
      if (c3d->IsValid(f, i)) {
        points.push_back(c3d->PositionMetres(f, i));
        slot.push_back(i);
      }
    const Status s = tracker.Track(points, &frame);
    if (!s.ok()) {
      if (summary->frame_errors++ == 0) summary->first_error = "frame " + std::to_string(f) + ": " + s.message();
    }
    total_us += frame.summary.total_us;
    summary->worst_frame_us = std::max(summary->worst_frame_us, frame.summary.total_us);
    if (labels.is_open())
      for (size_t k = 0; k < points.size(); ++k) {
        labels << f << ',' << slot[k] << ',';
        if (frame.point_actor[k] >= 0) {
          const model::Skeleton& sk = skeletons[frame.point_actor[k]];
          labels << sk.name() << '/' << sk.marker(frame.point_marker[k]).name;
        }
        labels << '\n';
      }
    for (int a = 0; a < actors; ++a) {
      const ActorFrame& af = frame.actors[a];
      summary->tracked_frames[a] += af.tracking;
      summary->labelled_markers[a] += af.labelled;
      if (!bvh.empty()) bvh[a].Add(af);
      if (joints.is_open())
        for (int b = 0; b < skeletons[a].bone_count(); ++b) {
          const Eigen::Vector3d x = af.world_from_bone[b].translation();
          std::snprintf(buffer, sizeof buffer, ",%.6f,%.6f,%.6f,%d\n", x.x(), x.y(), x.z(),
                        af.tracking ? 1 : 0);
          joints << f << ',' << skeletons[a].name() << '/' << skeletons[a].bone(b).name << buffer;
        }
    }
    if (!options.output_c3d.empty()) {
      auto& row = out_frames.emplace_back();
      for (int a = 0; a < actors; ++a)
        for (size_t m = 0; m < frame.actors[a].marker_point.size(); ++m) {
          if (frame.actors[a].marker_point[m] >= 0)
            row.emplace_back(frame.actors[a].marker_position[m]);
          else
            row.emplace_back(std::nullopt);
        }
    }
  }
  summary->frames = c3d->frame_count;
  summary->mean_frame_us = c3d->frame_count ? total_us / c3d->frame_count : 0;
  if (labels.is_open() && !(labels.flush()))
    return Unavailable(options.labels_csv.string() + ": write failed");
  if (joints.is_open() && !(joints.flush()))
    return Unavailable(options.joints_csv.string() + ": write failed");
  if (!options.output_c3d.empty()) {
    formats::MarkerC3dOptions o;
    o.first_frame = c3d->first_frame;
    const formats::C3dFile out = formats::MakeMarkerC3d(out_labels, c3d->point_rate_hz, out_frames, o);
    if (Status s = formats::WriteC3d(options.output_c3d, out); !s.ok()) return s;
  }
  for (int a = 0; a < static_cast<int>(bvh.size()); ++a) {
    const std::filesystem::path path = BvhPathForActor(options.output_bvh, skeletons[a].name(), actors);
    if (Status s = formats::WriteBvh(path, bvh[a].file()); !s.ok()) return s;
  }
  summary->seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return Status::Ok();
}

}  // namespace mocap::tracker
