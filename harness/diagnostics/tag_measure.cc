#include "harness/diagnostics/tag_measure.h"

#include <fmt/format.h>

#include <random>

#include "harness/run/seeds.h"
#include "suites/arcade/arcade_env.h"
#include "suites/arcade/planner.h"
#include "suites/pixel_stats.h"
#include "suites/registry.h"

namespace eh::harness {

Result<std::vector<db::MeasuredTag>> MeasureRewardDensity(const suites::TaskCatalogue& tasks,
                                                          const std::string& task, int episodes,
                                                          uint64_t seed) {
  if (episodes < 1) return Fail(ErrorCode::kInvalidArgument, "--episodes must be at least 1");
  suites::EnvOptions options;
  options.pixels = false;
  options.state = true;
  options.action_repeat = 1;  // density is a per-control-step property
  auto env = tasks.MakeEnvironment(task, options);
  EH_TRY(env);
  const auto& spec = (*env)->spec();
  int64_t steps = 0, nonzero = 0, rewarded_episodes = 0;
  double total = 0.0;
  suites::TimeStep ts;
  suites::Action action;
  for (int e = 0; e < episodes; ++e) {
    const auto idx = static_cast<uint64_t>(e);
    EH_TRY((*env)->Reset(DeriveSeed(seed, SeedStream::kTrainEnv, idx), &ts));
    std::mt19937_64 rng(DeriveSeed(seed, SeedStream::kTrainAgent, idx));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    bool rewarded = false;
    while (!ts.last()) {
      action.continuous.resize(static_cast<size_t>(spec.action.dim));
      for (size_t i = 0; i < action.continuous.size(); ++i) {
        std::uniform_real_distribution<double> box(spec.action.low[i], spec.action.high[i]);
        action.continuous[i] = box(rng);
      }
      if (spec.action.num_actions > 0) {
        action.discrete = std::uniform_int_distribution<int>(0, spec.action.num_actions - 1)(rng);
      }
      EH_TRY((*env)->Step(action, &ts));
      ++steps;
      total += ts.reward;
      nonzero += ts.reward > kNonZeroReward;
      rewarded = rewarded || ts.reward > kNonZeroReward;
    }
    rewarded_episodes += rewarded;
  }
  const std::string settings = fmt::format(
      R"({{"policy":"uniform-random","action_repeat":1,"nonzero_threshold":{}}})", kNonZeroReward);
  const auto n = static_cast<double>(steps);
  std::vector<db::MeasuredTag> out = {
      {task, "nonzero_reward_fraction", static_cast<double>(nonzero) / n, episodes,
       static_cast<int64_t>(seed), settings},
      {task, "mean_step_reward", total / n, episodes, static_cast<int64_t>(seed), settings}};
  if (spec.action.type == categories::ActionType::kDiscrete) {
    // Games: the random score of the normalisation, and how often a random episode sees any
    // reward (the density that matters where rewards are rare per frame, frequent per episode).
    out.push_back(
        {task, "random_return", total / episodes, episodes, static_cast<int64_t>(seed), settings});
    out.push_back({task, "rewarded_episode_fraction",
                   static_cast<double>(rewarded_episodes) / episodes, episodes,
                   static_cast<int64_t>(seed), settings});
  }
  return out;
}

Result<std::vector<db::MeasuredTag>> MeasurePlannerReturn(
    const std::string& task, int episodes, uint64_t seed,
    const suites::arcade::PlannerConfig& config) {
  if (episodes < 1) return Fail(ErrorCode::kInvalidArgument, "--planner-episodes must be >= 1");
  if (task.rfind("arcade/", 0) != 0) {
    return Fail(ErrorCode::kInvalidArgument,
                task + ": the planner reference exists for arcade/ games only");
  }
  suites::EnvOptions options;  // the suite's defaults: sticky 0.1, ramping on, action repeat 1
  options.pixels = false;
  options.state = true;
  options.action_repeat = 1;
  auto made = suites::MakeEnvironment(task, options);
  EH_TRY(made);
  auto* env = dynamic_cast<suites::arcade::ArcadeEnv*>(made->get());
  if (env == nullptr) return Fail(ErrorCode::kInternal, task + " is not an arcade environment");
  if (config.rollouts < 1 || config.depth < 1) {
    return Fail(ErrorCode::kInvalidArgument, "planner rollouts and depth must be at least 1");
  }
  double total = 0.0;
  int64_t frames = 0;
  suites::TimeStep ts;
  suites::Action action;
  for (int e = 0; e < episodes; ++e) {
    const auto idx = static_cast<uint64_t>(e);
    // The same episode seeds as the random measurement; the planner's own stream is separate.
    EH_TRY(env->Reset(DeriveSeed(seed, SeedStream::kTrainEnv, idx), &ts));
    suites::arcade::RolloutPlanner planner(config, DeriveSeed(seed, SeedStream::kTrainAgent, idx));
    while (!ts.last()) {
      action.discrete = planner.Choose(env->game(), env->last_executed());
      EH_TRY(env->Step(action, &ts));
      total += ts.reward;
      ++frames;
    }
  }
  const std::string settings =
      fmt::format(R"({{"policy":"rollout-planner","rollouts":{},"depth":{},"planner_sticky":{},)"
                  R"("loss_penalty":{},"optimism":{},"mean_episode_frames":{:.1f}}})",
                  config.rollouts, config.depth, config.sticky_action_prob, config.loss_penalty,
                  config.optimism, static_cast<double>(frames) / episodes);
  return std::vector<db::MeasuredTag>{
      {task, "planner_return", total / episodes, episodes, static_cast<int64_t>(seed), settings}};
}

Result<std::vector<db::MeasuredTag>> MeasurePixelTags(const std::string& task, int episodes,
                                                      int max_agent_steps, uint64_t seed) {
  using categories::Centring;
  std::vector<db::MeasuredTag> out;
  const std::string settings =
      fmt::format(R"({{"policy":"uniform-random","max_agent_steps":{},"size":84,"render":"fast"}})",
                  max_agent_steps);
  auto add = [&](const std::string& key, double value) {
    out.push_back({task, key, value, episodes, static_cast<int64_t>(seed), settings});
  };
  suites::EnvOptions options;
  options.state = false;
  options.pipeline.distractor = categories::Distractor::kNaturalVideo;
  auto video = suites::MeasurePixelStats(task, options, seed, episodes, max_agent_steps);
  EH_TRY(video);
  add("distractor_pixel_fraction", video->background_fraction);
  options.pipeline.distractor = categories::Distractor::kNone;
  for (Centring c : {Centring::kCentred, Centring::kOffCentre, Centring::kZoomedOut}) {
    options.pipeline.centring = c;
    auto stats = suites::MeasurePixelStats(task, options, seed, episodes, max_agent_steps);
    EH_TRY(stats);
    add("robot_area/" + categories::ToString(c), stats->robot_area);
    add("robot_centroid_dx/" + categories::ToString(c), stats->centroid_dx);
  }
  return out;
}

std::string DensityDisagreement(const std::string& task, categories::RewardDensity declared,
                                double nonzero_fraction) {
  const bool sparse = declared == categories::RewardDensity::kSparse;
  const bool game = task.rfind("arcade/", 0) == 0;
  const double dense_at_least = game ? 0.002 : 0.1;
  const double sparse_at_most = game ? 0.002 : 0.5;
  if (!sparse && nonzero_fraction < dense_at_least) {
    return fmt::format(
        "{} is declared {} but a random policy is rewarded on only {:.{}f}% of steps", task,
        categories::ToString(declared), 100 * nonzero_fraction, game ? 3 : 1);
  }
  if (sparse && nonzero_fraction > sparse_at_most) {
    return fmt::format("{} is declared sparse but a random policy is rewarded on {:.{}f}% of steps",
                       task, 100 * nonzero_fraction, game ? 3 : 1);
  }
  return "";
}

}  // namespace eh::harness
