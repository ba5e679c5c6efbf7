// A trained learner's contact sheet (`render --run`): one evaluation episode played by its run's
// policy, restored from the run's newest checkpoint, and for a world model one row per view of
// what its model makes of those frames.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "harness/diagnostics/contact_sheet.h"

namespace eh::harness {

/// Which run, and how much of one evaluation episode to show.
struct ModelSheetRequest {
  std::string db_path;
  int64_t run_id = 0;
  uint64_t seed = 0;  ///< the episode's seed
  int steps = 0;      ///< agent steps to play (0 = the whole episode)
  int frames = 16;    ///< columns: frames evenly spaced over the steps
};

/// The sheet: a row of the frames the agent saw, then a row per view of its model (if it has one).
struct ModelSheet {
  RgbFrame image;
  std::vector<std::string> rows;  ///< top to bottom: "observation", then the views' names
  int64_t env_steps = 0;          ///< training steps of the checkpoint shown
  double episode_return = 0;      ///< the played episode's return (of the steps played)
  int agent_steps = 0;            ///< the decisions played
};

/// Restores the run's agent, plays one evaluation episode with it in the run's environment and
/// tiles the frames and, for a world model (agents::ModelViews), its views of them. kNotFound for
/// a run without a checkpoint; kInvalidArgument for a run on state or an agent that does not
/// restore checkpoints.
Result<ModelSheet> RenderModelSheet(const ModelSheetRequest& request);

}  // namespace eh::harness
