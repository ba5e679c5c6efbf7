// The explicit table of built-in agents and their metadata.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "agents/agent.h"

namespace eh::agents {

/// Registry entry: metadata shown by `list agents` and stored with every run, plus a factory.
struct AgentInfo {
  std::string name;
  std::string family;   ///< the paper's method family ("Baseline-v0", "Baseline", "none", ...)
  std::string version;  ///< bumped whenever behaviour changes, so old results stay separable
  std::string description;
  std::vector<categories::ActionType> action_types;  ///< action types it can act in
  std::function<Result<std::unique_ptr<Agent>>(const AgentContext&)> make;
  /// Agent settings a budget preset asks for (e.g. a smaller batch for "quick"); empty = none.
  std::function<nlohmann::json(const std::string& preset)> preset_config = nullptr;
  /// Whether `run` plans it by default in a cell without its own agent table (a user cell):
  /// the plain agents and the Baseline; the others run when named or with `--agents all`.
  bool in_default_set = true;
  /// Why it learns from pixels only ("" when state vectors work too): under
  /// `--observation state` it is refused when named and left out of the sets.
  std::string pixels_only_because;
  /// Whether it has settings: `--agent-config` reaches only the agents that do (random has none,
  /// so `--agents dreamer,random --agent-config ...` sets dreamer's and leaves random as it is).
  bool takes_settings = true;
  /// Checks agent settings (the preset's merged with --agent-config) without making the agent,
  /// so a typo fails at planning, not in a worker; empty = any settings are accepted.
  std::function<Status(const nlohmann::json& config)> check_config = nullptr;
  /// Made by the libtorch module (libeh_torch_agents.so), loaded the first time one is made.
  bool in_torch_module = false;
  /// Its pixel runs render the relevance mask beside the frames (suites::EnvOptions::mask);
  /// other agents' runs do not pay for it.
  bool wants_mask = false;

  /// The side of the square frames its pixel runs render and the frames per observation it
  /// reads (0: the cell's, 84 (100 under crop) and 3): a world model built for 64×64 single
  /// frames asks for those. The cell's pipeline still applies; --size overrides the side.
  int frame_size = 0;
  int frame_stack = 0;  ///< see frame_size

  /// Whether the agent can act in a task with this action type.
  bool Supports(categories::ActionType t) const;
};

/// Every built-in agent, in a fixed order.
const std::vector<AgentInfo>& AllAgents();

/// Whether this build has the libtorch agents (sac, baseline, ...): EVALHARNESS_WITH_TORCH.
bool HasTorchAgents();

/// "yes", or "no: <why>" for a learner whose module cannot be found (does not load it).
std::string Availability(const AgentInfo& agent);

/// Agent names, for suggestions.
std::vector<std::string> AgentNames();

/// The agent called `name`, or kInvalidArgument with a "did you mean" suggestion.
Result<const AgentInfo*> LookupAgent(const std::string& name);

}  // namespace eh::agents
