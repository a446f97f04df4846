#include "services/runtime/control.h"

#include <zmq.h>

#include "services/runtime/context.h"
#include "services/runtime/endpoint.h"

namespace mocap::runtime {

Result<mocap::v1::ControlReply> SendControl(const std::string& endpoint,
                                            const mocap::v1::ControlRequest& request,
                                            std::chrono::milliseconds timeout) {
  if (Status s = ValidateEndpoint(endpoint, EndpointUse::kConnect); !s.ok()) return s;
  // A fresh REQ socket per request: a REQ that timed out waiting is stuck in its state machine.
  zmq::socket_t socket(ProcessContext(), zmq::socket_type::req);
  const int linger = 0;
  zmq_setsockopt(socket.handle(), ZMQ_LINGER, &linger, sizeof linger);
  if (zmq_connect(socket.handle(), endpoint.c_str()) != 0)
    return Unavailable("control endpoint " + endpoint + ": " + zmq_strerror(zmq_errno()));
  const std::string bytes = request.SerializeAsString();
  if (zmq_send(socket.handle(), bytes.data(), bytes.size(), 0) < 0)
    return Unavailable("control endpoint " + endpoint + ": " + zmq_strerror(zmq_errno()));
  zmq_pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq_poll(&item, 1, static_cast<long>(timeout.count())) <= 0)
    return Unavailable("no reply from control endpoint " + endpoint + " within " +
                       std::to_string(timeout.count()) + " ms (is the service running?)");
  zmq::message_t reply_frame;
  if (!socket.recv(reply_frame, zmq::recv_flags::dontwait))
    return Unavailable("control endpoint " + endpoint + ": reply vanished");
  mocap::v1::ControlReply reply;
  if (!reply.ParseFromArray(reply_frame.data(), static_cast<int>(reply_frame.size())))
    return DataLoss("control endpoint " + endpoint + ": reply of " +
                    std::to_string(reply_frame.size()) +
                    " bytes does not parse as mocap.v1.ControlReply");
  return reply;
}

Result<mocap::v1::ControlRequest::Command> ParseControlCommand(std::string_view word) {
  using R = mocap::v1::ControlRequest;
  if (word == "status") return R::COMMAND_STATUS;
  if (word == "reload") return R::COMMAND_RELOAD;
  if (word == "reset") return R::COMMAND_RESET;
  if (word == "shutdown") return R::COMMAND_SHUTDOWN;
  if (word == "start") return R::COMMAND_START;
  if (word == "stop") return R::COMMAND_STOP;
  return InvalidArgument("control command '" + std::string(word) +
                         "' is not one of status, reload, reset, shutdown, start, stop");
}

}  // namespace mocap::runtime
