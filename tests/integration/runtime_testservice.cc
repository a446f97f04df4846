// mocap-runtime-testservice: the smallest real service, for the runtime's integration tests and
// for trying mocap-bus by hand. Publishes a MarkerFrame on --topic at --rate Hz with the capture
// time set to the moment of publication; answers every control command.
//
//   mocap-runtime-testservice --bus-pub tcp://127.0.0.1:* --rate 200
#include <CLI/CLI.hpp>
#include <string>

#include "mocap/v1/markers.pb.h"
#include "services/runtime/clock.h"
#include "services/runtime/log.h"
#include "services/runtime/service.h"

int main(int argc, char** argv) {
  using namespace mocap::runtime;
  Service service("testservice", "publishes synthetic marker frames");
  std::string topic = "markers";
  double rate_hz = 100;
  int markers = 3;
  int malformed_every = 0;
  service.cli().add_option("--topic", topic, "topic to publish on");
  service.cli().add_option("--rate", rate_hz, "frames per second");
  service.cli().add_option("--markers", markers, "markers per frame");
  service.cli().add_option("--malformed-every", malformed_every,
                           "send an unparsable payload instead of every Nth frame (0: never)");
  service.config().Bind("topic", &topic, "topic to publish on");
  service.config().Bind("rate_hz", &rate_hz, "frames per second");
  service.config().Bind("markers", &markers, "markers per frame");
  if (std::optional<int> exit = service.Init(argc, argv)) return *exit;
  if (!(rate_hz > 0)) {
    MOCAP_LOG(kError) << "--rate " << rate_hz << ": must be positive";
    return 2;
  }

  Publisher<mocap::v1::MarkerFrame> publisher = service.Advertise<mocap::v1::MarkerFrame>(topic);
  mocap::v1::MarkerFrame frame;
  for (int i = 0; i < markers; ++i) frame.add_markers();
  int64_t frame_number = 0;
  service.Every(std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate_hz)), [&] {
    if (!service.producing()) return;
    ++frame_number;
    if (malformed_every > 0 && frame_number % malformed_every == 0) {
      service.bus().SendRaw(topic, "\xff\xff not a protobuf payload");
      return;
    }
    frame.mutable_header()->set_frame_number(frame_number);
    frame.mutable_header()->set_capture_time_ns(WallTimeNs());
    for (int i = 0; i < markers; ++i) {
      auto* p = frame.mutable_markers(i)->mutable_position();
      p->set_x(0.001 * static_cast<double>(frame_number));
      p->set_y(i);
      p->set_z(1.0);
    }
    publisher.Publish(frame);
  });
  service.OnReset([&] {
    frame_number = 0;
    return mocap::Status::Ok();
  });
  service.OnReload([&](const std::string& argument) {
    if (argument == "fail") return mocap::InvalidArgument("reload of 'fail' refused on purpose");
    return mocap::Status::Ok();
  });
  service.OnStatus([&](mocap::v1::ServiceStatus* status) {
    status->set_message("frame " + std::to_string(frame_number));
  });
  return service.Run();
}
