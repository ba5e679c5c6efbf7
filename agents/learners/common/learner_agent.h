// What every replay-trained learner agent shares, said once for the families: the episode
// bookkeeping, the loss log behind TakeTrainingStats, and the checkpoint of its AgentState. A
// family adds how it acts, observes and learns, and says what its state is.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <utility>

#include "agents/agent.h"
#include "agents/common/loss_means.h"
#include "agents/learners/common/agent_state.h"
#include "common/status.h"

namespace eh::agents {

/// The shared half of a learner agent over `Learner` (a class with SaveState and LoadState).
template <class Learner>
class LearnerAgent : public Agent, public Checkpointing, public TrainingStats {
 public:
  /// A training episode's first transition begins a new episode in the replay; learning state
  /// spans episodes.
  Status BeginEpisode(uint64_t /*seed*/, Mode mode) override {
    if (mode == Mode::kExplore) episode_started_ = false;
    return {};
  }
  Status EndEpisode() override { return {}; }
  bool ResumableAtEpisodeBoundary() const override { return false; }
  nlohmann::json TakeTrainingStats() override { return loss_means_.Take(); }
  bool WantsCheckpoints() const override { return true; }

  Result<bool> Checkpoint(const std::string& path) override {
    return SaveAgentState(label_, path, identity_, State());
  }

  Status Restore(const std::string& path) override {
    return LoadAgentState(label_, path, identity_, State());
  }

 protected:
  /// `label` names the agent in failure messages; `flavour` is the checkpoint's identity.
  LearnerAgent(std::string label, std::string flavour, const AgentContext& ctx)
      : label_(std::move(label)), identity_{std::move(flavour), ctx.run_key}, rng_(ctx.seed) {}

  /// Everything the next episode depends on, as the checkpoint stores it.
  virtual AgentState<Learner> State() = 0;

  /// The counters every checkpoint begins with.
  AgentCounters Counters() { return {&steps_, &episode_started_, &rng_}; }

  /// Counts the stored transition `t` (its last step ends the replay episode) and, once `warmup`
  /// steps are stored, runs `update` `updates` times, stopping at the first failure.
  template <class Update>
  Status CountAndTrain(const Transition& t, int64_t warmup, int updates, Update&& update) {
    if (t.last) episode_started_ = false;
    ++steps_;
    if (steps_ < warmup) return {};
    for (int u = 0; u < updates; ++u) EH_TRY(update());
    return {};
  }

  std::string label_;
  CheckpointIdentity identity_;
  std::mt19937_64 rng_;  ///< the agent's own seeded stream (exploration, augmentation draws)
  int64_t steps_ = 0;    ///< agent steps of training
  bool episode_started_ = false;
  LossMeans loss_means_;  ///< the losses since the last TakeTrainingStats
};

}  // namespace eh::agents
