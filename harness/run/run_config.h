// The full settings of one run (task × pipeline × agent × seed × budget), and its JSON form.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "categories/properties.h"
#include "common/status.h"
#include "results_db/records.h"
#include "suites/environment.h"

namespace eh::harness {

/// Everything that determines a run's results. Two runs with equal configs and seeds are the
/// same run (the database's natural key).
struct RunConfig {
  std::string agent;
  std::string agent_version;
  nlohmann::json agent_config = nlohmann::json::object();
  std::string task;
  categories::Pipeline pipeline;
  uint64_t seed = 0;
  int64_t budget_steps = 0;   ///< training env steps, rounded up to whole episodes
  int64_t eval_every = 0;     ///< env steps between evaluations (0 = only at the end)
  int64_t eval_episodes = 0;  ///< episodes per evaluation
  suites::EnvOptions env;     ///< observation mode, sizes, action repeat, render setting
  int threads = 1;
  std::string device = "cpu";
  /// Natural-video runs only: clips for evaluation episodes ("" = the training clips in
  /// env.distractor.videos_dir), so train and eval backgrounds can be kept apart.
  std::string eval_videos_dir;
  /// External agents only (null for built-ins): how to start the agent, as
  /// agents::SettingsOf writes it (protocol command or plugin path, family, timeout).
  nlohmann::json external_agent;
  /// Registered tasks only (null for compiled tasks): how to start the task's environment, as
  /// suites::EnvSettingsOf writes it (command, timeout).
  nlohmann::json external_env;
};

/// Canonical JSON of everything but the seed (keys sorted), hashed into the natural key.
nlohmann::json SettingsJson(const RunConfig& config);

/// The full config, seed included, as stored in plans.
nlohmann::json ToJson(const RunConfig& config);

/// Parses ToJson's output (a plan entry); unknown or missing keys are errors.
Result<RunConfig> RunConfigFromJson(const nlohmann::json& j);

/// The database row that identifies this run.
db::RunSpec ToRunSpec(const RunConfig& config);

}  // namespace eh::harness
