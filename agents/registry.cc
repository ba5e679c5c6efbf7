#include "agents/registry.h"

#include <algorithm>

#include "agents/random/random_agent.h"
#include "common/names.h"

namespace eh::agents {

bool AgentInfo::Supports(categories::ActionType t) const {
  return std::find(action_types.begin(), action_types.end(), t) != action_types.end();
}

const std::vector<AgentInfo>& AllAgents() {
  using categories::ActionType;
  static const std::vector<AgentInfo> kAgents = {
      {"random",
       "none",
       "1",
       "uniform-random actions; the normalisation floor",
       {ActionType::kContinuous, ActionType::kDiscrete},
       MakeRandomAgent},
  };
  return kAgents;
}

std::vector<std::string> AgentNames() {
  std::vector<std::string> names;
  for (const auto& a : AllAgents()) names.push_back(a.name);
  return names;
}

Result<const AgentInfo*> LookupAgent(const std::string& name) {
  for (const auto& a : AllAgents()) {
    if (a.name == name) return &a;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("agent", name, AgentNames()));
}

}  // namespace eh::agents
