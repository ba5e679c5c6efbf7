// What every libtorch learner checks and sets before it builds its networks: its thread count
// and its device, said once for the sac and der families.
#pragma once

#include <torch/torch.h>

#include <string>

#include "agents/agent.h"
#include "common/status.h"

namespace eh::agents {

/// Checks the context's thread count (kInvalidArgument below 1) and device (kUnavailable for a
/// CUDA device on a libtorch without CUDA), sets libtorch's intra-op threads, and returns the
/// device; `agent` names the learner in the messages. A device string libtorch cannot parse
/// throws its c10::Error, which the factories turn into their error value.
Result<torch::Device> PrepareTorch(const std::string& agent, const AgentContext& context);

}  // namespace eh::agents
