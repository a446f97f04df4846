// The process-wide ZeroMQ context every socket of the runtime is made from.
//
// One context per process is what ZeroMQ expects, and `inproc://` endpoints only connect sockets
// of the same context, so publishers and subscribers in one process (tests, a service with
// several stages) must share it. The context is deliberately never terminated: terminating it at
// exit would block on any socket still open in a static or a leaked thread.
#pragma once

#include <zmq.hpp>

namespace mocap::runtime {

zmq::context_t& ProcessContext();

}  // namespace mocap::runtime
