// Bus endpoints: validation of endpoint strings and the default endpoint of every service.
//
// The data bus has no broker: each publishing service binds its own endpoint, and a subscriber
// connects to the list of endpoints it reads from. So that every tool agrees without a
// deployment file, each service has a default data endpoint on loopback, and its control socket
// listens on the data port + 50:
//
//   service          data endpoint              control endpoint
//   camera.<i>       tcp://127.0.0.1:6000+i     tcp://127.0.0.1:6050+i   (i in 0..49)
//   reconstructor    tcp://127.0.0.1:6100       tcp://127.0.0.1:6150
//   tracker          tcp://127.0.0.1:6200       tcp://127.0.0.1:6250
//   sim              tcp://127.0.0.1:6300       tcp://127.0.0.1:6350
//   gateway          tcp://127.0.0.1:6400       tcp://127.0.0.1:6450
//   player           tcp://127.0.0.1:6500       tcp://127.0.0.1:6550
//   recorder         tcp://127.0.0.1:6600       tcp://127.0.0.1:6650
//
// Every service takes `--bus-pub` / `--bus-sub` / `--control` flags to move off these defaults
// (another host, ipc:// sockets, an ephemeral port `tcp://127.0.0.1:*`).
//
//   Result<ServiceEndpoints> tracker = DefaultEndpoint("tracker");   // tracker->data, ->control
//   Status s = ValidateEndpoint("tcp://10.0.0.5:6100", EndpointUse::kConnect);
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "services/base/status.h"

namespace mocap::runtime {

enum class EndpointUse {
  kBind,     // a socket binds it: `tcp://*:6000`, `tcp://127.0.0.1:*` (ephemeral port) are allowed
  kConnect,  // a socket connects to it: host and port must be concrete
};

// Checks the shape of `tcp://HOST:PORT`, `ipc://PATH` or `inproc://NAME`; the error quotes the
// endpoint and says what is wrong with it. ZeroMQ would otherwise fail with a bare EINVAL.
Status ValidateEndpoint(std::string_view endpoint, EndpointUse use);

struct ServiceEndpoints {
  std::string service;   // "tracker", "camera.3"
  std::string data;      // where its publisher binds and subscribers connect
  std::string control;   // where its control socket binds
};

// The defaults of the table above; NotFound (listing the known names) for an unknown service.
Result<ServiceEndpoints> DefaultEndpoint(std::string_view service);

// The whole table, with `cameras` camera entries; what `mocap-bus list` listens to by default.
std::vector<ServiceEndpoints> DefaultEndpointTable(int cameras = 16);

// The control endpoint that goes with a data endpoint: tcp port + 50 (`*` stays `*`), ipc and
// inproc names with ".control" appended.
Result<std::string> ControlEndpointFor(std::string_view data_endpoint);

// A service name from the table or an endpoint string: `tracker` becomes its data endpoint,
// anything containing ':' or '/' is validated as an endpoint and returned as is.
Result<std::string> ResolveEndpoint(std::string_view service_or_endpoint, EndpointUse use);

}  // namespace mocap::runtime
