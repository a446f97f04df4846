#include "skeleton_tracker/actor_model.h"

#include <algorithm>
#include <cmath>

namespace mocap::tracker {

void ActorModel::SetTolerances(const model::Skeleton& skeleton, const TrackerOptions& options) {
  const int nb = skeleton.bone_count(), nm = skeleton.marker_count();
  bone_sigma.resize(nb);
  bone_alignment_rms.resize(nb);
  joint_range_tolerance.resize(nb);
  for (int b = 0; b < nb; ++b) {
    const model::BoneDef& bone = skeleton.bone(b);
    bone_sigma[b] = tables.bone(b).sigma_m;
    bone_alignment_rms[b] =
        std::max(options.max_alignment_rms_m, options.spread_alignment * bone.fit_rms_m);
    const double across =
        bone.fit_rms_m + (bone.parent >= 0 ? skeleton.bone(bone.parent).fit_rms_m : 0.0);
    joint_range_tolerance[b] = std::max(options.range_tolerance_m, options.spread_range * across);
  }
  label_radius.resize(nm);
  reject_radius.resize(nm);
  unambiguous_radius.resize(nm);
  widest_label_radius = options.label_radius_m;
  double sum2 = 0;
  for (int k = 0; k < nm; ++k) {
    const double spread = skeleton.marker(k).spread_m;
    label_radius[k] = std::max(options.label_radius_m, options.spread_label * spread);
    unambiguous_radius[k] = options.spread_unambiguous * spread;
    reject_radius[k] = std::max(options.reject_radius_m, options.spread_reject * spread);
    widest_label_radius = std::max(widest_label_radius, label_radius[k]);
    sum2 += spread * spread;
  }
  max_tracking_rms =
      std::max(options.max_tracking_rms_m, options.spread_tracking * std::sqrt(sum2 / nm));
}

Result<ActorModel> ActorModel::Build(model::Skeleton skeleton, const TrackerOptions& options) {
  const std::string where = "skeleton '" + skeleton.name() + "'";
  if (skeleton.bone_count() == 0) return InvalidArgument(where + ": no bones");
  if (skeleton.marker_count() == 0) return InvalidArgument(where + ": no markers to track");
  ActorModel m;
  model::MarkerDistanceTableOptions table_options = options.tables;
  table_options.sigma_m = options.sigma_m;
  table_options.fit_rms_sigmas = options.spread_sigma;
  Result<model::MarkerDistanceTables> tables =
      model::MarkerDistanceTables::Build(skeleton, table_options);
  if (!tables.ok()) return tables.status().WithContext(where);
  m.tables = std::move(tables).value();
  m.chain.resize(skeleton.bone_count());
  for (int b = 0; b < skeleton.bone_count(); ++b) {
    for (int a = b; a >= 0; a = skeleton.bone(a).parent) m.chain[b].push_back(a);
    std::reverse(m.chain[b].begin(), m.chain[b].end());
    int count = 0;
    for (int a : m.chain[b]) count += model::JointParameterCount(skeleton.bone(a).joint);
    m.max_chain_parameters = std::max(m.max_chain_parameters, count);
  }
  int rigid = 0;
  for (const model::BoneDef& bone : skeleton.bones()) rigid += bone.markers.size() >= 3;
  m.initialising_clique_markers = rigid >= 2 ? 3 : 2;
  m.marker_local.assign(skeleton.marker_count(), -1);
  for (const model::BoneDef& bone : skeleton.bones())
    for (size_t k = 0; k < bone.markers.size(); ++k) m.marker_local[bone.markers[k]] = int(k);
  m.SetTolerances(skeleton, options);
  m.skeleton = std::move(skeleton);
  return m;
}

}  // namespace mocap::tracker
