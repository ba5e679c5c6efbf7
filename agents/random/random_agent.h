// The uniform-random agent: the floor every method must beat, and a resumable reference.
#pragma once

#include <memory>

#include "agents/agent.h"

namespace eh::agents {

/// Builds a random agent: uniform in the action box (continuous) or over the n actions.
/// Eval mode acts the same way; there is nothing deterministic to act on.
Result<std::unique_ptr<Agent>> MakeRandomAgent(const AgentContext& context);

}  // namespace eh::agents
