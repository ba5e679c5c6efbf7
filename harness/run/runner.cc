#include "harness/run/runner.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "agents/external/external_agent.h"
#include "categories/tasks.h"
#include "harness/run/seeds.h"
#include "results_db/episode_journal.h"
#include "suites/external/task_registrations.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

using Clock = std::chrono::steady_clock;

// How often a run's journaled episodes are stored in one transaction (and at most how many
// wait): readers of the database see a live run at most this far behind.
constexpr auto kStoreEvery = std::chrono::milliseconds(200);
constexpr size_t kStoreBatch = 8192;

Status CheckAction(const suites::ActionSpec& spec, const suites::Action& a) {
  if (spec.type == categories::ActionType::kDiscrete) {
    if (a.discrete < 0 || a.discrete >= spec.num_actions) {
      return Fail(ErrorCode::kAgent,
                  fmt::format("discrete action {} outside [0, {})", a.discrete, spec.num_actions));
    }
    return {};
  }
  if (a.continuous.size() != static_cast<size_t>(spec.dim)) {
    return Fail(ErrorCode::kAgent, fmt::format("action has {} values, the task takes {}",
                                               a.continuous.size(), spec.dim));
  }
  for (size_t i = 0; i < a.continuous.size(); ++i) {
    const double x = a.continuous[i];
    if (!std::isfinite(x)) {
      return Fail(ErrorCode::kAgent, fmt::format("action[{}] is not finite ({})", i, x));
    }
    constexpr double kSlack = 1e-6;
    if (x < spec.low[i] - kSlack || x > spec.high[i] + kSlack) {
      return Fail(ErrorCode::kAgent,
                  fmt::format("action[{}] = {} outside [{}, {}]", i, x, spec.low[i], spec.high[i]));
    }
  }
  return {};
}

// Refreshes the run's heartbeat from its own connection while an episode is in flight, so a
// long episode does not look like a dead owner to a process on another host.
class HeartbeatThread {
 public:
  HeartbeatThread(const std::string& db_path, const db::RunLease& lease) {
    thread_ = std::thread([this, db_path, lease] {
      auto db = db::Database::Open(db_path);
      std::unique_lock<std::mutex> lock(mu_);
      while (!stop_) {
        if (cv_.wait_for(lock, std::chrono::seconds(5), [this] { return stop_; })) break;
        // A missed beat only risks an early takeover; a refused one means it happened, and
        // the main thread's next write stops the run.
        if (db) (void)db->Heartbeat(lease);
      }
    });
  }
  ~HeartbeatThread() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  HeartbeatThread(const HeartbeatThread&) = delete;
  HeartbeatThread& operator=(const HeartbeatThread&) = delete;

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace

namespace {

namespace fs = std::filesystem;

}  // namespace

Result<EpisodeResult> PlayEpisode(suites::Environment& env, agents::Agent& agent, agents::Mode mode,
                                  uint64_t env_seed, uint64_t agent_seed,
                                  const std::function<void()>& on_step) {
  const auto start = Clock::now();
  suites::TimeStep current, next;
  suites::Action action;
  EH_TRY(env.Reset(env_seed, &current));
  EH_TRY(agent.BeginEpisode(agent_seed, mode));
  EpisodeResult r;
  while (!current.last()) {
    EH_TRY(agent.Act(current.observation, mode, &action));
    EH_TRY(CheckAction(env.spec().action, action));
    EH_TRY(env.Step(action, &next));
    if (on_step) on_step();
    if (mode == agents::Mode::kExplore) {
      const agents::Transition t{current.observation, action,      next.reward,
                                 next.discount,       next.last(), next.observation};
      EH_TRY(agent.Observe(t));
    }
    r.episode_return += next.reward;
    r.length += next.env_steps;
    std::swap(current, next);
  }
  EH_TRY(agent.EndEpisode());
  r.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

namespace {

// Results of the steps of a run that run user-facing code (environment, agent). The outer error
// is the database's, returned as it is; the inner one is the run's own failure, which fails the
// run, not the process, and is stored with it.
using RunStep = Result<Status>;

// The run failed with `e` (see RunStep).
RunStep RunFault(Error e) { return RunStep(tl::in_place, tl::unexpected<Error>(std::move(e))); }

// The step succeeded (see RunStep).
RunStep RunOk() { return RunStep(tl::in_place); }

// What one execution of a claimed run holds while it plays. Finished episodes go to the run's
// journal at once (one write(2) each) and to the database in one transaction every
// kStoreEvery: a transaction costs more than a short episode. A database in memory has no
// journal and gets a transaction per episode.
struct RunInProgress {
  RunInProgress(db::Database& database, const std::string& path, const db::RunLease& claimed,
                std::string* failed, const ExecuteOptions& execute)
      : db(database),
        db_path(path),
        lease(claimed),
        run_id(claimed.run_id),
        failure(failed),
        options(execute) {}

  db::Database& db;
  const std::string& db_path;
  db::RunLease lease;  ///< every write to the run goes under it (db::RunLease)
  int64_t run_id;
  std::string* failure;
  const ExecuteOptions& options;
  FaultPlan faults = FaultPlan::FromEnvironment();
  std::string run_key;  ///< AgentContext::run_key
  std::optional<db::EpisodeJournal> journal;
  std::vector<db::EpisodeRecord> pending;  // journaled, not yet in the database
  Clock::time_point last_store = Clock::now();
  bool loss_log_failed = false;  ///< the loss log's first write failure is already a warning
  int stopped_by = 0;            ///< the signal the run stopped at an episode boundary for
};

// Stores the pending episodes in one transaction.
Status StorePending(RunInProgress& st) {
  if (st.pending.empty()) return {};
  if (const int err = st.faults.WriteFault(FaultPoint::kDatabaseStore)) {
    return Fail(ErrorCode::kDatabase,
                fmt::format("storing {} episode(s) of run {}: {}", st.pending.size(), st.run_id,
                            FaultPlan::Injected(err)));
  }
  if (auto s = st.db.AppendEpisodes(st.lease, st.pending); !s) return s;
  st.pending.clear();
  st.last_store = Clock::now();
  return {};
}

// Leaves the run pending for its next owner, its error saying why it stopped (after
// db::kInterruptedPrefix).
Status LeavePending(RunInProgress& st, const std::string& why) {
  return st.db.FinishRun(st.lease, db::RunStatus::kPending,
                         fmt::format("{}{}", db::kInterruptedPrefix, why));
}

// Marks the run failed with `e`, after storing the episodes it finished.
Result<RunOutcome> FailRun(RunInProgress& st, const Error& e) {
  const std::atomic<int>* stop = st.options.stop_signal;
  if (stop && stop->load() != 0) {
    // A failure while this worker is being stopped is the stop's doing: a preempted Slurm job's
    // SIGTERM reaches every process of the step, so an external agent or environment dies of
    // it mid-episode. That episode is lost; the run stays resumable, never failed.
    EH_TRY(StorePending(st));
    st.journal.reset();
    EH_TRY(db::RemoveJournal(st.db_path, st.run_id));
    EH_TRY(LeavePending(st, fmt::format("stopped by signal {} mid-episode ({}: {}); rerun to "
                                        "resume",
                                        stop->load(), ErrorCodeName(e.code), e.message)));
    return RunOutcome::kInterrupted;
  }
  *st.failure = fmt::format("{}: {}", ErrorCodeName(e.code), e.message);
  EH_TRY(StorePending(st));
  EH_TRY(st.db.FinishRun(st.lease, db::RunStatus::kFailed, *st.failure));
  st.journal.reset();
  (void)db::RemoveJournal(st.db_path, st.run_id);  // its episodes are stored
  return RunOutcome::kFailed;
}

// The run's agent, refused when this build has another version than the run was planned with.
Result<agents::AgentInfo> ResolveRunAgent(const RunConfig& config) {
  auto resolved = ResolveAgent(config);
  EH_TRY(resolved);
  if (resolved->version != config.agent_version) {
    return Fail(ErrorCode::kUnavailable,
                fmt::format("run was planned with {} version {}, this build has {}", config.agent,
                            config.agent_version, resolved->version));
  }
  return resolved;
}

// The run's environment, and one for evaluation only when evaluation plays other distractor
// clips (null otherwise). Registered tasks carry their command in the run's settings: no
// registrations file here.
struct RunEnvironments {
  std::unique_ptr<suites::Environment> train, eval;
};

// Makes the run's environments (see RunEnvironments); sets the environment's pipeline first.
Result<RunEnvironments> MakeEnvironments(RunConfig& config) {
  config.env.pipeline = config.pipeline;
  RunEnvironments envs;
  auto env = suites::MakeEnvironmentFromSettings(config.task, config.external_env, config.env);
  EH_TRY(env);
  envs.train = std::move(*env);
  if (config.pipeline.distractor == categories::Distractor::kNaturalVideo &&
      !config.eval_videos_dir.empty()) {
    suites::EnvOptions eval_options = config.env;
    eval_options.distractor.videos_dir = config.eval_videos_dir;
    auto made = suites::MakeEnvironmentFromSettings(config.task, config.external_env, eval_options);
    EH_TRY(made);
    envs.eval = std::move(*made);
  }
  return envs;
}

// What the run's agent is made with.
agents::AgentContext AgentContextOf(const RunConfig& config, const suites::Environment& env,
                                    int64_t run_id, const std::string& run_key) {
  agents::AgentContext ctx;
  ctx.env = env.spec();
  ctx.augmentation = config.pipeline.augmentation;
  ctx.seed = DeriveSeed(config.seed, SeedStream::kAgentInit, 0);
  ctx.budget_steps = config.budget_steps;
  ctx.threads = config.threads;
  ctx.device = config.device;
  ctx.config = config.agent_config;
  ctx.run_id = run_id;
  ctx.run_key = run_key;
  return ctx;
}

// The run's agent, where it checkpoints (null otherwise).
agents::Checkpointing* CheckpointingOf(agents::Agent& agent) {
  auto* c = dynamic_cast<agents::Checkpointing*>(&agent);
  return c && c->WantsCheckpoints() ? c : nullptr;
}

// Restores `agent` from the run's newest checkpoint and deletes the episodes stored after it.
// True if it resumed. A checkpoint that cannot be restored (missing, truncated, damaged, of
// another run) is dropped with a warning stored in the run, and `*agent` is remade by `remake`
// (a failed restore may have left it half loaded); an agent that cannot restore at all
// (kUnavailable) starts over without a warning here. `*warned` says whether it stored one.
Result<bool> ResumeFromCheckpoint(
    RunInProgress& st, const std::vector<db::EpisodeRecord>& stored,
    std::unique_ptr<agents::Agent>* agent,
    const std::function<Result<std::unique_ptr<agents::Agent>>()>& remake, bool* warned) {
  agents::Checkpointing* checkpointing = CheckpointingOf(**agent);
  if (!checkpointing) return false;
  auto latest = st.db.LatestCheckpoint(st.run_id);
  EH_TRY(latest);
  if (!*latest || (*latest)->train_episodes < 0) return false;
  const db::CheckpointRecord& cp = **latest;
  int64_t train = 0, eval = 0;
  for (const auto& e : stored) (e.phase == db::Phase::kTrain ? train : eval)++;
  Status restored = Fail(ErrorCode::kInvalidArgument,
                         fmt::format("it follows {} training and {} evaluation episodes, the "
                                     "database holds {} and {}",
                                     cp.train_episodes, cp.eval_episodes, train, eval));
  // The checkpoint is read from where the layout puts it: the row's path is informative
  // only, since a database is a file anyone may have edited.
  const std::string path = db::CheckpointPath(st.db_path, st.run_id, cp.env_steps);
  if (cp.train_episodes <= train && cp.eval_episodes <= eval) {
    restored = checkpointing->Restore(path);
  }
  if (restored) {
    EH_TRY(st.db.TruncateEpisodes(st.lease, cp.train_episodes, cp.eval_episodes));
    return true;
  }
  if (restored.error().code != ErrorCode::kUnavailable) {
    EH_TRY(st.db.AddRunWarning(
        st.lease, fmt::format("checkpoint at {} steps not restored ({}); the run started over",
                              cp.env_steps, restored.error().message)));
    *warned = true;
  }
  EH_TRY(st.db.DropCheckpoints(st.lease));
  (void)db::RemoveOwned(st.db_path, path);  // a leftover only costs disk
  auto fresh = remake();
  if (!fresh) return tl::unexpected(fresh.error());
  *agent = std::move(*fresh);
  return false;
}

// The stored episodes the run continues after, with the run's journal opened. An agent that
// is not resumable at an episode boundary continues after its newest checkpoint (the episodes
// stored after it are deleted); without one it starts over: its learned state died with the
// last process. The outer error is the database's; the inner one the run's (a failed remake).
Result<Result<std::vector<db::EpisodeRecord>>> PrepareStore(
    RunInProgress& st, std::unique_ptr<agents::Agent>* agent,
    const std::function<Result<std::unique_ptr<agents::Agent>>()>& remake) {
  using Inner = Result<std::vector<db::EpisodeRecord>>;
  auto stored = st.db.Episodes(st.run_id);
  EH_TRY(stored);
  if (!stored->empty() && !(*agent)->ResumableAtEpisodeBoundary()) {
    bool warned = false;
    auto resumed = ResumeFromCheckpoint(st, *stored, agent, remake, &warned);
    if (!resumed && resumed.error().code != ErrorCode::kDatabase) {
      return Inner(tl::unexpected(resumed.error()));
    }
    EH_TRY(resumed);
    if (*resumed) {
      stored = st.db.Episodes(st.run_id);
      EH_TRY(stored);
    } else {
      // Starting over replaces what the last attempt stored: said with the run, so a report
      // reader knows why its episodes were played twice.
      if (!warned) {
        EH_TRY(st.db.AddRunWarning(
            st.lease, fmt::format("restarted from its first episode, replacing {} stored "
                                  "episode(s) ({} training steps): the agent resumes only from "
                                  "a checkpoint and had none to restore",
                                  stored->size(), TrainStepsOf(*stored))));
      }
      EH_TRY(st.db.DiscardEpisodes(st.lease));
      stored->clear();
    }
    EH_TRY(db::RemoveJournal(st.db_path, st.run_id));
  }
  if (!db::InMemoryDatabase(st.db_path)) {
    auto opened = db::EpisodeJournal::Open(st.db_path, st.run_id);
    EH_TRY(opened);
    st.journal.emplace(std::move(*opened));
  }
  return Inner(std::move(*stored));
}

// What plays the run's episodes. `checkpointing` is the agent, where it asked for checkpoints.
struct Players {
  agents::Agent& agent;
  suites::Environment& env;
  suites::Environment* eval_env;  // null: evaluation plays `env`
  agents::Checkpointing* checkpointing;
  agents::TrainingStats* stats;  // null: the agent reports no losses
};

// Appends the losses `p.stats` reports for the training episode `rec` to the run's loss log.
// A log that cannot be written costs the curve, not the run: the first failure is a warning.
void LogLosses(RunInProgress& st, const Players& p, const db::EpisodeRecord& rec) {
  if (!p.stats) return;
  nlohmann::json losses = p.stats->TakeTrainingStats();
  const std::string path = db::LossLogPath(st.db_path, st.run_id);
  if (losses.empty() || path.empty()) return;
  const std::string line =
      nlohmann::json{{"episode", rec.index}, {"env_steps", rec.env_steps}, {"losses", losses}}
          .dump() +
      '\n';
  // Folder and file are made without following links: a planted one must not be appended to.
  std::string why;
  if (const int err = st.faults.WriteFault(FaultPoint::kLossLogAppend)) {
    why = FaultPlan::Injected(err);
  } else if (auto made = db::MakeOwnedFolder(st.db_path, fs::path(path).parent_path()); !made) {
    why = made.error().message;
  } else if (const int fd = db::OpenForAppendNoFollow(path); fd < 0) {
    why = std::strerror(errno);
  } else {
    const ssize_t n = ::write(fd, line.data(), line.size());
    if (n != static_cast<ssize_t>(line.size())) why = n < 0 ? std::strerror(errno) : "short write";
    ::close(fd);
  }
  if (!why.empty() && !st.loss_log_failed) {
    st.loss_log_failed = true;
    (void)st.db.AddRunWarning(st.lease, "the loss log " + path + " could not be written: " + why);
  }
}

// Plays scheduled episode `ep` into `*rec` (counting train steps in `*train_steps`), journals
// it and stores the pending episodes when they are due.
RunStep PlayScheduled(RunInProgress& st, const RunConfig& config, const Players& p,
                      const ScheduledEpisode& ep, int64_t* train_steps, db::EpisodeRecord* rec) {
  const bool train = ep.phase == db::Phase::kTrain;
  const auto idx = static_cast<uint64_t>(ep.index);
  const uint64_t env_seed =
      DeriveSeed(config.seed, train ? SeedStream::kTrainEnv : SeedStream::kEvalEnv, idx);
  const uint64_t agent_seed =
      DeriveSeed(config.seed, train ? SeedStream::kTrainAgent : SeedStream::kEvalAgent, idx);
  suites::Environment& play_env = train || !p.eval_env ? p.env : *p.eval_env;
  const auto on_step = [&st, train] {
    if (!train && st.faults.Hit(FaultPoint::kEvalStep)) FaultPlan::Kill();
  };
  auto result = PlayEpisode(play_env, p.agent, train ? agents::Mode::kExplore : agents::Mode::kEval,
                            env_seed, agent_seed, on_step);
  if (!result) return RunFault(result.error());
  if (train) *train_steps += result->length;
  rec->phase = ep.phase;
  rec->index = ep.index;
  rec->eval_step = ep.eval_step;
  rec->env_steps = *train_steps;
  rec->episode_return = result->episode_return;
  rec->length = result->length;
  rec->wall_s = result->wall_s;
  if (auto s = db::CheckStorable(st.run_id, *rec); !s) return RunFault(s.error());
  st.pending.push_back(*rec);
  if (st.journal) {
    if (const int err = st.faults.WriteFault(FaultPoint::kJournalAppend)) {
      return Fail(ErrorCode::kWrite,
                  fmt::format("cannot append to episode journal {}: {}",
                              db::JournalPath(st.db_path, st.run_id), FaultPlan::Injected(err)));
    }
    EH_TRY(st.journal->Append(*rec));
  }
  if (train) LogLosses(st, p, *rec);
  if (!st.journal || st.pending.size() >= kStoreBatch ||
      Clock::now() - st.last_store >= kStoreEvery) {
    EH_TRY(StorePending(st));
  }
  return RunOk();
}

// Stores the pending episodes and asks the agent for a checkpoint at the schedule's position.
RunStep CheckpointHere(RunInProgress& st, const Players& p, const Schedule& schedule,
                       int64_t train_steps) {
  EH_TRY(StorePending(st));
  const CheckpointPoint at{train_steps, schedule.train_episodes(), schedule.eval_episodes()};
  if (auto s = SaveCheckpoint(st.db, st.db_path, st.lease, at, *p.checkpointing, &st.faults); !s) {
    // A lease lost (kBusy) is not the run's failure: the run is another process's now.
    if (s.error().code == ErrorCode::kBusy) return tl::unexpected(s.error());
    if (s.error().code != ErrorCode::kWrite) return RunFault(s.error());
    // A checkpoint that cannot be written (a full disk, most often) costs protection, not the
    // run: the previous checkpoint still covers it, and the next one is tried as scheduled.
    const std::string warning = fmt::format(
        "checkpoint at {} env steps not written ({}); the run goes on from its "
        "previous checkpoint's protection",
        at.env_steps, s.error().message);
    fmt::print(stderr, "evalharness: run {}: warning: {}\n", st.run_id, warning);
    EH_TRY(st.db.AddRunWarning(st.lease, warning));
  }
  return RunOk();
}

// Walks the schedule to its end, playing each episode. A checkpointing agent is asked for a
// checkpoint after each evaluation block this process played and after a training episode
// that ends checkpoint_every or more env steps after the last one, when no evaluation follows
// (a checkpoint at a step implies its episodes are in the database).
RunStep PlayRemaining(RunInProgress& st, const RunConfig& config, const Players& p,
                      Schedule& schedule, int64_t train_steps,
                      const std::function<void(const db::EpisodeRecord&)>& on_episode) {
  // eval_step of the evaluation block whose episodes this process played (-1: none pending);
  // a plain integer, as std::optional trips GCC 12's -Wmaybe-uninitialized here.
  int64_t block_played = -1;
  int64_t last_checkpoint = train_steps;
  const int64_t every = st.options.checkpoint_every;
  db::EpisodeRecord rec;
  rec.run_id = st.run_id;
  for (;;) {
    const std::optional<ScheduledEpisode>& next = schedule.next();
    const bool train_next = next && next->phase == db::Phase::kTrain;
    const bool block_over = block_played >= 0 && (!next || next->phase != db::Phase::kEval ||
                                                  next->eval_step != block_played);
    const bool step_due = every > 0 && train_next && train_steps - last_checkpoint >= every;
    // After the final block the run is done: its checkpoint is only written to be kept.
    const bool block_checkpoint = block_over && (next || st.options.keep_checkpoints);
    if (p.checkpointing && (block_checkpoint || step_due)) {
      auto saved = CheckpointHere(st, p, schedule, train_steps);
      EH_TRY(saved);
      if (!*saved) return saved;
      last_checkpoint = train_steps;
    }
    if (block_over) block_played = -1;
    if (!next) return RunOk();
    // Asked to stop (a preempted Slurm job's SIGTERM): at this episode boundary, a learner first
    // writes a checkpoint, so the resumed run loses nothing it learned. A learner stops before
    // a training episode only, where its checkpoints are always taken (an evaluation block in
    // progress is finished first: it is short).
    const std::atomic<int>* stop = st.options.stop_signal;
    if (stop && stop->load() != 0 && (train_next || !p.checkpointing)) {
      if (p.checkpointing && train_steps > last_checkpoint) {
        auto saved = CheckpointHere(st, p, schedule, train_steps);
        EH_TRY(saved);
        if (!*saved) return saved;
      }
      st.stopped_by = stop->load();
      return RunOk();
    }
    const ScheduledEpisode& ep = *next;
    auto played = PlayScheduled(st, config, p, ep, &train_steps, &rec);
    EH_TRY(played);
    if (!*played) return played;
    if (on_episode) on_episode(rec);
    if (ep.phase != db::Phase::kTrain) block_played = ep.eval_step;
    if (auto s = schedule.Advance(rec.length); !s) return RunFault(s.error());
  }
}

// What PlayRun ends with: nullopt when every episode is played, kFailed when the run failed
// (stored with the run while its agent and environments still exist).
using Played = Result<std::optional<RunOutcome>>;

// Fails the run with `e` (FailRun) as PlayRun returns it.
Played Failed(RunInProgress& st, const Error& e) {
  auto outcome = FailRun(st, e);
  EH_TRY(outcome);
  return *outcome;
}

// Makes the run's agent and environments, restores the agent where the run continues from a
// checkpoint, walks the schedule over the stored episodes once and plays the rest.
Played PlayRun(RunInProgress& st, RunConfig& config,
               const std::function<void(const db::EpisodeRecord&)>& on_episode) {
  auto info = ResolveRunAgent(config);
  if (!info) return Failed(st, info.error());
  auto envs = MakeEnvironments(config);
  if (!envs) return Failed(st, envs.error());
  agents::AgentContext context = AgentContextOf(config, *envs->train, st.run_id, st.run_key);
  if (!config.external_agent.is_null()) {
    // What an agent in another process writes goes to the run's log, kept beside the database
    // (made without following links); without its folder the run goes on, with a warning.
    const std::string log = db::AgentLogPath(st.db_path, st.run_id);
    if (auto made =
            log.empty() ? Status{} : db::MakeOwnedFolder(st.db_path, fs::path(log).parent_path());
        !made) {
      (void)st.db.AddRunWarning(st.lease,
                                "the agent's log could not be kept: " + made.error().message);
    } else {
      context.log_path = log;
    }
  }
  const auto make = [&info, &context] { return info->make(context); };
  auto agent = make();
  if (!agent) return Failed(st, agent.error());
  auto stored = PrepareStore(st, &*agent, make);
  EH_TRY(stored);
  if (!*stored) return Failed(st, stored->error());
  auto schedule = Schedule::Resume(config, **stored);
  if (!schedule) return Failed(st, schedule.error());
  const int64_t train_steps = TrainStepsOf(**stored);
  (*stored)->clear();
  (*stored)->shrink_to_fit();
  const Players players{**agent, *envs->train, envs->eval.get(), CheckpointingOf(**agent),
                        dynamic_cast<agents::TrainingStats*>(agent->get())};
  auto played = PlayRemaining(st, config, players, *schedule, train_steps, on_episode);
  EH_TRY(played);
  if (!*played) return Failed(st, played->error());
  return std::nullopt;
}

// A done run's checkpoints: deleted (rows and folder) unless they are to be kept, since nothing
// resumes a done run and a learner's checkpoint holds its replay buffer.
Status TidyCheckpoints(RunInProgress& st) {
  if (st.options.keep_checkpoints) return {};
  auto cps = st.db.Checkpoints(st.run_id);
  EH_TRY(cps);
  if (cps->empty()) return {};
  EH_TRY(st.db.DropCheckpoints(st.lease));
  // The run's whole folder goes (its files are named from the layout, never from the rows),
  // then `<db>.checkpoints` itself once no run has one (rmdir refuses a folder not empty).
  const std::string run_folder = db::RunCheckpointFolder(st.db_path, st.run_id);
  (void)db::RemoveOwned(st.db_path, run_folder);
  (void)::rmdir(fs::path(run_folder).parent_path().c_str());
  return {};
}

// The run could not go on for a reason outside it (its journal or the database could not be
// written: a full disk, an I/O error). Nothing is lost (what was played is in the journal or
// the database) and the run is left resumable: its row goes back to pending, saying why, when
// the database can still take that; the error is returned for the process's exit code.
// A refused write (kBusy: the run was claimed again while this process stalled) leaves
// everything to the new owner: the row, the journal, the checkpoints are its own now.
Result<RunOutcome> Interrupted(RunInProgress& st, const Error& e) {
  st.journal.reset();  // closed, kept: the next owner folds it in
  if (e.code != ErrorCode::kBusy) {
    (void)LeavePending(st, fmt::format("{}: {}", ErrorCodeName(e.code), e.message));
  }
  return tl::unexpected(e);
}

}  // namespace

int64_t TrainStepsOf(const std::vector<db::EpisodeRecord>& stored) {
  int64_t train_steps = 0;
  for (const auto& e : stored) {
    if (e.phase == db::Phase::kTrain) train_steps = std::max(train_steps, e.env_steps);
  }
  return train_steps;
}

std::string RunKeyOf(const db::RunRecord& run) {
  return fmt::format("{}:{}", run.config_hash, run.spec.seed);
}

Result<RestoredRun> RestoreRunFromCheckpoint(const std::string& db_path, int64_t run_id) {
  EH_ASSIGN_OR_RETURN(db::Database db, db::Database::Open(db_path, db::OpenMode::kReadOnly));
  EH_ASSIGN_OR_RETURN(const db::RunRecord run, db.GetRun(run_id));
  RestoredRun out;
  EH_ASSIGN_OR_RETURN(out.config, ConfigOfRun(run));
  EH_ASSIGN_OR_RETURN(const std::optional<db::CheckpointRecord> latest,
                      db.LatestCheckpoint(run_id));
  if (!latest) {
    return Fail(ErrorCode::kNotFound,
                fmt::format("run {} has no checkpoint (a done run's are deleted unless it ran "
                            "with --keep-checkpoints)",
                            run_id));
  }
  EH_ASSIGN_OR_RETURN(const agents::AgentInfo info, ResolveRunAgent(out.config));
  EH_ASSIGN_OR_RETURN(RunEnvironments envs, MakeEnvironments(out.config));
  const std::string run_key = RunKeyOf(run);
  EH_ASSIGN_OR_RETURN(out.agent,
                      info.make(AgentContextOf(out.config, *envs.train, run_id, run_key)));
  auto* checkpointing = CheckpointingOf(*out.agent);
  if (!checkpointing) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("agent {} of run {} does not restore checkpoints", out.config.agent, run_id));
  }
  // Read from where the layout puts it, as a resuming run does.
  EH_TRY(checkpointing->Restore(db::CheckpointPath(db_path, run_id, latest->env_steps)));
  out.env = std::move(envs.train);
  out.env_steps = latest->env_steps;
  return out;
}

Result<RunOutcome> ExecuteRun(const std::string& db_path, int64_t run_id, const WorkerIdentity& me,
                              const ExecuteOptions& options, std::string* failure,
                              const std::function<void(const db::EpisodeRecord&)>& on_episode) {
  auto db = db::Database::Open(db_path);
  EH_TRY(db);
  auto run = db->GetRun(run_id);
  EH_TRY(run);
  auto config = ConfigOfRun(*run);
  EH_TRY(config);
  auto claim = db->ClaimRun(run_id, me.host, me.pid, options.stale_after_s, OwnerAlive,
                            me.versions_json, config->threads);
  EH_TRY(claim);
  if (claim->outcome == db::ClaimOutcome::kDone) {
    // Its owner stored every episode before marking it done; a journal left is a leftover.
    (void)db::RemoveJournal(db_path, run_id);
    return RunOutcome::kAlreadyDone;
  }
  if (claim->outcome == db::ClaimOutcome::kBusy) return RunOutcome::kBusy;
  const db::RunLease& lease = claim->lease;

  HeartbeatThread heartbeat(db_path, lease);
  RunInProgress st(*db, db_path, lease, failure, options);
  st.run_key = RunKeyOf(*run);
  // A dead owner's last episodes may be in its journal only: they are stored before resuming.
  if (auto folded = db::FoldJournal(*db, db_path, lease); !folded) {
    if (folded.error().code != ErrorCode::kDatabase) return tl::unexpected(folded.error());
    *failure = fmt::format("{}: {}", ErrorCodeName(folded.error().code), folded.error().message);
    EH_TRY(db->FinishRun(lease, db::RunStatus::kFailed, *failure));
    return RunOutcome::kFailed;  // the damaged journal stays for the user to inspect
  }
  // Folded, the file goes: this owner journals into a new one, so a stalled earlier owner that
  // wakes and appends to the file it holds open writes into the old, unlinked one.
  EH_TRY(db::RemoveJournal(db_path, run_id));
  try {
    auto played = PlayRun(st, *config, on_episode);
    if (!played) return Interrupted(st, played.error());
    if (*played) return **played;
  } catch (const std::exception& e) {
    return FailRun(st, Error{ErrorCode::kInternal, std::string("exception: ") + e.what()});
  }
  if (auto stored = StorePending(st); !stored) return Interrupted(st, stored.error());
  if (st.stopped_by != 0) {
    // Every played episode is stored: the journal goes, the run waits for its next owner.
    st.journal.reset();
    EH_TRY(db::RemoveJournal(db_path, run_id));
    EH_TRY(LeavePending(st, fmt::format("stopped by signal {} at an episode boundary; rerun to "
                                        "resume",
                                        st.stopped_by)));
    return RunOutcome::kInterrupted;
  }
  EH_TRY(db->FinishRun(lease, db::RunStatus::kDone, ""));
  EH_TRY(TidyCheckpoints(st));
  st.journal.reset();
  EH_TRY(db::RemoveJournal(db_path, run_id));
  return RunOutcome::kCompleted;
}

}  // namespace eh::harness
