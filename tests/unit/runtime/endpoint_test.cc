#include "services/runtime/endpoint.h"

#include <gtest/gtest.h>

#include <set>

namespace mocap::runtime {
namespace {

TEST(RuntimeEndpoint, AcceptsWellFormedEndpoints) {
  for (const char* e : {"tcp://127.0.0.1:6000", "tcp://host.local:1", "ipc:///tmp/x.sock",
                        "inproc://a", "tcp://[::1]:6000"})
    EXPECT_TRUE(ValidateEndpoint(e, EndpointUse::kConnect).ok()) << e;
  EXPECT_TRUE(ValidateEndpoint("tcp://*:6000", EndpointUse::kBind).ok());
  EXPECT_TRUE(ValidateEndpoint("tcp://127.0.0.1:*", EndpointUse::kBind).ok());
}

TEST(RuntimeEndpoint, RejectsMalformedEndpointsNamingThem) {
  for (const char* e : {"127.0.0.1:6000", "tcp:/127.0.0.1:6000", "udp://127.0.0.1:6000",
                        "tcp://127.0.0.1", "tcp://127.0.0.1:0", "tcp://127.0.0.1:70000",
                        "tcp://127.0.0.1:6x", "inproc://", ""}) {
    const Status s = ValidateEndpoint(e, EndpointUse::kBind);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << e;
    EXPECT_NE(s.message().find(std::string("'") + e + "'"), std::string::npos) << s.message();
  }
  EXPECT_FALSE(ValidateEndpoint("tcp://127.0.0.1:*", EndpointUse::kConnect).ok());
}

TEST(RuntimeEndpoint, DefaultTableIsConsistent) {
  EXPECT_EQ(DefaultEndpoint("tracker")->data, "tcp://127.0.0.1:6200");
  EXPECT_EQ(DefaultEndpoint("tracker")->control, "tcp://127.0.0.1:6250");
  EXPECT_EQ(DefaultEndpoint("camera.7")->data, "tcp://127.0.0.1:6007");
  EXPECT_EQ(DefaultEndpoint("camera.7")->control, "tcp://127.0.0.1:6057");
  EXPECT_EQ(DefaultEndpoint("reconstructor")->data, "tcp://127.0.0.1:6100");
  EXPECT_EQ(DefaultEndpoint("sim")->data, "tcp://127.0.0.1:6300");
  EXPECT_EQ(DefaultEndpoint("gateway")->data, "tcp://127.0.0.1:6400");
  EXPECT_FALSE(DefaultEndpoint("camera.50").ok());
  EXPECT_FALSE(DefaultEndpoint("camera.x").ok());
  const auto unknown = DefaultEndpoint("trakcer");
  EXPECT_EQ(unknown.status().code(), StatusCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("tracker"), std::string::npos);
  // No two services share a port, data or control.
  std::set<std::string> seen;
  for (const ServiceEndpoints& e : DefaultEndpointTable(50)) {
    EXPECT_TRUE(seen.insert(e.data).second) << e.data;
    EXPECT_TRUE(seen.insert(e.control).second) << e.control;
    EXPECT_EQ(ControlEndpointFor(e.data).value(), e.control);
  }
}

TEST(RuntimeEndpoint, ControlEndpointDerivation) {
  EXPECT_EQ(ControlEndpointFor("tcp://10.0.0.2:7000").value(), "tcp://10.0.0.2:7050");
  EXPECT_EQ(ControlEndpointFor("tcp://127.0.0.1:*").value(), "tcp://127.0.0.1:*");
  EXPECT_EQ(ControlEndpointFor("ipc:///run/x").value(), "ipc:///run/x.control");
  EXPECT_EQ(ControlEndpointFor("inproc://bus").value(), "inproc://bus.control");
  EXPECT_FALSE(ControlEndpointFor("tcp://127.0.0.1:65500").ok());
}

TEST(RuntimeEndpoint, ResolveServiceNamesAndEndpoints) {
  EXPECT_EQ(ResolveEndpoint("tracker", EndpointUse::kConnect).value(), "tcp://127.0.0.1:6200");
  EXPECT_EQ(ResolveEndpoint("tcp://h:1", EndpointUse::kConnect).value(), "tcp://h:1");
  EXPECT_FALSE(ResolveEndpoint("nosuch", EndpointUse::kConnect).ok());
  EXPECT_FALSE(ResolveEndpoint("tcp://h:", EndpointUse::kConnect).ok());
}

}  // namespace
}  // namespace mocap::runtime
