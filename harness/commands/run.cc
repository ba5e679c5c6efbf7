// `evalharness run --category C`: plans agent × task × seed, runs them in worker processes,
// stores every episode, and prints the cell's table. Rerunning resumes.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "agents/external/fingerprint.h"
#include "agents/external/registrations.h"
#include "categories/category.h"
#include "common/files.h"
#include "common/json_depth.h"
#include "common/names.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "harness/run/plan.h"
#include "harness/run/pool.h"
#include "harness/run/runner.h"
#include "harness/slurm/slurm.h"
#include "harness/slurm/slurm_backend.h"
#include "harness/table.h"
#include "reports/report.h"
#include "results_db/database.h"
#include "results_db/episode_journal.h"
#include "results_db/layout.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

class RunCommand final : public Command {
 public:
  RunCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("run", "Train and evaluate agents on a category's tasks");
    app_->add_option("--category", req_.category, "The cell to run (C1..C8 or user-defined)")
        ->required();
    app_->add_option("--agents", req_.agents,
                     "Agents (comma-separated), or a set: paper (the default: the cell's agent per "
                     "family, random and registered agents) | all (every agent that fits)")
        ->delimiter(',');
    app_->add_option("--tasks", req_.tasks, "Tasks of the cell (comma-separated; default: all)")
        ->delimiter(',');
    app_->add_option("--suite", req_.suite,
                     "Which suite's instance of the cell to run, e.g. arcade | ale (default: "
                     "the first one runnable here)");
    app_->add_option("--preset", req_.preset,
                     fmt::format("{} (sets the defaults below)", fmt::join(PresetNames(), " | ")));
    app_->add_option("--seeds", req_.seeds, "Runs per agent and task (seeds 0..N-1)");
    app_->add_option("--steps", req_.steps, "Training budget in environment steps");
    app_->add_option("--eval-every", req_.eval_every,
                     "Env steps between evaluations (0: end only)");
    app_->add_option("--eval-episodes", req_.eval_episodes, "Episodes per evaluation");
    app_->add_option("--render", req_.render, "Render setting: dmc | fast");
    app_->add_option("--size", req_.size, "Pixel size, square (default 84; 100 in crop cells)")
        ->check(CLI::Range(16, 1024));
    threads_opt_ = app_->add_option("--threads", req_.threads,
                                    "Compute threads per run (recorded; default cores / workers)")
                       ->check(CLI::Range(1, 256));
    app_->add_option("--device", req_.device,
                     "Compute device of libtorch agents: cpu | cuda | cuda:N (recorded)");
    app_->add_option("--agent-config", agent_config_,
                     "Agent settings as a JSON object, over the preset's (recorded); agents "
                     "without settings (random) are left as they are");
    AddEnumOption(app_, "--observation", &req_.observation, suites::kObservationModeNames,
                  suites::kObservationModeNames.Names(),
                  "pixels | state (low-dimensional state, for sanity checks)");
    app_->add_option("--distractor-videos", req_.distractor.videos_dir,
                     "Folder of background clips for natural-video cells");
    app_->add_option("--distractor-eval-videos", req_.eval_videos_dir,
                     "Separate clips for evaluation episodes (default: the same)");
    app_->add_flag("--distractor-grayscale", req_.distractor.grayscale,
                   "Grey-scale background clips");
    app_->add_option("--sticky-action-prob", req_.arcade.sticky_action_prob,
                     "Arcade games: chance the previous action repeats (default 0.1)")
        ->check(CLI::Range(0.0, 1.0));
    app_->add_flag("--no-difficulty-ramping", no_ramping_,
                   "Arcade games: turn the published difficulty ramp off");
    app_->add_option("--workers", workers_, "Worker processes")->check(CLI::Range(1, 256));
    app_->add_option("--progress-every", progress_every_s_,
                     "Without a terminal: seconds between progress lines on stderr (0 = none; "
                     "default 30)")
        ->check(CLI::NonNegativeNumber);
    app_->add_flag("--dry-run", dry_run_, "Print the plan; write nothing");
    AddEnumOption(app_, "--format", &format_, kOutputFormatNames,
                  OutputFormatNames({OutputFormat::kTable, OutputFormat::kJson}),
                  "Plan format for --dry-run: table | json");
    app_->add_option("--out", out_, "With --dry-run: write the plan to this file");
    app_->add_flag("--no-report", no_report_, "Do not print the cell's table at the end");
    app_->add_flag("--rerun", rerun_,
                   "Run again the stored runs of external agents whose files changed since");
    app_->add_option("--agent-command", agent_command_,
                     "One-off external agent: shell command speaking docs/protocol.md");
    app_->add_option("--agent-name", agent_name_, "Name of the --agent-command agent")
        ->default_str("external");
    app_->add_option("--agent-timeout", agent_timeout_,
                     "Per-message reply timeout (s) for protocol agents (default 30)")
        ->check(CLI::PositiveNumber);
    app_->add_option("--plugin", plugins_, "C++ agent plugin(s) to load (shared libraries)");
    AddEnumOption(app_, "--backend", &backend_, kBackendNames, kBackendNames.Names(),
                  "local (worker processes here) | slurm (one job array, a task per run)");
    app_->add_option("--slurm-args", slurm_args_,
                     "Extra sbatch arguments, split like a shell would but never expanded "
                     "(e.g. \"--partition=gpu --gres=gpu:1 --time=12:00:00\")");
    app_->add_option("--array-max", array_max_,
                     "Slurm: at most this many array tasks at once (sbatch --array=...%N)")
        ->check(CLI::Range(1, 100000));
    app_->add_flag("--wait", wait_, "Slurm: follow the job array until every task has ended");
    app_->add_option("--shard-dir", shard_dir_,
                     "Slurm: folder for the plan, job script, logs and one shard database per "
                     "run (default <db>.shards; must be on a file system the nodes share)");
    app_->add_option("--checkpoint-every", execute_.checkpoint_every,
                     "Learners: training env steps between checkpoints, besides the one after "
                     "each evaluation (0: only those); an interrupted run resumes from the newest")
        ->check(CLI::NonNegativeNumber);
    app_->add_flag("--keep-checkpoints", execute_.keep_checkpoints,
                   "Keep a learner's last checkpoint (its final state) when its run is done");
    workers_opt_ = app_->get_option("--workers");
  }

  int Execute() override {
    auto context = LoadTaskContext(common_);
    if (!context) return ReportError(context.error());
    const suites::TaskCatalogue& tasks = context->tasks;
    const categories::CategorySet* cells = &context->cells;
    req_.arcade.difficulty_ramping = !no_ramping_;
    if (auto st = AddExternalAgents(); !st) return ReportError(st.error());
    if (!agent_config_.empty()) {
      if (JsonTooDeepAt(agent_config_)) {
        return ReportError(
            Error{ErrorCode::kInvalidArgument,
                  fmt::format("--agent-config is nested more than {} levels deep", kMaxJsonDepth)});
      }
      auto parsed = ParseJsonText(agent_config_);
      if (!parsed) {
        return ReportError(
            Error{ErrorCode::kInvalidArgument, "--agent-config: " + parsed.error().message});
      }
      req_.agent_config = std::move(*parsed);
      if (!req_.agent_config.is_object()) {
        return ReportError(Error{ErrorCode::kInvalidArgument,
                                 "--agent-config is not a JSON object: " + agent_config_});
      }
    }
    const bool slurm = backend_ == Backend::kSlurm;
    if (!slurm && (!slurm_args_.empty() || array_max_ > 0 || wait_ || !shard_dir_.empty())) {
      return ReportError(Error{ErrorCode::kInvalidArgument,
                               "--slurm-args, --array-max, --wait and --shard-dir need "
                               "--backend slurm"});
    }
    if (slurm && workers_opt_->count() > 0) {
      return ReportError(Error{ErrorCode::kInvalidArgument,
                               "--workers is for the local backend; with --backend slurm every "
                               "run is an array task (limit them with --array-max)"});
    }
    if (slurm && threads_opt_->count() == 0) {
      // Each task gets its own allocation: one thread unless asked (sbatch --cpus-per-task).
      req_.threads = 1;
    } else if (threads_opt_->count() == 0) {
      // Share the machine's cores between the workers running at once.
      const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
      req_.threads = std::max(1, static_cast<int>(cores) / workers_);
    }
    auto plan = MakePlan(*cells, req_, tasks);
    if (!plan) return ReportError(plan.error());
    for (const auto& s : plan->skipped) {
      fmt::print(stderr, "evalharness: skipping {}: {}\n", s.task, s.reason);
    }
    for (const auto& a : plan->agents) {
      // A cell's own agent left out is a family the comparison will miss.
      if (a.left_out.empty()) continue;
      fmt::print(stderr, "evalharness: {}: leaving out {} ({}): {}\n", plan->category,
                 Printable(a.agent), Printable(a.family), a.left_out);
    }
    if (dry_run_) return PrintPlan(*plan);
    if (slurm) return SubmitToSlurm(*plan);

    auto db = db::Database::Open(common_.db_path);
    if (!db) return ReportError(db.error());
    // The cells go in first: a user cell whose id is stored with another meaning stops the run
    // before any of its runs is written.
    if (auto st = RememberCells(*db, *cells); !st) return ReportError(st.error());
    std::vector<int64_t> ids;
    for (const auto& run : plan->runs) {
      auto id = RegisterRun(*db, run, tasks.table());
      if (!id) return ReportError(id.error());
      ids.push_back(*id);
    }
    if (auto st = CheckAgentFiles(*db, plan->runs, ids); !st) return ReportError(st.error());
    fmt::print(
        stderr, "evalharness: category {} (suite {}): {} run(s) in {} (preset {}, {} worker(s))\n",
        plan->category, plan->suite, ids.size(), common_.db_path, plan->preset.name, workers_);
    PoolOptions pool;
    pool.db_path = common_.db_path;
    pool.workers = workers_;
    pool.progress_bar = isatty(STDERR_FILENO) != 0;
    pool.progress_every_s = progress_every_s_;
    pool.execute = execute_;
    auto summary = RunPool(ids, pool);
    if (!summary) return ReportError(summary.error());
    fmt::print(stderr, "evalharness: {} completed, {} already done, {} failed\n",
               summary->completed, summary->already_done, summary->failed);
    for (const auto& f : summary->failures) fmt::print(stderr, "  failed: {}\n", f);
    if (summary->interrupted) {
      fmt::print(stderr, "evalharness: interrupted; rerun the same command to resume\n");
      return kExitInterrupted;
    }
    if (!no_report_) {
      // `report --category C`'s defaults (replications, seed), so the closing table is the
      // report's to the digit, not a preview of it.
      reports::ReportOptions ro;
      ro.categories = {plan->category};
      auto report = reports::BuildReport(*db, tasks.table(), *cells, ro);
      if (!report) return ReportError(report.error());
      fmt::print("{}", reports::ToMarkdown(*report));
    }
    return summary->failed ? kExitRunsFailed : kExitOk;
  }

 private:
  // Registered agents, plugins and the one-off command join the built-ins for planning.
  Status AddExternalAgents() {
    auto registered = agents::LoadRegistrations(common_.agents_file);
    EH_TRY(registered);
    req_.external_agents = *registered;
    for (const auto& p : plugins_) {
      agents::ExternalAgentSpec spec;
      spec.kind = "plugin";
      spec.plugin = std::filesystem::absolute(p).lexically_normal().string();
      req_.external_agents.push_back(spec);
    }
    if (!agent_command_.empty()) {
      EH_TRY(CheckExternalAgentName("--agent-name", agent_name_));
      agents::ExternalAgentSpec spec;
      spec.name = agent_name_;
      spec.command = agent_command_;
      spec.description = "one-off --agent-command";
      req_.external_agents.push_back(spec);
      // A one-off agent is what the user wants to run unless they say otherwise.
      if (req_.agents.empty()) req_.agents = {agent_name_};
    }
    if (agent_timeout_) {
      for (auto& s : req_.external_agents) s.timeout_s = *agent_timeout_;
    }
    return {};
  }

  // An external agent's runs remember its files (agents::AgentFiles) as they were when the runs
  // were planned. A stored run whose agent's files changed since would be reused with results
  // of the old code: refused, naming the files, unless --rerun runs those runs again.
  Status CheckAgentFiles(db::Database& db, const std::vector<RunConfig>& runs,
                         const std::vector<int64_t>& ids) {
    std::error_code ec;
    const std::string cwd = std::filesystem::current_path(ec).string();
    std::map<std::string, nlohmann::json> files_of;                      // agent -> its files now
    std::map<std::string, std::pair<int, std::set<std::string>>> stale;  // agent -> runs, files
    int rerun = 0;
    for (size_t i = 0; i < runs.size(); ++i) {
      const RunConfig& r = runs[i];
      if (r.external_agent.is_null()) continue;
      if (!files_of.count(r.agent)) {
        EH_ASSIGN_OR_RETURN(const agents::ExternalAgentSpec spec,
                            agents::SpecFromSettings(r.agent, r.agent_version, r.external_agent));
        EH_ASSIGN_OR_RETURN(files_of[r.agent], agents::AgentFiles(spec, cwd));
      }
      const nlohmann::json& now = files_of[r.agent];
      EH_ASSIGN_OR_RETURN(const std::string stored_text, db.RunAgentFiles(ids[i]));
      const auto stored = nlohmann::json::parse(stored_text, nullptr, false);
      if (stored == now) continue;
      EH_ASSIGN_OR_RETURN(const db::RunRecord run, db.GetRun(ids[i]));
      EH_ASSIGN_OR_RETURN(const auto episodes, db.Episodes(ids[i]));
      const bool fresh = run.status == db::RunStatus::kPending && episodes.empty();
      if (!fresh && stored.is_object() && !stored.empty()) {
        if (!rerun_ || run.status == db::RunStatus::kRunning) {
          auto& [n, changed] = stale[r.agent];
          ++n;
          for (const auto& f : agents::ChangedFiles(stored, now)) changed.insert(f);
          continue;
        }
        EH_TRY(db.DiscardEpisodes(ids[i]));
        EH_TRY(db::RemoveJournal(common_.db_path, ids[i]));
        EH_TRY(db.FinishRun(ids[i], db::RunStatus::kPending, ""));
        ++rerun;
      }
      EH_TRY(db.SetRunAgentFiles(ids[i], now.dump()));
    }
    if (rerun > 0) {
      fmt::print(stderr, "evalharness: --rerun: {} stored run(s) of changed agents run again\n",
                 rerun);
    }
    if (stale.empty()) return {};
    std::vector<std::string> parts;
    for (const auto& [agent, what] : stale) {
      parts.push_back(fmt::format("'{}' ({} stored run(s); changed: {})", agent, what.first,
                                  fmt::join(what.second, ", ")));
    }
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("agent files changed since their runs were stored: {}; their results "
                            "would be the old code's. Register the agent again with a new "
                            "--version (old and new results then stay apart), or pass --rerun "
                            "to run those runs again",
                            fmt::join(parts, "; ")));
  }

  // The exportable plan (`--dry-run --format json`), which `run-cell --plan` reads.
  static nlohmann::json PlanJson(const Plan& plan) {
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& r : plan.runs) runs.push_back(ToJson(r));
    nlohmann::json skipped = nlohmann::json::array();
    for (const auto& s : plan.skipped) skipped.push_back({{"task", s.task}, {"reason", s.reason}});
    nlohmann::json agents = nlohmann::json::array();
    for (const auto& a : plan.agents) {
      agents.push_back(
          {{"agent", a.agent},
           {"family", a.family},
           {"role", a.role},
           {"left_out", a.left_out.empty() ? nlohmann::json() : nlohmann::json(a.left_out)}});
    }
    return {{"category", plan.category}, {"suite", plan.suite}, {"preset", plan.preset.name},
            {"agents", agents},          {"runs", runs},        {"skipped", skipped}};
  }

  int SubmitToSlurm(const Plan& plan) {
    SlurmSubmission s;
    s.db_path = common_.db_path;
    s.shard_dir = shard_dir_.empty() ? db::DefaultShardDir(common_.db_path) : shard_dir_;
    s.slurm_args = slurm_args_;
    s.array_max = array_max_;
    s.wait = wait_;
    s.progress_bar = isatty(STDERR_FILENO) != 0;
    s.job_name = "evalharness-" + plan.category;
    s.execute = execute_;
    return RunOnSlurm(plan.runs, PlanJson(plan).dump(2) + "\n", s);
  }

  int PrintPlan(const Plan& plan) {
    if (format_ == OutputFormat::kJson) {
      const nlohmann::json doc = PlanJson(plan);
      if (!out_.empty()) {
        if (auto st = WriteFileAtomically(out_, doc.dump(2) + "\n", 0644, FolderPolicy::kMustExist);
            !st) {
          return ReportError(st.error());
        }
      } else {
        fmt::print("{}\n", doc.dump(2));
      }
      return kExitOk;
    }
    TextTable t;
    t.header = {"index",      "agent",        "family", "task",       "seed",
                "distractor", "augmentation", "steps",  "eval_every", "eval_episodes"};
    // The family each agent stands for in this plan (the cell's table's, else its own).
    const auto family = [&](const std::string& agent) {
      for (const auto& a : plan.agents) {
        if (a.agent == agent) return Printable(a.family);
      }
      return std::string();
    };
    // The render setting only means something for tasks MuJoCo draws: no column for a plan of
    // arcade games, "—" for such rows in a mixed plan.
    const bool any_mujoco = std::any_of(plan.runs.begin(), plan.runs.end(), [](const RunConfig& r) {
      return suites::RendersWithMujoco(r.task);
    });
    if (any_mujoco) t.header.emplace_back("render");
    for (size_t i = 0; i < plan.runs.size(); ++i) {
      const auto& r = plan.runs[i];
      t.rows.push_back({std::to_string(i), r.agent, family(r.agent), r.task, std::to_string(r.seed),
                        categories::ToString(r.pipeline.distractor),
                        categories::ToString(r.pipeline.augmentation),
                        std::to_string(r.budget_steps), std::to_string(r.eval_every),
                        std::to_string(r.eval_episodes)});
      if (any_mujoco) {
        t.rows.back().push_back(suites::RendersWithMujoco(r.task) ? r.env.render.name : "—");
      }
    }
    if (!out_.empty()) {
      if (auto st = WriteFileAtomically(out_, FormatAligned(t), 0644, FolderPolicy::kMustExist);
          !st)
        return ReportError(st.error());
    } else {
      fmt::print("{}", FormatAligned(t));
    }
    return kExitOk;
  }

  const CommonOptions& common_;
  PlanRequest req_;
  CLI::Option* threads_opt_ = nullptr;
  std::string agent_config_;
  int workers_ = 2;
  double progress_every_s_ = 30;  // --progress-every
  bool dry_run_ = false;
  bool no_report_ = false;
  bool rerun_ = false;  // --rerun
  bool no_ramping_ = false;
  OutputFormat format_ = OutputFormat::kTable;
  std::string out_;
  std::string agent_command_;
  std::string agent_name_ = "external";
  std::optional<double> agent_timeout_;
  std::vector<std::string> plugins_;
  CLI::Option* workers_opt_ = nullptr;
  Backend backend_ = Backend::kLocal;
  std::string slurm_args_;
  int array_max_ = 0;
  bool wait_ = false;
  ExecuteOptions execute_;  ///< --checkpoint-every, --keep-checkpoints
  std::string shard_dir_;
};

}  // namespace

std::unique_ptr<Command> MakeRunCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<RunCommand>(app, common);
}

}  // namespace eh::harness
