// Planning: from a category, agents, tasks and a budget preset to the list of runs.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "agents/external/external_agent.h"
#include "categories/category.h"
#include "common/enum_names.h"
#include "common/status.h"
#include "harness/run/run_config.h"
#include "suites/external/task_registrations.h"

namespace eh::harness {

/// Named budgets: "quick" (minutes on a laptop), "paper" (the paper's protocol) and "100k" (the
/// paper's protocol cut at 100k env steps, the data-efficient benchmarks' budget).
struct Preset {
  std::string name;
  int seeds;
  int64_t steps;
  int64_t eval_every;
  int64_t eval_episodes;
  std::string render;
  /// Agents that learn (those declaring preset settings) may get a smaller budget, so a quick
  /// table with learners stays quick; 0 = the same as above.
  int learner_seeds = 0;
  int64_t learner_steps = 0;
  int64_t learner_eval_episodes = 0;
};

/// Every preset's name, in table order (for help texts).
std::vector<std::string> PresetNames();

/// The preset called `name`, or kInvalidArgument with a suggestion.
Result<Preset> LookupPreset(const std::string& name);

/// What the user asked `run` for; unset optionals come from the preset.
struct PlanRequest {
  std::string category;
  /// Agent names, or one of the sets: "paper" (the default when empty: the cell's agent per
  /// family, random and the registered external agents) or "all" (every fitting agent).
  std::vector<std::string> agents;
  std::vector<std::string> tasks;  ///< empty = every task of the cell
  /// Which suite's instantiation of the cell to run ("" = the first listed suite with a task
  /// runnable here: arcade for C1–C3). A plan never mixes suites.
  std::string suite;
  std::string preset = "paper";
  std::optional<int> seeds;
  std::optional<int64_t> steps;
  std::optional<int64_t> eval_every;
  std::optional<int64_t> eval_episodes;
  std::optional<std::string> render;
  /// Square pixel size; unset = 84, or 100 in crop cells (the crop cuts 84 from it).
  std::optional<int> size;
  int threads = 1;
  std::string device = "cpu";  ///< compute device for libtorch agents ("cpu", "cuda:0")
  /// Pixels, or the low-dimensional state (sanity checks).
  suites::ObservationMode observation = suites::ObservationMode::kPixels;
  /// Agent settings merged over the preset's (JSON merge patch); part of each run's settings.
  nlohmann::json agent_config = nlohmann::json::object();
  suites::DistractorOptions distractor;  ///< clips for natural-video cells
  std::string eval_videos_dir;           ///< separate eval clips ("" = the same)
  suites::ArcadeOptions arcade;          ///< sticky actions and ramping for arcade tasks
  /// Registered, one-off (--agent-command) and plugin agents, looked up after the built-ins.
  std::vector<agents::ExternalAgentSpec> external_agents;
};

/// A task of the cell that will not run, and why.
struct SkippedTask {
  std::string task;
  std::string reason;
};

/// Why a task cannot run, told so that many tasks with one cause can be told once.
struct UnrunnableReason {
  /// The message without its name-prefix ("task 'ale/Pong' cannot run here: ",
  /// "arcade/breakout: "), for printing beside the task's name.
  std::string specific;
  /// `specific` with any other mention of the task replaced by SUITE/NAME, e.g. "Atari: no
  /// emulator in this build; ... tasks register ale/NAME ...": tasks with one cause share it.
  std::string general;
  /// The general reason's first clause (up to "; " or " ("), short enough for a table cell.
  std::string headline;
};

/// Splits the message of `task`'s CheckRunnable error into its general reason and headline.
UnrunnableReason SplitUnrunnableReason(const std::string& task, const std::string& message);

/// Tasks that cannot run for one general reason.
struct UnrunnableGroup {
  std::string reason;              ///< the shared UnrunnableReason::general
  std::vector<std::string> tasks;  ///< in the order given
  std::vector<std::string> full;   ///< each task's whole message, in the order of `tasks`
};

/// `skipped` grouped by general reason, groups in order of their first task.
std::vector<UnrunnableGroup> GroupByReason(const std::vector<SkippedTask>& skipped);

/// The agent sets `run --agents` names instead of agents (kAgentSetNames' entries).
enum class AgentSet { kPaper, kAll };

/// The agent sets' names; no agent may be registered under one.
inline constexpr auto kAgentSetNames =
    MakeEnumNames<AgentSet>("agent set", {{AgentSet::kPaper, "paper"}, {AgentSet::kAll, "all"}});

/// Checks a name given to an external agent: an identifier (CheckName) that is not an agent
/// set's name, so `--agents all` keeps meaning the set.
Status CheckExternalAgentName(std::string_view what, const std::string& name);

/// How an agent came into a plan, or why one the cell names was left out.
struct PlannedAgent {
  std::string agent;
  std::string family;  ///< the family it stands for (the cell's table's, else its own)
  /// "paper" (the cell's table), "floor" (random), "registered" (an external agent),
  /// "default" (a cell without a table), "all" or "named" (--agents)
  std::string role;
  std::string left_out;  ///< why it has no runs ("" = it has runs)
};

/// The runs to execute.
struct Plan {
  std::string category;
  std::string suite;  ///< the suite all the plan's tasks come from
  Preset preset;
  std::vector<RunConfig> runs;
  std::vector<SkippedTask> skipped;
  /// The agents asked for, in plan order, each with its family and role; those with no runs
  /// say why (not registered, pixels only under --observation state, no fitting action type).
  std::vector<PlannedAgent> agents;
};

/// The agents `set` stands for in `cell` over `tasks` (`external`: the registered agents,
/// which both sets include): kPaper is random plus the cell's agent per family
/// (Category::agents; a cell without a table plans the agents marked in_default_set), kAll every
/// agent; of these, only those that can act in `tasks`. An agent of the cell's table that
/// cannot act in them or is not registered, and any agent that reads only pixels under state
/// observations, stays in the list with its reason in `left_out`.
std::vector<PlannedAgent> AgentSetOf(AgentSet set, const categories::Category& cell,
                                     const std::vector<const categories::TaskInfo*>& tasks,
                                     suites::ObservationMode observation,
                                     const std::vector<const agents::AgentInfo*>& external);

/// Resolves names (with suggestions), checks fit (agents vs action types, tasks vs cell) and
/// lists every agent × runnable task × seed. Tasks of the cell that cannot run here are listed
/// in `skipped` with their reason; an empty plan is kUnavailable. `tasks` is the table the
/// cell's tasks come from and how each runs (built-ins plus registered tasks); runs of a
/// registered task record its command in `external_env`.
Result<Plan> MakePlan(const categories::CategorySet& cells, const PlanRequest& request,
                      const suites::TaskCatalogue& tasks = suites::TaskCatalogue::Builtin());

}  // namespace eh::harness
