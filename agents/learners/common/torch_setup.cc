#include "agents/learners/common/torch_setup.h"

namespace eh::agents {

Result<torch::Device> PrepareTorch(const std::string& agent, const AgentContext& context) {
  if (context.threads < 1) {
    return Fail(ErrorCode::kInvalidArgument, agent + ": threads must be >= 1");
  }
  torch::set_num_threads(context.threads);
  torch::Device device(context.device);
  if (device.is_cuda() && !torch::cuda::is_available()) {
    return Fail(ErrorCode::kUnavailable,
                agent + ": device '" + context.device +
                    "' asked for, but this libtorch has no CUDA (see docs/agents.md)");
  }
  return device;
}

tl::unexpected<Error> LearnsFromPixelsOnly(const std::string& agent, const std::string& why) {
  return Fail(ErrorCode::kInvalidArgument,
              agent + ": learns from pixels (" + why +
                  "); this task's observations are state vectors (plan with --observation "
                  "pixels)");
}

}  // namespace eh::agents
