#include "services/runtime/context.h"

namespace mocap::runtime {

zmq::context_t& ProcessContext() {
  // Leaked on purpose (see the header): zmq_ctx_term at exit waits for every socket to close.
  static zmq::context_t* context = new zmq::context_t(1);
  return *context;
}

}  // namespace mocap::runtime
