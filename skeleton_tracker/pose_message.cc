#include "skeleton_tracker/pose_message.h"

#include "services/model/kinematics.h"

namespace mocap::tracker {
namespace {
template <typename Repeated>
auto* Slot(Repeated* field, int i) {
  return i < field->size() ? field->Mutable(i) : field->Add();
}
void ToPose(const Eigen::Isometry3d& t, v1::Pose* out) {
  model::ToProto(Eigen::Vector3d(t.translation()), out->mutable_position());
  model::ToProto(Eigen::Quaterniond(t.linear()).normalized(), out->mutable_orientation());
}
}  // namespace

void ToSkeletonPose(const model::Skeleton& skeleton, const ActorFrame& frame,
                    const v1::Header& input, v1::SkeletonPose* out) {
  *out->mutable_header() = input;
  out->set_skeleton(skeleton.name());
  out->set_tracking(frame.tracking);
  ToPose(frame.world_from_bone[0], out->mutable_root());
  for (int b = 0; b < skeleton.bone_count(); ++b) {
    const model::BoneDef& bone = skeleton.bone(b);
    v1::JointRotation* j = Slot(out->mutable_joints(), b);
    j->set_bone(bone.name);
    model::ToProto(model::JointRotation(bone, frame.parameters.data() + bone.first_parameter),
                   j->mutable_rotation());
    v1::BonePose* p = Slot(out->mutable_bones(), b);
    p->set_bone(bone.name);
    ToPose(frame.world_from_bone[b], p->mutable_world());
  }
  while (out->joints_size() > skeleton.bone_count()) out->mutable_joints()->RemoveLast();
  while (out->bones_size() > skeleton.bone_count()) out->mutable_bones()->RemoveLast();
  for (int m = 0; m < skeleton.marker_count(); ++m) {
    v1::MarkerLabel* l = Slot(out->mutable_labels(), m);
    l->set_marker(skeleton.marker(m).name);
    l->set_point(frame.marker_point[m]);
    model::ToProto(frame.marker_position[m], l->mutable_position());
    l->set_confidence(frame.confidence[m]);
  }
  while (out->labels_size() > skeleton.marker_count()) out->mutable_labels()->RemoveLast();
  out->set_alignment_error_m(frame.alignment_rms_m);
}

}  // namespace mocap::tracker
