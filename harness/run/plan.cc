#include "harness/run/plan.h"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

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
      // The 100k view of the data-efficient benchmarks (PlaNet's and DrQ's DMC-100k, Atari 100k):
      // the paper's protocol cut at 100k env steps.
      {"100k", 5, 100000, 10000, 10, "dmc"},
  };
  return kPresets;
}

}  // namespace

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  for (const auto& p : Presets()) names.push_back(p.name);
  return names;
}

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

namespace {

// The budget every run of a plan gets unless its agent takes the preset's learner budget.
struct Budget {
  int seeds = 0;
  int64_t steps = 0;
  int64_t eval_every = 0;
  int64_t eval_episodes = 0;
};

// The request's budget (flags over the preset), refused when out of range.
Result<Budget> ResolveBudget(const PlanRequest& req, const Preset& preset) {
  Budget b;
  b.seeds = req.seeds.value_or(preset.seeds);
  b.steps = req.steps.value_or(preset.steps);
  b.eval_every = req.eval_every.value_or(preset.eval_every);
  b.eval_episodes = req.eval_episodes.value_or(preset.eval_episodes);
  if (b.seeds < 1) return Fail(ErrorCode::kInvalidArgument, "--seeds must be at least 1");
  if (b.steps < 1) return Fail(ErrorCode::kInvalidArgument, "--steps must be at least 1");
  if (b.eval_every < 0) return Fail(ErrorCode::kInvalidArgument, "--eval-every must be >= 0");
  if (b.eval_episodes < 1) {
    return Fail(ErrorCode::kInvalidArgument,
                "--eval-episodes must be at least 1 (the final evaluation is the run's score)");
  }
  if (req.threads < 1) return Fail(ErrorCode::kInvalidArgument, "--threads must be at least 1");
  // Upper bounds catch typos and saturated parses (CLI11 turns --steps 1e20 into INT64_MAX):
  // a billion env steps is 2000x the paper's budget, more than any one run is given.
  constexpr int64_t kMaxSteps = 1'000'000'000;
  constexpr int kMaxSeeds = 1000;
  constexpr int64_t kMaxEvalEpisodes = 10000;
  if (b.steps > kMaxSteps) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("--steps {} is beyond the limit of {} env steps per run", b.steps, kMaxSteps));
  }
  if (b.seeds > kMaxSeeds) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--seeds {} is beyond the limit of {} seeds", b.seeds, kMaxSeeds));
  }
  if (b.eval_episodes > kMaxEvalEpisodes) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--eval-episodes {} is beyond the limit of {}", b.eval_episodes,
                            kMaxEvalEpisodes));
  }
  return b;
}

// The plan's suite: asked for (and then one of the cell's), implied by the first requested task,
// or the first of the cell's suites with a task that runs here.
Result<std::string> ChooseSuite(const categories::Category& cell, const PlanRequest& req,
                                const suites::TaskCatalogue& catalogue) {
  const categories::TaskTable& table = catalogue.table();
  const auto suites = cell.Suites(table);
  std::string suite = req.suite;
  if (suite.empty() && !req.tasks.empty()) {
    if (auto t = table.Find(req.tasks.front())) suite = (*t)->suite;
  }
  if (suite.empty()) {
    for (const auto& s : suites) {
      for (const auto* t : cell.TasksOfSuite(s, table)) {
        if (suite.empty() && catalogue.CheckRunnable(t->name, suites::EnvOptions{})) suite = s;
      }
    }
    if (suite.empty() && !suites.empty()) suite = suites.front();
  } else if (std::find(suites.begin(), suites.end(), suite) == suites.end()) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("category {} has no tasks in suite '{}' (its suites: {})", req.category,
                            suite, fmt::join(suites, ", ")));
  }
  return suite;
}

// Refuses agent settings that are not an object and observation kinds the cell cannot use.
Status CheckObservationSettings(const PlanRequest& req, const categories::Pipeline& pipeline) {
  if (!req.agent_config.is_object()) {
    return Fail(ErrorCode::kInvalidArgument, "--agent-config must be a JSON object");
  }
  if (req.observation == suites::ObservationMode::kState &&
      pipeline.augmentation != categories::Augmentation::kNone) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--observation state: category {} augments images ({})", req.category,
                            categories::ToString(pipeline.augmentation)));
  }
  return {};
}

// The plan's tasks: the cell's tasks of `suite`, or the requested ones, each of which must be
// one of them.
Result<std::vector<const categories::TaskInfo*>> ChooseTasks(const categories::Category& cell,
                                                             const PlanRequest& req,
                                                             const std::string& suite,
                                                             const categories::TaskTable& table) {
  const auto cell_tasks = cell.TasksOfSuite(suite, table);
  if (req.tasks.empty()) return cell_tasks;
  std::vector<const categories::TaskInfo*> tasks;
  for (const auto& name : req.tasks) {
    auto t = table.Find(name);
    EH_TRY(t);
    if (std::find(cell_tasks.begin(), cell_tasks.end(), *t) == cell_tasks.end()) {
      std::vector<std::string> names;
      for (const auto* ct : cell_tasks) names.push_back(ct->name);
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("task '{}' is not in category {} for suite {} (its tasks: {})", name,
                              req.category, suite, fmt::join(names, ", ")));
    }
    tasks.push_back(*t);
  }
  return tasks;
}

// The request's external agents, resolved, with the settings each run records to start its
// agent (infos[i] goes with settings[i]). Runs point into `infos`: it must not change after.
struct ExternalAgents {
  std::vector<agents::AgentInfo> infos;
  std::vector<nlohmann::json> settings;

  // The built-in or external agent called `name`; unknown names get suggestions from both.
  Result<const agents::AgentInfo*> Find(const std::string& name) const {
    for (const auto& e : infos) {
      if (e.name == name) return &e;
    }
    auto a = agents::LookupAgent(name);
    if (a || infos.empty()) return a;
    std::vector<std::string> names = agents::AgentNames();
    for (const auto& e : infos) names.push_back(e.name);
    return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("agent", name, names));
  }

  // The settings of `a` if it is one of `infos`, null for a built-in.
  nlohmann::json SettingsOf(const agents::AgentInfo* a) const {
    for (size_t i = 0; i < infos.size(); ++i) {
      if (&infos[i] == a) return settings[i];
    }
    return nlohmann::json();
  }
};

// Resolves the external agents after the built-ins (plugins name themselves here).
Result<ExternalAgents> ResolveExternalAgents(const PlanRequest& req) {
  ExternalAgents out;
  for (auto spec : req.external_agents) {
    auto info = agents::MakeExternalAgentInfo(spec);
    EH_TRY(info);
    spec.name = info->name;  // plugins name themselves
    out.settings.push_back(agents::SettingsOf(spec));
    out.infos.push_back(std::move(*info));
  }
  return out;
}

// Why `a` cannot act in `tasks` ("" when it can in at least one): a set leaves such an agent
// out with this reason.
std::string CannotAct(const agents::AgentInfo& a,
                      const std::vector<const categories::TaskInfo*>& tasks) {
  for (const auto* t : tasks) {
    if (a.Supports(t->action_type)) return "";
  }
  return tasks.empty() ? "no task"
                       : fmt::format("cannot act in the cell's {} actions",
                                     categories::ToString(tasks.front()->action_type));
}

// The agent set the request names: "paper" when it names none.
Result<std::optional<AgentSet>> RequestedSet(const std::vector<std::string>& names) {
  if (names.empty()) return std::optional<AgentSet>(AgentSet::kPaper);
  for (const auto& n : names) {
    if (auto set = kAgentSetNames.Find(n)) {
      if (names.size() > 1) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("--agents: '{}' names an agent set; give it alone", n));
      }
      return std::optional<AgentSet>(*set);
    }
  }
  return std::optional<AgentSet>();
}

// The named agents, each of which must fit every task (and read state vectors under
// --observation state).
Result<std::vector<PlannedAgent>> NamedAgents(const PlanRequest& req,
                                              const std::vector<const categories::TaskInfo*>& tasks,
                                              const ExternalAgents& external) {
  std::vector<PlannedAgent> out;
  for (const auto& name : req.agents) {
    auto a = external.Find(name);
    EH_TRY(a);
    for (const auto* t : tasks) {
      if (!(*a)->Supports(t->action_type)) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("agent '{}' cannot act in {} ({} actions)", name, t->name,
                                categories::ToString(t->action_type)));
      }
    }
    if (req.observation == suites::ObservationMode::kState && !(*a)->pixels_only_because.empty()) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("agent '{}' learns from pixels only ({}); drop --observation state",
                              name, (*a)->pixels_only_because));
    }
    out.push_back({(*a)->name, (*a)->family, "named", ""});
  }
  return out;
}

}  // namespace

Status CheckExternalAgentName(std::string_view what, const std::string& name) {
  EH_TRY(CheckName(what, name, NameKind::kIdentifier));
  if (kAgentSetNames.Find(name)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{} '{}' names an agent set (`--agents {}`); choose another name", what,
                            name, name));
  }
  return {};
}

std::vector<PlannedAgent> AgentSetOf(AgentSet set, const categories::Category& cell,
                                     const std::vector<const categories::TaskInfo*>& tasks,
                                     suites::ObservationMode observation,
                                     const std::vector<const agents::AgentInfo*>& external) {
  std::vector<PlannedAgent> out;
  // Adds `a` once; a second family naming an agent already in the set adds nothing. Only the
  // cell's own agents are listed when they cannot act in its tasks: the rest of a set is
  // whatever fits.
  const auto add = [&](const agents::AgentInfo& a, std::string family, std::string role) {
    for (const auto& p : out) {
      if (p.agent == a.name) return;
    }
    std::string left_out = CannotAct(a, tasks);
    if (!left_out.empty() && role != "paper") return;
    if (left_out.empty() && observation == suites::ObservationMode::kState &&
        !a.pixels_only_because.empty()) {
      left_out = "learns from pixels only (" + a.pixels_only_because + ")";
    }
    out.push_back({a.name, std::move(family), std::move(role), std::move(left_out)});
  };
  const auto find = [&](const std::string& name) -> Result<const agents::AgentInfo*> {
    for (const auto* e : external) {
      if (e->name == name) return e;
    }
    return agents::LookupAgent(name);
  };
  if (set == AgentSet::kAll) {
    for (const auto& a : agents::AllAgents()) add(a, a.family, "all");
  } else if (!cell.agents.empty()) {
    if (auto random = agents::LookupAgent("random")) add(**random, (*random)->family, "floor");
    for (const auto& ca : cell.agents) {
      auto a = find(ca.agent);
      if (a) {
        add(**a, ca.family, "paper");
      } else {
        // Listed, not dropped: a build without libtorch, or a cell naming an agent not yet
        // registered, says which family goes unrepresented.
        out.push_back({ca.agent, ca.family, "paper", "not registered: " + a.error().message});
      }
    }
  } else {
    for (const auto& a : agents::AllAgents()) {
      if (a.in_default_set) add(a, a.family, "default");
    }
  }
  for (const auto* e : external) add(*e, e->family, set == AgentSet::kAll ? "all" : "registered");
  return out;
}

namespace {

// The plan's agents: the named ones, each of which must fit every task, or those of the agent
// set the request names (AgentSetOf); `planned` gets how each came in.
Result<std::vector<const agents::AgentInfo*>> ChooseAgents(
    const PlanRequest& req, const categories::Category& cell,
    const std::vector<const categories::TaskInfo*>& tasks, const ExternalAgents& external,
    std::vector<PlannedAgent>* planned) {
  auto set = RequestedSet(req.agents);
  EH_TRY(set);
  if (*set) {
    std::vector<const agents::AgentInfo*> ext;
    for (const auto& e : external.infos) ext.push_back(&e);
    *planned = AgentSetOf(**set, cell, tasks, req.observation, ext);
  } else {
    auto named = NamedAgents(req, tasks, external);
    EH_TRY(named);
    *planned = std::move(*named);
  }
  std::vector<const agents::AgentInfo*> agent_list;
  for (const auto& p : *planned) {
    if (!p.left_out.empty()) continue;
    auto a = external.Find(p.agent);
    EH_TRY(a);
    agent_list.push_back(*a);
  }
  return agent_list;
}

// What the plan's runs share once the cell, preset and budget are resolved.
struct PlanContext {
  const PlanRequest& req;
  const Preset& preset;
  const Budget& budget;
  const categories::Pipeline& pipeline;
  const suites::TaskCatalogue& catalogue;
  const ExternalAgents& external;
};

// The environment options of every run: observation kind, render settings and size (100 in
// crop cells, as the crop cuts 84 from it), the cell's pipeline, distractor and arcade options.
suites::EnvOptions EnvOptionsOf(const PlanContext& ctx) {
  suites::EnvOptions env;
  env.pixels = ctx.req.observation == suites::ObservationMode::kPixels;
  env.state = !env.pixels;
  env.render.name = ctx.req.render.value_or(ctx.preset.render);
  const int crop_size = ctx.pipeline.augmentation == categories::Augmentation::kCrop ? 100 : 84;
  env.render.width = env.render.height = ctx.req.size.value_or(crop_size);
  env.pipeline = ctx.pipeline;
  env.distractor = ctx.req.distractor;
  env.arcade = ctx.req.arcade;
  return env;
}

// `env` with the frames agent `a` asks for (AgentInfo::frame_size and frame_stack), unless --size
// names a size: in crop cells rendered larger by what the crop cuts (84 of 100), so the crop
// still yields the agent's size.
suites::EnvOptions ForAgent(const PlanContext& ctx, const agents::AgentInfo& a,
                            suites::EnvOptions env) {
  if (!env.pixels) return env;
  if (a.frame_size > 0 && !ctx.req.size) {
    const bool crop = ctx.pipeline.augmentation == categories::Augmentation::kCrop;
    env.render.width = env.render.height = crop ? (a.frame_size * 100 + 42) / 84 : a.frame_size;
  }
  if (a.frame_stack > 0) env.frame_stack = a.frame_stack;
  return env;
}

// Checks that `task` can play the separate evaluation clips, where the cell plays clips and the
// request names some.
Status CheckEvalVideos(const PlanContext& ctx, const std::string& task,
                       const suites::EnvOptions& env) {
  if (ctx.pipeline.distractor != categories::Distractor::kNaturalVideo ||
      ctx.req.eval_videos_dir.empty()) {
    return {};
  }
  suites::EnvOptions eval = env;
  eval.distractor.videos_dir = ctx.req.eval_videos_dir;
  if (auto ok = ctx.catalogue.CheckRunnable(task, eval); !ok) {
    return tl::unexpected(WithContext(ok.error(), "--distractor-eval-videos"));
  }
  return {};
}

// Appends every seed's run of agent `a` on task `t` to `plan`. Flags win over the preset; the
// preset's learner budget applies to learning agents. A settings typo fails the plan here,
// before any worker starts (and without libtorch).
Status AddRuns(const PlanContext& ctx, const categories::TaskInfo& t, const agents::AgentInfo& a,
               const suites::EnvOptions& cell_env, Plan* plan) {
  const PlanRequest& req = ctx.req;
  const suites::EnvOptions env = ForAgent(ctx, a, cell_env);
  const Preset& preset = ctx.preset;
  const bool learner = static_cast<bool>(a.preset_config);
  const int a_seeds =
      !req.seeds && learner && preset.learner_seeds ? preset.learner_seeds : ctx.budget.seeds;
  const int64_t a_steps =
      !req.steps && learner && preset.learner_steps ? preset.learner_steps : ctx.budget.steps;
  const int64_t a_eval_episodes = !req.eval_episodes && learner && preset.learner_eval_episodes
                                      ? preset.learner_eval_episodes
                                      : ctx.budget.eval_episodes;
  if (a.wants_mask && env.pixels) {
    // Its environment renders the relevance mask: a task that cannot fails the plan here.
    suites::EnvOptions masked = env;
    masked.mask = true;
    if (auto ok = ctx.catalogue.CheckRunnable(t.name, masked); !ok) {
      return tl::unexpected(WithContext(ok.error(), "agent " + a.name));
    }
  }
  for (int s = 0; s < a_seeds; ++s) {
    RunConfig c;
    c.agent = a.name;
    c.agent_version = a.version;
    c.task = t.name;
    c.pipeline = ctx.pipeline;
    c.seed = static_cast<uint64_t>(s);
    c.budget_steps = a_steps;
    c.eval_every = ctx.budget.eval_every;
    c.eval_episodes = a_eval_episodes;
    c.env = env;
    c.env.mask = a.wants_mask && env.pixels;
    c.threads = req.threads;
    c.device = req.device;
    if (a.preset_config) c.agent_config = a.preset_config(preset.name);
    if (a.takes_settings) c.agent_config.merge_patch(req.agent_config);
    if (a.check_config) {
      if (auto st = a.check_config(c.agent_config); !st) {
        return Fail(ErrorCode::kInvalidArgument,
                    "--agent-config for agent " + a.name + ": " + st.error().message);
      }
    }
    c.eval_videos_dir = req.eval_videos_dir;
    c.external_agent = ctx.external.SettingsOf(&a);
    c.external_env = ctx.catalogue.EnvSettings(t.name);
    plan->runs.push_back(std::move(c));
  }
  return {};
}

// Lists the runs of every agent on every task that runs here; a task that cannot run
// (kUnavailable) goes to `plan->skipped`, any other failure of its check fails the plan.
Status AddTasks(const PlanContext& ctx, const std::vector<const categories::TaskInfo*>& tasks,
                const std::vector<const agents::AgentInfo*>& agent_list, Plan* plan) {
  for (const auto* t : tasks) {
    const suites::EnvOptions env = EnvOptionsOf(ctx);
    EH_TRY(CheckEvalVideos(ctx, t->name, env));
    if (auto ok = ctx.catalogue.CheckRunnable(t->name, env); !ok) {
      if (ok.error().code != ErrorCode::kUnavailable) return tl::unexpected(ok.error());
      plan->skipped.push_back({t->name, ok.error().message});
      continue;
    }
    for (const auto* a : agent_list) {
      if (!a->Supports(t->action_type)) continue;
      EH_TRY(AddRuns(ctx, *t, *a, env, plan));
    }
  }
  return {};
}

// Why a plan of category `category` has no runs: one line per cause, not per task (an Atari
// cell's games share one reason), or that no agent fits its tasks.
Error NothingToRun(const std::string& category, const std::vector<SkippedTask>& skipped) {
  std::string why;
  for (const auto& g : GroupByReason(skipped)) {
    why += g.tasks.size() == 1 ? fmt::format("\n  {}: {}", g.tasks[0],
                                             SplitUnrunnableReason(g.tasks[0], g.full[0]).specific)
                               : fmt::format("\n  {} tasks ({} ... {}): {}", g.tasks.size(),
                                             g.tasks.front(), g.tasks.back(), g.reason);
  }
  return Error{ErrorCode::kUnavailable,
               fmt::format("nothing to run in category {}:{}", category,
                           why.empty() ? " no agent fits its tasks" : why)};
}

}  // namespace

Result<Plan> MakePlan(const categories::CategorySet& cells, const PlanRequest& req,
                      const suites::TaskCatalogue& catalogue) {
  auto cell = cells.Find(req.category);
  EH_TRY(cell);
  auto pipeline = (*cell)->RunPipeline();
  EH_TRY(pipeline);
  auto preset = LookupPreset(req.preset);
  EH_TRY(preset);
  Plan plan;
  plan.category = req.category;
  plan.preset = *preset;
  auto budget = ResolveBudget(req, *preset);
  EH_TRY(budget);
  auto suite = ChooseSuite(**cell, req, catalogue);
  EH_TRY(suite);
  plan.suite = *suite;
  EH_TRY(CheckObservationSettings(req, *pipeline));
  auto tasks = ChooseTasks(**cell, req, *suite, catalogue.table());
  EH_TRY(tasks);
  auto external = ResolveExternalAgents(req);
  EH_TRY(external);
  auto agent_list = ChooseAgents(req, **cell, *tasks, *external, &plan.agents);
  EH_TRY(agent_list);
  const PlanContext ctx{req, *preset, *budget, *pipeline, catalogue, *external};
  EH_TRY(AddTasks(ctx, *tasks, *agent_list, &plan));
  if (plan.runs.empty()) return tl::unexpected(NothingToRun(req.category, plan.skipped));
  return plan;
}

}  // namespace eh::harness
