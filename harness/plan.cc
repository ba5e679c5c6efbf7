#include "harness/plan.h"

#include <fmt/format.h>

#include <algorithm>

#include "agents/registry.h"
#include "categories/tasks.h"
#include "common/names.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

const std::vector<Preset>& Presets() {
  static const std::vector<Preset> kPresets = {
      // A few minutes on two cores: enough to see the whole pipeline and a real table.
      // Learners get 1 seed of 1 000 steps with 3 eval episodes, so C4 with random, sac and
      // baseline stays a quick check (time estimate in docs/agents.md).
      {"quick", 3, 10000, 5000, 5, "fast", 1, 1000, 3},
      // The paper's protocol: 5 seeds, 500k env steps, 10 eval episodes, the suite's look.
      {"paper", 5, 500000, 10000, 10, "dmc"},
  };
  return kPresets;
}

}  // namespace

Result<Preset> LookupPreset(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& p : Presets()) {
    if (p.name == name) return p;
    names.push_back(p.name);
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("preset", name, names));
}

UnrunnableReason SplitUnrunnableReason(const std::string& task, const std::string& message) {
  // The reasons come from several producers (suites/registry, suites/arcade, the task
  // registrations), each naming the task its own way; only the name is taken out, so the
  // general text stays theirs.
  std::string general = message;
  for (const std::string& prefix :
       {"task '" + task + "' cannot run here: ", "task '" + task + "' ", task + ": "}) {
    if (general.compare(0, prefix.size(), prefix) == 0) {
      general.erase(0, prefix.size());
      break;
    }
  }
  std::string specific = general;
  const auto slash = task.find('/');
  const std::string placeholder =
      slash == std::string::npos ? "NAME" : task.substr(0, slash + 1) + "NAME";
  for (size_t at = task.empty() ? std::string::npos : general.find(task); at != std::string::npos;
       at = general.find(task, at + placeholder.size())) {
    general.replace(at, task.size(), placeholder);
  }
  const size_t end = std::min(general.find("; "), general.find(" ("));
  return {std::move(specific), general, general.substr(0, end)};
}

std::vector<UnrunnableGroup> GroupByReason(const std::vector<SkippedTask>& skipped) {
  std::vector<UnrunnableGroup> groups;
  for (const auto& s : skipped) {
    std::string reason = SplitUnrunnableReason(s.task, s.reason).general;
    auto g = std::find_if(groups.begin(), groups.end(),
                          [&](const UnrunnableGroup& x) { return x.reason == reason; });
    if (g == groups.end()) g = groups.insert(groups.end(), {std::move(reason), {}, {}});
    g->tasks.push_back(s.task);
    g->full.push_back(s.reason);
  }
  return groups;
}

Result<Plan> MakePlan(const categories::CategorySet& cells, const PlanRequest& req,
                      const suites::TaskCatalogue& catalogue) {
  const categories::TaskTable& table = catalogue.table();
  auto cell = cells.Find(req.category);
  EH_TRY(cell);
  auto pipeline = (*cell)->RunPipeline();
  EH_TRY(pipeline);
  auto preset = LookupPreset(req.preset);
  EH_TRY(preset);

  Plan plan;
  plan.category = req.category;
  plan.preset = *preset;
  const int seeds = req.seeds.value_or(preset->seeds);
  const int64_t steps = req.steps.value_or(preset->steps);
  const int64_t eval_every = req.eval_every.value_or(preset->eval_every);
  const int64_t eval_episodes = req.eval_episodes.value_or(preset->eval_episodes);
  if (seeds < 1) return Fail(ErrorCode::kInvalidArgument, "--seeds must be at least 1");
  if (steps < 1) return Fail(ErrorCode::kInvalidArgument, "--steps must be at least 1");
  if (eval_every < 0) return Fail(ErrorCode::kInvalidArgument, "--eval-every must be >= 0");
  if (eval_episodes < 1) {
    return Fail(ErrorCode::kInvalidArgument,
                "--eval-episodes must be at least 1 (the final evaluation is the run's score)");
  }
  if (req.threads < 1) return Fail(ErrorCode::kInvalidArgument, "--threads must be at least 1");
  // Upper bounds catch typos and saturated parses (CLI11 turns --steps 1e20 into INT64_MAX):
  // a billion env steps is 2000x the paper's budget, more than any one run is given.
  constexpr int64_t kMaxSteps = 1'000'000'000;
  constexpr int kMaxSeeds = 1000;
  constexpr int64_t kMaxEvalEpisodes = 10000;
  if (steps > kMaxSteps) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("--steps {} is beyond the limit of {} env steps per run", steps, kMaxSteps));
  }
  if (seeds > kMaxSeeds) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--seeds {} is beyond the limit of {} seeds", seeds, kMaxSeeds));
  }
  if (eval_episodes > kMaxEvalEpisodes) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--eval-episodes {} is beyond the limit of {}", eval_episodes,
                            kMaxEvalEpisodes));
  }

  // The suite: asked for, implied by the requested tasks, or the first one that runs here.
  const auto suites = (*cell)->Suites(table);
  std::string suite = req.suite;
  if (suite.empty() && !req.tasks.empty()) {
    if (auto t = table.Find(req.tasks.front())) suite = (*t)->suite;
  }
  if (suite.empty()) {
    for (const auto& s : suites) {
      for (const auto* t : (*cell)->TasksOfSuite(s, table)) {
        if (suite.empty() && catalogue.CheckRunnable(t->name, suites::EnvOptions{})) suite = s;
      }
    }
    if (suite.empty() && !suites.empty()) suite = suites.front();
  } else if (std::find(suites.begin(), suites.end(), suite) == suites.end()) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("category {} has no tasks in suite '{}' (its suites: {})", req.category,
                            suite, fmt::join(suites, ", ")));
  }
  plan.suite = suite;
  if (!req.agent_config.is_object()) {
    return Fail(ErrorCode::kInvalidArgument, "--agent-config must be a JSON object");
  }
  if (req.observation != "pixels" && req.observation != "state") {
    return Fail(ErrorCode::kInvalidArgument,
                "--observation must be pixels or state, got '" + req.observation + "'");
  }
  if (req.observation == "state" && pipeline->augmentation != categories::Augmentation::kNone) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--observation state: category {} augments images ({})", req.category,
                            categories::ToString(pipeline->augmentation)));
  }

  // Tasks: the cell's, or the requested ones, each of which must belong to the cell.
  std::vector<const categories::TaskInfo*> tasks;
  const auto cell_tasks = (*cell)->TasksOfSuite(suite, table);
  if (req.tasks.empty()) {
    tasks = cell_tasks;
  } else {
    for (const auto& name : req.tasks) {
      auto t = table.Find(name);
      EH_TRY(t);
      if (std::find(cell_tasks.begin(), cell_tasks.end(), *t) == cell_tasks.end()) {
        std::vector<std::string> names;
        for (const auto* ct : cell_tasks) names.push_back(ct->name);
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("task '{}' is not in category {} for suite {} (its tasks: {})",
                                name, req.category, suite, fmt::join(names, ", ")));
      }
      tasks.push_back(*t);
    }
  }

  // External agents resolve after the built-ins; each run records how to start its agent.
  std::vector<agents::AgentInfo> external_infos;
  std::vector<nlohmann::json> external_settings;
  for (auto spec : req.external_agents) {
    auto info = agents::MakeExternalAgentInfo(spec);
    EH_TRY(info);
    spec.name = info->name;  // plugins name themselves
    external_settings.push_back(agents::SettingsOf(spec));
    external_infos.push_back(std::move(*info));
  }
  auto find_agent = [&](const std::string& name) -> Result<const agents::AgentInfo*> {
    for (const auto& e : external_infos) {
      if (e.name == name) return &e;
    }
    auto a = agents::LookupAgent(name);
    if (a || external_infos.empty()) return a;
    std::vector<std::string> names = agents::AgentNames();
    for (const auto& e : external_infos) names.push_back(e.name);
    return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("agent", name, names));
  };
  auto settings_of = [&](const agents::AgentInfo* a) {
    for (size_t i = 0; i < external_infos.size(); ++i) {
      if (&external_infos[i] == a) return external_settings[i];
    }
    return nlohmann::json();
  };

  // Agents: the requested ones must fit every task; by default, those that fit.
  std::vector<const agents::AgentInfo*> agent_list;
  if (req.agents.empty()) {
    for (const auto& a : agents::AllAgents()) {
      if (a.in_default_set) agent_list.push_back(&a);
    }
    for (const auto& a : external_infos) agent_list.push_back(&a);
  } else {
    for (const auto& name : req.agents) {
      auto a = find_agent(name);
      EH_TRY(a);
      for (const auto* t : tasks) {
        if (!(*a)->Supports(t->action_type)) {
          return Fail(ErrorCode::kInvalidArgument,
                      fmt::format("agent '{}' cannot act in {} ({} actions)", name, t->name,
                                  categories::ToString(t->action_type)));
        }
      }
      agent_list.push_back(*a);
    }
  }

  for (const auto* t : tasks) {
    suites::EnvOptions env;
    env.pixels = req.observation == "pixels";
    env.state = !env.pixels;
    env.render.name = req.render.value_or(preset->render);
    const int crop_size = pipeline->augmentation == categories::Augmentation::kCrop ? 100 : 84;
    env.render.width = env.render.height = req.size.value_or(crop_size);
    env.pipeline = *pipeline;
    env.distractor = req.distractor;
    env.arcade = req.arcade;
    if (pipeline->distractor == categories::Distractor::kNaturalVideo &&
        !req.eval_videos_dir.empty()) {
      suites::EnvOptions eval = env;
      eval.distractor.videos_dir = req.eval_videos_dir;
      if (auto ok = catalogue.CheckRunnable(t->name, eval); !ok) {
        return tl::unexpected(WithContext(ok.error(), "--distractor-eval-videos"));
      }
    }
    if (auto ok = catalogue.CheckRunnable(t->name, env); !ok) {
      if (ok.error().code != ErrorCode::kUnavailable) return tl::unexpected(ok.error());
      plan.skipped.push_back({t->name, ok.error().message});
      continue;
    }
    for (const auto* a : agent_list) {
      if (!a->Supports(t->action_type)) continue;
      // Flags win over the preset; the preset's learner budget applies to learning agents.
      const bool learner = static_cast<bool>(a->preset_config);
      const int a_seeds =
          !req.seeds && learner && preset->learner_seeds ? preset->learner_seeds : seeds;
      const int64_t a_steps =
          !req.steps && learner && preset->learner_steps ? preset->learner_steps : steps;
      const int64_t a_eval_episodes = !req.eval_episodes && learner && preset->learner_eval_episodes
                                          ? preset->learner_eval_episodes
                                          : eval_episodes;
      for (int s = 0; s < a_seeds; ++s) {
        RunConfig c;
        c.agent = a->name;
        c.agent_version = a->version;
        c.task = t->name;
        c.pipeline = *pipeline;
        c.seed = static_cast<uint64_t>(s);
        c.budget_steps = a_steps;
        c.eval_every = eval_every;
        c.eval_episodes = a_eval_episodes;
        c.env = env;
        c.threads = req.threads;
        c.device = req.device;
        if (a->preset_config) c.agent_config = a->preset_config(preset->name);
        c.agent_config.merge_patch(req.agent_config);
        // A settings typo fails the plan, before any worker starts (and without libtorch).
        if (a->check_config) {
          if (auto st = a->check_config(c.agent_config); !st) {
            return Fail(ErrorCode::kInvalidArgument,
                        "--agent-config for agent " + a->name + ": " + st.error().message);
          }
        }
        c.eval_videos_dir = req.eval_videos_dir;
        c.external_agent = settings_of(a);
        c.external_env = catalogue.EnvSettings(t->name);
        plan.runs.push_back(std::move(c));
      }
    }
  }
  if (plan.runs.empty()) {
    std::string why;
    // One line per cause, not per task: an Atari cell's games share one reason.
    for (const auto& g : GroupByReason(plan.skipped)) {
      why += g.tasks.size() == 1
                 ? fmt::format("\n  {}: {}", g.tasks[0],
                               SplitUnrunnableReason(g.tasks[0], g.full[0]).specific)
                 : fmt::format("\n  {} tasks ({} ... {}): {}", g.tasks.size(), g.tasks.front(),
                               g.tasks.back(), g.reason);
    }
    return Fail(ErrorCode::kUnavailable,
                fmt::format("nothing to run in category {}:{}", req.category,
                            why.empty() ? " no agent fits its tasks" : why));
  }
  return plan;
}

}  // namespace eh::harness
