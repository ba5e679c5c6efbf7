#include "harness/slurm/slurm.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/files.h"
#include "common/process.h"
#include "harness/run/runner.h"
#include "results_db/database.h"

namespace eh::harness::slurm {
namespace {

// Parses a non-negative decimal integer filling the whole of `s`.
bool ParseIndex(const std::string& s, int64_t* out) {
  if (s.empty() || s.size() > 18) return false;
  int64_t v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *out = v;
  return true;
}

}  // namespace

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (const char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

Result<std::vector<std::string>> SplitArgs(const std::string& text) {
  std::vector<std::string> words;
  std::string word;
  bool in_word = false;
  enum { kPlain, kSingle, kDouble } mode = kPlain;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (mode == kSingle) {
      if (c == '\'') {
        mode = kPlain;
      } else {
        word += c;
      }
      continue;
    }
    if (mode == kDouble) {
      if (c == '"') {
        mode = kPlain;
      } else if (c == '\\' && i + 1 < text.size() &&
                 std::strchr("\"\\$`", text[i + 1]) != nullptr) {
        word += text[++i];
      } else {
        word += c;
      }
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\n') {
      if (in_word) words.push_back(word);
      word.clear();
      in_word = false;
    } else if (c == '\'') {
      mode = kSingle;
      in_word = true;
    } else if (c == '"') {
      mode = kDouble;
      in_word = true;
    } else if (c == '\\') {
      if (i + 1 >= text.size()) {
        return Fail(ErrorCode::kInvalidArgument, "--slurm-args ends with a lone backslash");
      }
      word += text[++i];
      in_word = true;
    } else {
      word += c;
      in_word = true;
    }
  }
  if (mode != kPlain) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("--slurm-args has an unclosed {} quote: {}",
                            mode == kSingle ? "single" : "double", text));
  }
  if (in_word) words.push_back(word);
  return words;
}

std::string ArraySpec(std::vector<int64_t> indices, int max_running) {
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  std::string out;
  for (size_t i = 0; i < indices.size();) {
    size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += j == i ? std::to_string(indices[i]) : fmt::format("{}-{}", indices[i], indices[j]);
    i = j + 1;
  }
  if (max_running > 0) out += fmt::format("%{}", max_running);
  return out;
}

Result<std::vector<int64_t>> ParseArraySpec(const std::string& spec_in) {
  std::string spec = spec_in;
  if (!spec.empty() && spec.front() == '[' && spec.back() == ']') {
    spec = spec.substr(1, spec.size() - 2);
  } else if (!spec.empty() && spec.front() == '[') {
    spec = spec.substr(1);  // "[5-9%2]" keeps its bracket after the throttle is cut below
  }
  if (const auto pct = spec.find('%'); pct != std::string::npos) spec = spec.substr(0, pct);
  if (!spec.empty() && spec.back() == ']') spec.pop_back();
  auto bad = [&] {
    return Fail(ErrorCode::kScheduler, fmt::format("not a job array index list: '{}'", spec_in));
  };
  std::vector<int64_t> out;
  std::stringstream parts(spec);
  std::string part;
  while (std::getline(parts, part, ',')) {
    int64_t step = 1;
    if (const auto colon = part.find(':'); colon != std::string::npos) {
      if (!ParseIndex(part.substr(colon + 1), &step) || step == 0) return bad();
      part = part.substr(0, colon);
    }
    int64_t lo = 0;
    int64_t hi = 0;
    if (const auto dash = part.find('-'); dash != std::string::npos) {
      if (!ParseIndex(part.substr(0, dash), &lo) || !ParseIndex(part.substr(dash + 1), &hi) ||
          hi < lo || hi - lo > 10000000) {
        return bad();
      }
    } else {
      if (!ParseIndex(part, &lo)) return bad();
      hi = lo;
    }
    for (int64_t v = lo; v <= hi; v += step) out.push_back(v);
  }
  if (out.empty()) return bad();
  return out;
}

std::string JobScript(const JobScriptSpec& spec) {
  std::string s;
  s += "#!/bin/sh\n";
  s += "# Written by `evalharness run --backend slurm`: array task N executes run N of the plan\n";
  s += "# into its own shard database. Every path below is one single-quoted argument.\n";
  s += "set -eu\n";
  s += "if [ -z \"${SLURM_ARRAY_TASK_ID:-}\" ]; then\n";
  s +=
      "  echo 'evalharness job script: SLURM_ARRAY_TASK_ID is not set (submit with --array)' >&2\n";
  s += "  exit 2\n";
  s += "fi\n";
  s += "exec " + ShellQuote(spec.binary) + " run-cell --plan " + ShellQuote(spec.plan_path) +
       " --index \"$SLURM_ARRAY_TASK_ID\" --shard-dir " + ShellQuote(spec.shard_dir) +
       " --stale-after 0 --quiet";
  for (const std::string& a : CheckpointArgs(spec.execute)) s += " " + ShellQuote(a);
  s += "\n";
  return s;
}

std::string EscapeFilenamePattern(const std::string& path) {
  std::string out;
  for (const char c : path) {
    out += c;
    if (c == '%') out += '%';
  }
  return out;
}

std::vector<std::string> SbatchArgv(const SubmitRequest& r) {
  std::vector<std::string> argv = {"sbatch", "--parsable", "--array=" + r.array};
  if (!r.job_name.empty()) argv.push_back("--job-name=" + r.job_name);
  if (!r.output_pattern.empty()) argv.push_back("--output=" + r.output_pattern);
  argv.push_back(fmt::format("--cpus-per-task={}", std::max(1, r.cpus_per_task)));
  // SIGTERM two minutes before the time limit: run-cell then stops at an episode boundary, a
  // learner after a checkpoint, and the resubmitted task continues from it (preemption sends
  // SIGTERM too). A user's own --signal comes later and wins.
  argv.push_back(fmt::format("--signal=TERM@{}", kStopWarningSeconds));
  argv.insert(argv.end(), r.user_args.begin(), r.user_args.end());
  argv.push_back(r.script_path);
  return argv;
}

Result<std::string> ParseSbatchOutput(const std::string& out) {
  // --parsable prints "id" or "id;cluster"; warnings may come on lines before it.
  std::stringstream lines(out);
  std::string line;
  std::string last;
  while (std::getline(lines, line)) {
    if (!line.empty()) last = line;
  }
  const std::string id = last.substr(0, last.find(';'));
  int64_t v = 0;
  if (!ParseIndex(id, &v)) {
    return Fail(ErrorCode::kScheduler, fmt::format("sbatch printed no job id (output: '{}')", out));
  }
  return id;
}

TaskPhase PhaseOf(const std::string& state) {
  static const std::set<std::string> kPending = {"PENDING",     "REQUEUED",  "REQUEUE_HOLD",
                                                 "REQUEUE_FED", "SUSPENDED", "RESV_DEL_HOLD",
                                                 "STOPPED"};
  static const std::set<std::string> kEnded = {
      "COMPLETED", "FAILED",        "TIMEOUT",  "CANCELLED",    "NODE_FAIL", "PREEMPTED",
      "BOOT_FAIL", "OUT_OF_MEMORY", "DEADLINE", "SPECIAL_EXIT", "REVOKED"};
  // squeue may add a "+" or " by <uid>" ("CANCELLED by 0"): the first word is the state.
  std::string s = state.substr(0, state.find_first_of(" +"));
  if (kPending.count(s)) return TaskPhase::kPending;
  if (kEnded.count(s)) return TaskPhase::kEnded;
  return TaskPhase::kRunning;
}

Result<std::map<int64_t, TaskState>> ParseSqueue(const std::string& out,
                                                 const std::string& job_id) {
  std::map<int64_t, TaskState> tasks;
  std::stringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto a = line.find('|');
    const auto b = a == std::string::npos ? a : line.find('|', a + 1);
    if (b == std::string::npos) {
      return Fail(ErrorCode::kScheduler, fmt::format("unexpected squeue line: '{}'", line));
    }
    auto trim = [](std::string s) {
      const auto first = s.find_first_not_of(" \t\r");
      const auto last = s.find_last_not_of(" \t\r");
      return first == std::string::npos ? std::string() : s.substr(first, last - first + 1);
    };
    const std::string job = trim(line.substr(0, a));
    const std::string ids = trim(line.substr(a + 1, b - a - 1));
    const std::string state = trim(line.substr(b + 1));
    if (job != job_id) continue;
    auto indices = ParseArraySpec(ids);
    if (!indices) {
      return Fail(ErrorCode::kScheduler, fmt::format("unexpected squeue line: '{}'", line));
    }
    for (const int64_t i : *indices) tasks[i] = TaskState{i, state, PhaseOf(state)};
  }
  return tasks;
}

Result<ProgramOutput> RunProgram(const std::vector<std::string>& argv, double timeout_s) {
  if (argv.empty()) return Fail(ErrorCode::kInternal, "RunProgram without a program");
  ChildSpec spec;
  spec.argv = argv;
  spec.search_path = true;
  spec.stdin_from = ChildInput::kNull;
  spec.stdout_to = ChildOutput::kCapture;
  spec.stderr_to = ChildOutput::kCapture;
  auto r = RunToCompletion(spec, std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
  if (!r && r.error().code == ErrorCode::kInternal) {
    return Fail(ErrorCode::kScheduler, "cannot create a temporary file for program output");
  }
  if (!r) {
    return Fail(
        ErrorCode::kScheduler,
        fmt::format(
            "cannot run '{}': {}{}", argv[0], r.error().message,
            r.error().code == ErrorCode::kNotFound ? " (is Slurm installed, and on $PATH?)" : ""));
  }
  if (r->timed_out) {
    return Fail(
        ErrorCode::kScheduler,
        fmt::format("'{}' did not answer within {:.0f} s (is slurmctld up?)", argv[0], timeout_s));
  }
  // A program that exits 127 is a shell's "command not found" (env, or a wrapper script).
  if (r->exit_code == 127) {
    return Fail(ErrorCode::kScheduler,
                fmt::format("cannot run '{}' (is Slurm installed, and on $PATH?)", argv[0]));
  }
  ProgramOutput po;
  po.exit_code = r->exit_code;
  po.out = std::move(r->out);
  po.err = std::move(r->err);
  return po;
}

Result<std::string> Submit(const SubmitRequest& request) {
  auto r = RunProgram(SbatchArgv(request), 120);
  EH_TRY(r);
  if (r->exit_code != 0) {
    std::string why = r->err.empty() ? r->out : r->err;
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    return Fail(ErrorCode::kScheduler,
                fmt::format("sbatch refused the job array (exit {}): {}", r->exit_code, why));
  }
  return ParseSbatchOutput(r->out);
}

Result<std::map<int64_t, TaskState>> QueryArray(const std::string& job_id) {
  auto r = RunProgram(
      {"squeue", "--noheader", "--array", "--states=all", "--jobs=" + job_id, "--format=%F|%K|%T"},
      120);
  EH_TRY(r);
  if (r->exit_code != 0) {
    // A job Slurm has purged is "Invalid job id": every task of it has ended.
    if (r->err.find("Invalid job id") != std::string::npos) return std::map<int64_t, TaskState>{};
    return Fail(ErrorCode::kScheduler,
                fmt::format("squeue failed (exit {}): {}", r->exit_code, r->err));
  }
  return ParseSqueue(r->out, job_id);
}

Status WriteJobRecord(const JobRecord& rec) {
  const nlohmann::json j = {{"job_id", rec.job_id},       {"plan", rec.plan_path},
                            {"shard_dir", rec.shard_dir}, {"indices", rec.indices},
                            {"log_dir", rec.log_dir},     {"submitted_at", rec.submitted_at}};
  const std::string path = rec.shard_dir + "/job-" + rec.job_id + ".json";
  return WriteFileAtomically(path, j.dump(2) + "\n");
}

Result<JobRecord> ReadJobRecord(const std::string& shard_dir, const std::string& job_id) {
  const std::string path = shard_dir + "/job-" + job_id + ".json";
  std::ifstream in(path);
  if (!in) {
    return Fail(ErrorCode::kNotFound,
                fmt::format("no record of Slurm job {} at '{}' (submitted with another "
                            "--shard-dir or --db?)",
                            job_id, path));
  }
  const auto j = nlohmann::json::parse(in, nullptr, false);
  try {
    JobRecord rec;
    rec.job_id = j.at("job_id").get<std::string>();
    rec.plan_path = j.at("plan").get<std::string>();
    rec.shard_dir = j.at("shard_dir").get<std::string>();
    rec.indices = j.at("indices").get<std::vector<int64_t>>();
    rec.log_dir = j.at("log_dir").get<std::string>();
    rec.submitted_at = j.at("submitted_at").get<double>();
    return rec;
  } catch (const std::exception& e) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("'{}' is not a job record: {}", path, e.what()));
  }
}

std::string ShardPath(const std::string& shard_dir, const RunConfig& config) {
  const db::RunSpec spec = ToRunSpec(config);
  return fmt::format("{}/run-{}-s{}.db", shard_dir, db::ConfigHash(spec.config_json), spec.seed);
}

std::string LogPattern(const std::string& log_dir) {
  return EscapeFilenamePattern(log_dir) + "/task-%A_%a.out";
}

std::string TaskLogPath(const std::string& log_dir, const std::string& job_id, int64_t index) {
  return fmt::format("{}/task-{}_{}.out", log_dir, job_id, index);
}

Result<std::vector<RunConfig>> LoadPlanFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Fail(ErrorCode::kNotFound, "cannot read plan '" + path + "'");
  const auto doc = nlohmann::json::parse(in, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("runs") ||
      !doc.at("runs").is_array()) {
    return Fail(ErrorCode::kInvalidArgument, path + ": not a plan (no 'runs' list)");
  }
  std::vector<RunConfig> out;
  for (const auto& r : doc.at("runs")) {
    auto c = RunConfigFromJson(r);
    if (!c) return tl::unexpected(WithContext(c.error(), path));
    out.push_back(std::move(*c));
  }
  return out;
}

db::RunKey KeyOfConfig(const RunConfig& config) {
  const db::RunSpec spec = ToRunSpec(config);
  return db::RunKey{db::ConfigHash(spec.config_json), spec.seed};
}

const char* ToString(RunStanding s) { return kRunStandingNames.ToString(s); }

ClassifiedRun ClassifyStoredRun(const db::SightedRun* stored, double now, double stale_after_s) {
  ClassifiedRun c;
  const db::RunRecord* run = stored ? &stored->run : nullptr;
  if (!run) {
    c.state = RunStanding::kPending;
    c.detail = "not started";
  } else if (run->status == db::RunStatus::kDone) {
    c.state = RunStanding::kDone;
    c.detail = stored->where;
  } else if (run->status == db::RunStatus::kFailed) {
    c.state = RunStanding::kFailed;
    c.detail = run->error;
  } else if (run->status == db::RunStatus::kRunning && now - run->heartbeat <= stale_after_s &&
             OwnerAlive(run->host, run->pid)) {
    // OwnerAlive answers for this host only (a killed task here is seen at once); on other
    // hosts the heartbeat decides.
    c.state = RunStanding::kRunning;
    c.detail = fmt::format("on {} pid {}", run->host, run->pid);
  } else {
    c.state = RunStanding::kPending;
    // A pending run with an error was stopped part way and left resumable ("interrupted: ..."
    // by a signal or a failed write); one still marked running has lost its owner.
    if (run->status == db::RunStatus::kRunning) {
      c.detail = "interrupted (no heartbeat)";
    } else {
      c.detail = run->error.empty() ? "pending" : run->error;
    }
  }
  return c;
}

std::vector<ClassifiedRun> ClassifyRuns(const std::vector<RunConfig>& plan,
                                        const std::vector<int64_t>& indices,
                                        const std::map<db::RunKey, db::SightedRun>& states,
                                        const std::map<int64_t, TaskState>* tasks, double now,
                                        double stale_after_s) {
  std::vector<ClassifiedRun> out;
  for (const int64_t i : indices) {
    ClassifiedRun c;
    c.index = i;
    if (i < 0 || static_cast<size_t>(i) >= plan.size()) {
      c.state = RunStanding::kFailed;
      c.detail = fmt::format("index {} is outside the plan's {} runs", i, plan.size());
      out.push_back(c);
      continue;
    }
    const auto it = states.find(KeyOfConfig(plan[static_cast<size_t>(i)]));
    const db::RunRecord* run = it == states.end() ? nullptr : &it->second.run;
    if (run && run->status == db::RunStatus::kDone) {
      c.state = RunStanding::kDone;
      c.detail = it->second.where;
    } else if (tasks) {
      const auto t = tasks->find(i);
      if (t != tasks->end() && t->second.phase == TaskPhase::kPending) {
        c.state = RunStanding::kPending;
        c.detail = t->second.state;
      } else if (t != tasks->end() && t->second.phase == TaskPhase::kRunning) {
        c.state = RunStanding::kRunning;
        c.detail = t->second.state;
      } else {
        c.state = RunStanding::kFailed;
        const std::string slurm_state =
            t == tasks->end() ? "ended (no longer listed by Slurm)" : "ended " + t->second.state;
        c.detail = run && run->status == db::RunStatus::kFailed
                       ? slurm_state + ": " + run->error
                       : slurm_state + " before its run was done";
      }
    } else {
      const ClassifiedRun stored =
          ClassifyStoredRun(it == states.end() ? nullptr : &it->second, now, stale_after_s);
      c.state = stored.state;
      c.detail = stored.detail;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace eh::harness::slurm
