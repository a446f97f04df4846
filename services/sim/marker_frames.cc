#include "services/sim/marker_frames.h"

#include "services/model/skeleton.h"

namespace mocap::sim {
namespace {

// Resizes a repeated field without freeing the messages it keeps (no allocation once warm).
void ResizeMarkers(v1::MarkerFrame* out, int n) {
  auto* markers = out->mutable_markers();
  while (markers->size() > n) markers->RemoveLast();
  while (markers->size() < n) markers->Add();
}

void SetHeader(const std::string& source, int64_t frame_number, int64_t capture_time_ns,
               v1::MarkerFrame* out) {
  v1::Header* h = out->mutable_header();
  h->set_frame_number(frame_number);
  h->set_capture_time_ns(capture_time_ns);
  if (h->source_id().empty()) h->set_source_id(source);
}

}  // namespace

void ObservedMarkerFrame(const Scenario& scenario, int frame, int64_t frame_number,
                         int64_t capture_time_ns, v1::MarkerFrame* out) {
  SetHeader("mocap-sim/" + scenario.name, frame_number, capture_time_ns, out);
  const std::vector<ObservedPoint>& cloud = scenario.observed[frame];
  ResizeMarkers(out, static_cast<int>(cloud.size()));
  for (size_t i = 0; i < cloud.size(); ++i) {
    v1::Marker* m = out->mutable_markers(static_cast<int>(i));
    model::ToProto(cloud[i].position, m->mutable_position());
    m->set_residual_m(scenario.options.marker_noise_m);
    m->clear_label();
    m->clear_cameras();
  }
}

void TruthMarkerFrame(const Scenario& scenario, int frame, int64_t frame_number,
                      int64_t capture_time_ns, v1::MarkerFrame* out) {
  SetHeader("mocap-sim/" + scenario.name, frame_number, capture_time_ns, out);
  int n = 0;
  for (const ActorTruth& a : scenario.actors) n += a.marker_count();
  ResizeMarkers(out, n);
  int i = 0;
  for (const ActorTruth& a : scenario.actors)
    for (int k = 0; k < a.marker_count(); ++k, ++i) {
      v1::Marker* m = out->mutable_markers(i);
      model::ToProto(a.Marker(frame, k), m->mutable_position());
      m->set_residual_m(0);
      m->set_label(a.name() + "/" + a.skeleton().marker(k).name);
    }
}

}  // namespace mocap::sim
