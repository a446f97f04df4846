#include "calibrator/calibration_report.h"

#include <cmath>

namespace mocap::calibrator {
namespace {
double Mm(double m) { return std::round(m * 1e5) / 100; }  // metres -> mm, 0.01 mm
double Deg(double rad) { return std::round(rad * 180 / M_PI * 10) / 10; }
}  // namespace

namespace {

// The steps every sequence reaches before it can be refused: labelling and clustering.
void FirstSteps(const SkeletonCalibrationSummary& s, nlohmann::json* out) {
  nlohmann::json& j = *out;
  const MarkerLabellingSummary& l = s.labelling;
  j["labelling"] = {{"frames", l.frames},
                    {"points", l.points},
                    {"max_points_per_frame", l.max_points_per_frame},
                    {"fragments", l.fragments},
                    {"short_fragments", l.short_fragments},
                    {"rigidity_joins", l.rigidity_joins},
                    {"continuity_joins", l.continuity_joins},
                    {"markers", l.markers},
                    {"dropped_tracks", l.dropped_tracks},
                    {"labelled_point_fraction", l.labelled_point_fraction}};
  nlohmann::json rigidity = nlohmann::json::array(), merges = nlohmann::json::array();
  for (double r : s.clustering.rigidity_by_k) rigidity.push_back(Mm(r));
  for (double r : s.clustering.merge_fits_m) merges.push_back(Mm(r));
  j["clustering"] = {{"bones", s.clustering.bones},
                     {"max_intra_bone_std_mm", Mm(s.clustering.max_intra_std_m)},
                     {"min_inter_bone_std_mm", Mm(s.clustering.min_inter_std_m)},
                     {"rigidity_by_k_mm", rigidity},
                     {"noise_std_mm", Mm(s.clustering.noise_std_m)},
                     {"clusters_before_soft_tissue_merge", s.clustering.bones_before_merge},
                     {"one_bone_fit_mm", Mm(s.clustering.one_bone_fit_m)},
                     {"soft_tissue_merge_fits_mm", merges}};
}

}  // namespace

nlohmann::json SequenceReport(const SkeletonCalibration& c) {
  const SkeletonCalibrationSummary& s = c.summary;
  nlohmann::json j;
  j["source"] = s.source;
  j["seconds"] = s.seconds;
  j["score"] = s.score;
  FirstSteps(s, &j);
  j["merged_split_tracks"] = s.merged_split_tracks;
  j["merged_shape_pieces"] = s.merged_shape_pieces;
  j["samples_off_their_joint"] = s.samples_off_their_joint;
  j["joint_cost_mm"] = Mm(s.joint_cost_m);
  j["bone_length_inconsistency_mm"] = Mm(s.length_inconsistency_m);
  j["rest_frame"] = s.parameters.rest_frame;
  nlohmann::json local = nlohmann::json::array();
  for (size_t i = 0; i < s.local_frames.cost_before_m.size(); ++i)
    local.push_back({{"cost_before_mm", Mm(s.local_frames.cost_before_m[i])},
                     {"cost_after_mm", Mm(s.local_frames.cost_after_m[i])}});
  j["joints_in_local_frames"] = local;
  nlohmann::json one_axis = nlohmann::json::array();
  for (const OneAxisJoint& o : s.local_frames.one_axis.joints) {
    if (o.bone.empty() || o.parent.empty() || o.bone == o.parent) continue;
    one_axis.push_back({{"bone", o.bone},
                        {"parent", o.parent},
                        {"rotation_spread_deg", {Deg(o.spread_rad[0]), Deg(o.spread_rad[1]),
                                                 Deg(o.spread_rad[2])}},
                        {"freedom", o.freedom},
                        {"placed_on_axis", o.one_axis},
                        {"moved_mm", Mm(o.shift_m)}});
  }
  j["one_axis_joints"] = one_axis;
  nlohmann::json bones = nlohmann::json::array();
  const auto proto = c.skeleton.ToProto();
  for (size_t i = 0; i < s.parameters.bones.size(); ++i) {
    const BoneParameters& b = s.parameters.bones[i];
    nlohmann::json bone = {{"name", b.name},
                           {"parent", proto.bones(i).parent()},
                           {"markers", b.markers},
                           {"length_mm", Mm(b.length_m)},
                           {"joint", model::JointTypeName(b.joint)},
                           {"motion_deg", Deg(b.motion_rad)},
                           {"marker_rms_mm", Mm(b.marker_rms_m)},
                           {"outlier_fraction", b.outlier_fraction}};
    for (const auto& jt : c.joints)
      if (jt.bone == b.name) bone["joint_cost_mm"] = Mm(jt.cost_m);
    bones.push_back(bone);
  }
  j["bones"] = bones;
  j["template_matched"] = s.naming.matched;
  j["template_missing"] = s.naming.missing;
  j["naming_notes"] = s.naming.notes;
  nlohmann::json covers = nlohmann::json::object();
  for (size_t b = 0; b < s.naming.covers.size(); ++b)
    if (!s.naming.covers[b].empty()) covers[s.naming.names[b]] = s.naming.covers[b];
  j["template_covers"] = covers;
  j["unused_markers"] = s.unused_markers.size();
  j["rare_tracks"] = s.rare_tracks.size();
  j["warnings"] = s.warnings;
  return j;
}

nlohmann::json CalibrationReport(const MultiCalibration& multi,
                                 const std::vector<std::string>& sources) {
  nlohmann::json j;
  j["chosen"] = multi.chosen;
  j["chosen_source"] = multi.chosen >= 0 ? sources[multi.chosen] : "";
  nlohmann::json sequences = nlohmann::json::array();
  for (size_t i = 0; i < multi.results.size(); ++i) {
    const auto& r = multi.results[i];
    if (r.ok()) {
      sequences.push_back(SequenceReport(r.value()));
    } else {
      nlohmann::json refused = {{"source", sources[i]}, {"error", r.status().message()}};
      if (i < multi.refused.size()) {
        FirstSteps(multi.refused[i], &refused);
        refused["warnings"] = multi.refused[i].warnings;
      }
      sequences.push_back(std::move(refused));
    }
  }
  j["sequences"] = sequences;
  return j;
}

}  // namespace mocap::calibrator
