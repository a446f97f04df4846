// The client side of a service's control socket: send one mocap.v1.ControlRequest, wait for the
// mocap.v1.ControlReply.
//
// Every service answers requests on its control endpoint (a REP socket, see service.h): status,
// reload, reset, shutdown, start, stop. Tools and tests talk to it with SendControl; an absent
// service is reported as a time-out naming the endpoint rather than a hang, since a ZeroMQ
// connect never fails for a missing peer.
//
//   mocap::v1::ControlRequest request;
//   request.set_command(mocap::v1::ControlRequest::COMMAND_STATUS);
//   Result<mocap::v1::ControlReply> reply = SendControl("tcp://127.0.0.1:6250", request);
//   if (reply.ok()) std::cout << reply->status().state();
#pragma once

#include <chrono>
#include <string>
#include <string_view>

#include "mocap/v1/control.pb.h"
#include "services/base/status.h"

namespace mocap::runtime {

Result<mocap::v1::ControlReply> SendControl(
    const std::string& endpoint, const mocap::v1::ControlRequest& request,
    std::chrono::milliseconds timeout = std::chrono::milliseconds(2000));

// "status", "reload", "reset", "shutdown", "start", "stop" to the command; an error lists them.
Result<mocap::v1::ControlRequest::Command> ParseControlCommand(std::string_view word);

}  // namespace mocap::runtime
