#include "skeleton_tracker/tracker_options.h"

namespace mocap::tracker {
namespace {
Status Range(const char* name, double v, double lo, double hi) {
  if (v >= lo && v <= hi) return Status::Ok();
  return InvalidArgument(std::string("tracker option ") + name + " = " + std::to_string(v) +
                         " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}
}  // namespace

Status TrackerOptions::Validate() const {
  for (const Status& s : {
           Range("sigma_m", sigma_m, 1e-5, 0.05),
           Range("epsilon_sigmas", epsilon_sigmas, 0.5, 10),
           Range("accumulated_score_t", accumulated_score_t, 0.5, 1),
           Range("threshold_markers", threshold_markers, 2, kMaxBoneMarkers),
           Range("max_alignment_rms_m", max_alignment_rms_m, 1e-5, 0.2),
           Range("gate_m", gate_m, 1e-3, 2),
           Range("gate_growth_m", gate_growth_m, 0, 1),
           Range("max_gate_m", max_gate_m, gate_m, 5),
           Range("max_hypotheses", max_hypotheses, 1, 64),
           Range("max_hypotheses_initialising", max_hypotheses_initialising, 1, 64),
           Range("prune_rotation_rad", prune_rotation_rad, 0.01, 3.2),
           Range("range_tolerance_m", range_tolerance_m, 0, 0.5),
           Range("joint_tolerance_m", joint_tolerance_m, 1e-4, 0.5),
           Range("stale_prediction_m", stale_prediction_m, 1e-4, 1),
           Range("label_radius_m", label_radius_m, 1e-4, 0.5),
           Range("reject_radius_m", reject_radius_m, label_radius_m, 1),
           Range("reach_shell_m", reach_shell_m, 1e-4, 0.5),
           Range("reach_single_marker_m", reach_single_marker_m, 1e-4, 1),
           Range("smoothing_alpha", smoothing_alpha, 0.01, 0.99),
           Range("fit_iterations", fit_iterations, 1, 100),
           Range("prior_m_per_rad", prior_m_per_rad, 0, 1),
           Range("prior_translation", prior_translation, 0, 1),
           Range("ik_iterations", ik_iterations, 0, 1000),
           Range("min_labelled_markers", min_labelled_markers, 1, 1000),
           Range("max_tracking_rms_m", max_tracking_rms_m, 1e-4, 1),
           Range("max_points", max_points, 1, 1 << 16),
           Range("max_coordinate_m", max_coordinate_m, 1, 1e9),
           Range("spread_sigma", spread_sigma, 0, 100),
           Range("spread_alignment", spread_alignment, 0, 100),
           Range("spread_range", spread_range, 0, 100),
           Range("spread_label", spread_label, 0, 100),
           Range("spread_reject", spread_reject, spread_label, 100),
           Range("spread_tracking", spread_tracking, 0, 100),
           Range("spread_unambiguous", spread_unambiguous, 0, 100),
           Range("offset_adaptation_rate", offset_adaptation_rate, 0, 1),
           Range("max_offset_drift_m", max_offset_drift_m, 0, 0.5),
           Range("hidden_chain_confirm_frames", hidden_chain_confirm_frames, 1, 1000),
       })
    if (!s.ok()) return s;
  return Status::Ok();
}

}  // namespace mocap::tracker
