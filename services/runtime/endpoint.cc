#include "services/runtime/endpoint.h"

#include <charconv>

namespace mocap::runtime {

namespace {

constexpr int kControlOffset = 50;
constexpr int kMaxCameras = 50;

struct FixedService {
  const char* name;
  int port;
};
constexpr FixedService kServices[] = {
    {"reconstructor", 6100}, {"tracker", 6200}, {"sim", 6300},
    {"gateway", 6400},       {"player", 6500},  {"recorder", 6600},
};

std::string Tcp(int port) { return "tcp://127.0.0.1:" + std::to_string(port); }

ServiceEndpoints Entry(std::string name, int port) {
  return {std::move(name), Tcp(port), Tcp(port + kControlOffset)};
}

Status Bad(std::string_view endpoint, const std::string& why) {
  return InvalidArgument("bus endpoint '" + std::string(endpoint) + "': " + why);
}

bool ParsePort(std::string_view text, int* port) {
  int value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) return false;
  *port = value;
  return value >= 1 && value <= 65535;
}

}  // namespace

Status ValidateEndpoint(std::string_view endpoint, EndpointUse use) {
  const size_t scheme_end = endpoint.find("://");
  if (scheme_end == std::string_view::npos)
    return Bad(endpoint, "expected tcp://HOST:PORT, ipc://PATH or inproc://NAME");
  const std::string_view scheme = endpoint.substr(0, scheme_end);
  const std::string_view rest = endpoint.substr(scheme_end + 3);
  if (scheme == "ipc" || scheme == "inproc") {
    if (rest.empty()) return Bad(endpoint, "empty " + std::string(scheme) + " name");
    return Status::Ok();
  }
  if (scheme != "tcp")
    return Bad(endpoint, "unknown transport '" + std::string(scheme) +
                             "' (expected tcp, ipc or inproc)");
  const size_t colon = rest.rfind(':');
  if (colon == std::string_view::npos || colon == 0)
    return Bad(endpoint, "expected tcp://HOST:PORT");
  const std::string_view host = rest.substr(0, colon);
  const std::string_view port = rest.substr(colon + 1);
  if (use == EndpointUse::kConnect && (host == "*" || port == "*"))
    return Bad(endpoint, "a subscriber cannot connect to a wildcard host or port");
  if (port == "*") return Status::Ok();
  int value = 0;
  if (!ParsePort(port, &value))
    return Bad(endpoint, "port '" + std::string(port) + "' is not a number in 1..65535");
  return Status::Ok();
}

Result<ServiceEndpoints> DefaultEndpoint(std::string_view service) {
  for (const FixedService& s : kServices)
    if (service == s.name) return Entry(s.name, s.port);
  if (service.starts_with("camera.")) {
    int index = -1;
    const std::string_view digits = service.substr(7);
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
    if (ec == std::errc() && end == digits.data() + digits.size() && index >= 0 &&
        index < kMaxCameras)
      return Entry(std::string(service), 6000 + index);
    return NotFound("service '" + std::string(service) +
                    "': camera index must be 0..49 for a default endpoint");
  }
  std::string known = "camera.<0..49>";
  for (const FixedService& s : kServices) known += std::string(", ") + s.name;
  return NotFound("no default endpoint for service '" + std::string(service) + "' (known: " +
                  known + ")");
}

std::vector<ServiceEndpoints> DefaultEndpointTable(int cameras) {
  std::vector<ServiceEndpoints> table;
  for (int i = 0; i < cameras && i < kMaxCameras; ++i)
    table.push_back(Entry("camera." + std::to_string(i), 6000 + i));
  for (const FixedService& s : kServices) table.push_back(Entry(s.name, s.port));
  return table;
}

Result<std::string> ControlEndpointFor(std::string_view data_endpoint) {
  if (Status s = ValidateEndpoint(data_endpoint, EndpointUse::kBind); !s.ok()) return s;
  if (!data_endpoint.starts_with("tcp://")) return std::string(data_endpoint) + ".control";
  const size_t colon = data_endpoint.rfind(':');
  const std::string_view port = data_endpoint.substr(colon + 1);
  if (port == "*") return std::string(data_endpoint);
  int value = 0;
  (void)ParsePort(port, &value);
  if (value + kControlOffset > 65535)
    return InvalidArgument("bus endpoint '" + std::string(data_endpoint) +
                           "': port too high to derive a control port (+50); pass --control");
  return std::string(data_endpoint.substr(0, colon + 1)) + std::to_string(value + kControlOffset);
}

Result<std::string> ResolveEndpoint(std::string_view service_or_endpoint, EndpointUse use) {
  // Service names are words and dots; anything with ':' or '/' is meant as an endpoint.
  if (service_or_endpoint.find_first_of(":/") != std::string_view::npos) {
    if (Status s = ValidateEndpoint(service_or_endpoint, use); !s.ok()) return s;
    return std::string(service_or_endpoint);
  }
  Result<ServiceEndpoints> entry = DefaultEndpoint(service_or_endpoint);
  if (!entry.ok()) return entry.status();
  return entry->data;
}

}  // namespace mocap::runtime
