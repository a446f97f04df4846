#include "skeleton_tracker/actor_model.h"

#include <algorithm>

namespace mocap::tracker {

Result<ActorModel> ActorModel::Build(model::Skeleton skeleton, const TrackerOptions& options) {
  const std::string where = "skeleton '" + skeleton.name() + "'";
  if (skeleton.bone_count() == 0) return InvalidArgument(where + ": no bones");
  if (skeleton.marker_count() == 0) return InvalidArgument(where + ": no markers to track");
  ActorModel m;
  model::MarkerDistanceTableOptions table_options = options.tables;
  table_options.sigma_m = options.sigma_m;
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
  m.skeleton = std::move(skeleton);
  return m;
}

}  // namespace mocap::tracker
