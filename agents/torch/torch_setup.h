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

/// The refusal of a pixel-only learner `agent` given state observations, `why` saying what needs
/// images ("its decoder reconstructs images"): kInvalidArgument, pointing at --observation.
tl::unexpected<Error> LearnsFromPixelsOnly(const std::string& agent, const std::string& why);

}  // namespace eh::agents
