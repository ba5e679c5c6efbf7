#include "harness/run/run_config.h"

#include <fmt/format.h>

#include "suites/distractor/video_library.h"
#include "suites/dmc/dmc_task.h"

namespace eh::harness {

nlohmann::json SettingsJson(const RunConfig& c) {
  nlohmann::json j = {
      {"agent", c.agent},
      {"agent_version", c.agent_version},
      {"agent_config", c.agent_config},
      {"task", c.task},
      {"pipeline",
       {{"distractor", categories::ToString(c.pipeline.distractor)},
        {"centring", categories::ToString(c.pipeline.centring)},
        {"augmentation", categories::ToString(c.pipeline.augmentation)}}},
      {"budget_steps", c.budget_steps},
      {"eval_every", c.eval_every},
      {"eval_episodes", c.eval_episodes},
      {"observation",
       {{"pixels", c.env.pixels},
        {"state", c.env.state},
        {"width", c.env.render.width},
        {"height", c.env.render.height},
        {"frame_stack", c.env.frame_stack},
        {"action_repeat", c.env.action_repeat}}},
      {"render", c.env.render.name},
      {"threads", c.threads},
      {"device", c.device},
  };
  // Only runs whose agent asks for the relevance mask say so, so other runs keep their keys.
  if (c.env.mask) j["observation"]["mask"] = true;
  // Only natural-video runs carry a distractor block, so other runs keep their keys. It lists
  // the clip files, so a changed video folder is a different run.
  if (c.pipeline.distractor == categories::Distractor::kNaturalVideo) {
    suites::EnvOptions train = c.env;
    train.pipeline = c.pipeline;
    nlohmann::json d = {
        {"train", nlohmann::json::parse(suites::distractor::DescribeDistractor(train))}};
    if (!c.eval_videos_dir.empty()) {
      suites::EnvOptions eval = train;
      eval.distractor.videos_dir = c.eval_videos_dir;
      d["eval"] = nlohmann::json::parse(suites::distractor::DescribeDistractor(eval));
    }
    j["distractor"] = d;
  }
  // Only arcade runs carry the grid games' settings, so other runs keep their keys (and hashes).
  if (c.task.rfind("arcade/", 0) == 0) {
    j["arcade"] = {{"sticky_action_prob", c.env.arcade.sticky_action_prob},
                   {"difficulty_ramping", c.env.arcade.difficulty_ramping}};
  }
  // Control-suite runs name the models' revision: a run on the models before they matched
  // dm_control's is a different run, never resumed or pooled with one after.
  if (c.task.rfind("dmc/", 0) == 0) j["model"] = suites::dmc::kModelRevision;
  // Only external agents carry this block, so built-in runs keep their keys (and run ids).
  if (!c.external_agent.is_null()) j["external_agent"] = c.external_agent;
  // Likewise for registered tasks: compiled tasks keep their keys.
  if (!c.external_env.is_null()) j["external_env"] = c.external_env;
  return j;
}

nlohmann::json ToJson(const RunConfig& c) {
  nlohmann::json j = SettingsJson(c);
  j["seed"] = c.seed;
  return j;
}

Result<RunConfig> RunConfigFromJson(const nlohmann::json& j) {
  try {
    RunConfig c;
    c.agent = j.at("agent").get<std::string>();
    c.agent_version = j.at("agent_version").get<std::string>();
    c.agent_config = j.at("agent_config");
    c.task = j.at("task").get<std::string>();
    const auto& p = j.at("pipeline");
    auto d = categories::ParseDistractor(p.at("distractor").get<std::string>());
    EH_TRY(d);
    auto ce = categories::ParseCentring(p.at("centring").get<std::string>());
    EH_TRY(ce);
    auto a = categories::ParseAugmentation(p.at("augmentation").get<std::string>());
    EH_TRY(a);
    c.pipeline = {*d, *ce, *a};
    c.env.pipeline = c.pipeline;
    c.seed = j.at("seed").get<uint64_t>();
    c.budget_steps = j.at("budget_steps").get<int64_t>();
    c.eval_every = j.at("eval_every").get<int64_t>();
    c.eval_episodes = j.at("eval_episodes").get<int64_t>();
    const auto& o = j.at("observation");
    c.env.pixels = o.at("pixels").get<bool>();
    c.env.state = o.at("state").get<bool>();
    c.env.render.width = o.at("width").get<int>();
    c.env.render.height = o.at("height").get<int>();
    c.env.frame_stack = o.at("frame_stack").get<int>();
    c.env.action_repeat = o.at("action_repeat").get<int>();
    c.env.mask = o.contains("mask") && o.at("mask").get<bool>();
    c.env.render.name = j.at("render").get<std::string>();
    c.threads = j.at("threads").get<int>();
    c.device = j.at("device").get<std::string>();
    if (j.contains("distractor")) {
      const auto& train = j.at("distractor").at("train");
      c.env.distractor.videos_dir = train.at("videos_dir").get<std::string>();
      c.env.distractor.grayscale = train.at("grayscale").get<bool>();
      c.env.distractor.max_frames_per_clip = train.at("max_frames_per_clip").get<int>();
      if (j.at("distractor").contains("eval")) {
        c.eval_videos_dir = j.at("distractor").at("eval").at("videos_dir").get<std::string>();
      }
    }
    if (j.contains("arcade")) {
      c.env.arcade.sticky_action_prob = j.at("arcade").at("sticky_action_prob").get<double>();
      c.env.arcade.difficulty_ramping = j.at("arcade").at("difficulty_ramping").get<bool>();
    }
    if (j.contains("external_agent")) c.external_agent = j.at("external_agent");
    if (j.contains("external_env")) c.external_env = j.at("external_env");
    return c;
  } catch (const std::exception& e) {
    return Fail(ErrorCode::kInvalidArgument, fmt::format("malformed run config: {}", e.what()));
  }
}

db::RunSpec ToRunSpec(const RunConfig& c) {
  db::RunSpec s;
  s.agent = c.agent;
  s.agent_version = c.agent_version;
  s.task = c.task;
  s.distractor = categories::ToString(c.pipeline.distractor);
  s.centring = categories::ToString(c.pipeline.centring);
  s.augmentation = categories::ToString(c.pipeline.augmentation);
  s.seed = static_cast<int64_t>(c.seed);
  s.budget_steps = c.budget_steps;
  s.eval_every = c.eval_every;
  s.eval_episodes = c.eval_episodes;
  s.config_json = SettingsJson(c).dump();
  return s;
}

}  // namespace eh::harness
