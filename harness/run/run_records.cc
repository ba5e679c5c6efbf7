// A run's rows and identity: registering it (RegisterRun), reading its settings back
// (ConfigOfRun), the agent it names (ResolveAgent) and whether its owner still lives.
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
#include "harness/run/runner.h"
#include "harness/run/seeds.h"
#include "results_db/episode_journal.h"
#include "suites/external/task_registrations.h"
#include "suites/registry.h"

namespace eh::harness {

Result<agents::AgentInfo> ResolveAgent(const RunConfig& config) {
  if (config.external_agent.is_null()) {
    auto a = agents::LookupAgent(config.agent);
    EH_TRY(a);
    return **a;
  }
  auto spec = agents::SpecFromSettings(config.agent, config.agent_version, config.external_agent);
  EH_TRY(spec);
  return agents::MakeExternalAgentInfo(*spec);
}

Result<int64_t> RegisterRun(db::Database& db, const RunConfig& config,
                            const categories::TaskTable& tasks) {
  auto task = tasks.Find(config.task);
  EH_TRY(task);
  const auto& t = **task;
  db::TaskRecord tr{t.name,
                    t.suite,
                    categories::ToString(t.action_type),
                    categories::ToString(t.reward_density),
                    t.groups,
                    t.normalisation.random,
                    t.normalisation.reference,
                    t.normalisation.source};
  EH_TRY(db.UpsertTask(tr));
  auto agent = ResolveAgent(config);
  EH_TRY(agent);
  db::AgentRecord ar{config.agent, config.agent_version, agent->family, config.agent_config.dump()};
  EH_TRY(db.UpsertAgent(ar));
  return db.EnsureRun(ToRunSpec(config));
}

Result<RunConfig> ConfigOfRun(const db::RunRecord& run) {
  // The settings name the command an external agent runs: a row whose settings no longer match
  // the hash they were stored under was edited after `run` planned it, and is not run.
  if (db::ConfigHash(run.spec.config_json) != run.config_hash) {
    return Fail(ErrorCode::kDatabase,
                fmt::format("run {}: its stored settings do not match their hash {} (changed "
                            "after they were planned); refusing to run them",
                            run.id, run.config_hash));
  }
  nlohmann::json j = nlohmann::json::parse(run.spec.config_json, nullptr, false);
  if (j.is_discarded()) {
    return Fail(ErrorCode::kDatabase, fmt::format("run {}: stored settings are not JSON", run.id));
  }
  j["seed"] = static_cast<uint64_t>(run.spec.seed);
  return RunConfigFromJson(j);
}

bool OwnerAlive(const std::string& host, int64_t pid) {
  if (host != HostName()) return true;
  if (pid <= 0) return false;
  if (kill(static_cast<pid_t>(pid), 0) != 0 && errno != EPERM) return false;
  // A killed worker whose parent died too stays a zombie until init reaps it, and kill(pid, 0)
  // still succeeds on zombies: read the process state so such a run is taken over at once.
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string content;
  std::getline(stat, content);
  const auto paren = content.rfind(')');
  if (paren != std::string::npos && paren + 2 < content.size()) {
    const char state = content[paren + 2];
    if (state == 'Z' || state == 'X') return false;
  }
  return true;
}

std::string HostName() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof(buf) - 1) != 0) return "unknown";
  return buf;
}

}  // namespace eh::harness
