// What every libtorch learner checks and sets before it builds its networks (its thread count and
// its device) and its agent's one exception boundary, said once for every family.
#pragma once

#include <fmt/format.h>
#include <torch/torch.h>

#include <exception>
#include <memory>
#include <string>
#include <string_view>

#include "agents/agent.h"
#include "common/status.h"

namespace eh::agents {

/// Runs `f` (returning Status), turning libtorch's and the standard library's exceptions into
/// kAgent errors "<agent> <what>: ...", so none crosses the agent's interface.
template <class F>
Status GuardTorch(std::string_view agent, std::string_view what, F&& f) {
  try {
    return f();
  } catch (const c10::Error& e) {
    return Fail(ErrorCode::kAgent,
                fmt::format("{} {}: libtorch: {}", agent, what, e.what_without_backtrace()));
  } catch (const std::exception& e) {
    return Fail(ErrorCode::kAgent, fmt::format("{} {}: {}", agent, what, e.what()));
  }
}

/// Makes an agent with `make` (returning Result<std::unique_ptr<Agent>>) under the same boundary:
/// a libtorch or standard exception becomes a kAgent error named for `agent`, as the factories
/// return it.
template <class F>
Result<std::unique_ptr<Agent>> MakeGuarded(std::string_view agent, F&& make) {
  try {
    return make();
  } catch (const c10::Error& e) {
    return Fail(ErrorCode::kAgent,
                fmt::format("{}: libtorch: {}", agent, e.what_without_backtrace()));
  } catch (const std::exception& e) {
    return Fail(ErrorCode::kAgent, fmt::format("{}: {}", agent, e.what()));
  }
}

/// Checks the context's thread count (kInvalidArgument below 1) and device (kUnavailable for a
/// CUDA device on a libtorch without CUDA), sets libtorch's intra-op threads, and returns the
/// device; `agent` names the learner in the messages. A device string libtorch cannot parse
/// throws its c10::Error, which the factories turn into their error value.
Result<torch::Device> PrepareTorch(const std::string& agent, const AgentContext& context);

/// The refusal of a pixel-only learner `agent` given state observations, `why` saying what needs
/// images ("its decoder reconstructs images"): kInvalidArgument, pointing at --observation.
tl::unexpected<Error> LearnsFromPixelsOnly(const std::string& agent, const std::string& why);

}  // namespace eh::agents
