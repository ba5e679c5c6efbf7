// A learner agent's checkpoint file, said once for every family: its step counters and
// generator, its replay buffer, any sections of its own, then its learner's libtorch state, all
// under the agents' exception boundary.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "agents/common/replay.h"
#include "agents/common/state_file.h"
#include "agents/learners/common/torch_setup.h"
#include "common/status.h"

namespace eh::agents {

/// What a learner agent's checkpoint holds; the pointers stay the agent's.
template <class Learner>
struct AgentState {
  AgentCounters counters;
  ReplayBuffer* replay;
  Learner* learner;  ///< has SaveState() -> bytes and LoadState(bytes)
  std::function<void(StateWriter&)> put_own = nullptr;    ///< its own sections, after the replay
  std::function<Status(StateReader&)> get_own = nullptr;  ///< reads them back, in that order
};

/// Writes `state` as a checkpoint at `path` for `identity`: true (the agent saved), or the
/// failure, named for `agent`.
template <class Learner>
Result<bool> SaveAgentState(std::string_view agent, const std::string& path,
                            const CheckpointIdentity& identity, const AgentState<Learner>& state) {
  Status saved = GuardTorch(agent, "checkpoint", [&]() -> Status {
    EH_ASSIGN_OR_RETURN(StateWriter out, StateWriter::Create(path, identity));
    PutAgentCounters(out, state.counters);
    state.replay->Save(out);
    if (state.put_own) state.put_own(out);
    out.PutString("learner", state.learner->SaveState());
    EH_TRY(out.Finish());
    return {};
  });
  EH_TRY(saved);
  return true;
}

/// Reads what SaveAgentState wrote at `path` into `state` (refused for another identity).
template <class Learner>
Status LoadAgentState(std::string_view agent, const std::string& path,
                      const CheckpointIdentity& identity, const AgentState<Learner>& state) {
  return GuardTorch(agent, "restore", [&]() -> Status {
    EH_ASSIGN_OR_RETURN(StateReader in, StateReader::Open(path, identity));
    EH_TRY(GetAgentCounters(in, state.counters));
    EH_TRY(state.replay->Load(in));
    if (state.get_own) {
      EH_TRY(state.get_own(in));
    }
    EH_ASSIGN_OR_RETURN(const std::string_view learner, in.Get("learner"));
    state.learner->LoadState(std::string(learner));
    return in.Finish();
  });
}

}  // namespace eh::agents
