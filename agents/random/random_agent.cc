#include "agents/random/random_agent.h"

#include <random>

namespace eh::agents {
namespace {

class RandomAgent final : public Agent {
 public:
  explicit RandomAgent(const suites::ActionSpec& spec) : spec_(spec) {}

  Status BeginEpisode(uint64_t episode_seed, Mode) override {
    // Reseeding per episode makes episode k's actions a function of (run seed, k) alone,
    // which is what lets an interrupted run continue exactly where it stopped.
    rng_.seed(episode_seed);
    return {};
  }

  Status Act(const suites::Observation&, Mode, suites::Action* action) override {
    if (spec_.type == categories::ActionType::kDiscrete) {
      std::uniform_int_distribution<int> pick(0, spec_.num_actions - 1);
      action->discrete = pick(rng_);
      return {};
    }
    action->continuous.resize(static_cast<size_t>(spec_.dim));
    for (int i = 0; i < spec_.dim; ++i) {
      std::uniform_real_distribution<double> u(spec_.low[static_cast<size_t>(i)],
                                               spec_.high[static_cast<size_t>(i)]);
      action->continuous[static_cast<size_t>(i)] = u(rng_);
    }
    return {};
  }

  Status Observe(const Transition&) override { return {}; }
  Status EndEpisode() override { return {}; }
  bool ResumableAtEpisodeBoundary() const override { return true; }

 private:
  suites::ActionSpec spec_;
  std::mt19937_64 rng_;
};

}  // namespace

Result<std::unique_ptr<Agent>> MakeRandomAgent(const AgentContext& context) {
  const auto& spec = context.env.action;
  if (spec.type == categories::ActionType::kDiscrete && spec.num_actions < 1) {
    return Fail(ErrorCode::kInvalidArgument, "random agent: discrete action spec with no actions");
  }
  if (spec.type == categories::ActionType::kContinuous &&
      (spec.dim < 1 || spec.low.size() != static_cast<size_t>(spec.dim) ||
       spec.high.size() != static_cast<size_t>(spec.dim))) {
    return Fail(ErrorCode::kInvalidArgument, "random agent: malformed continuous action spec");
  }
  if (!context.config.empty()) {
    return Fail(ErrorCode::kInvalidArgument,
                "random agent takes no settings, got " + context.config.dump());
  }
  return std::unique_ptr<Agent>(std::make_unique<RandomAgent>(spec));
}

}  // namespace eh::agents
