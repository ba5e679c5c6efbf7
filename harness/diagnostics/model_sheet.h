// A world model's contact sheet: what a learner's model makes of one evaluation episode of its
// run, restored from the run's newest checkpoint (`render --run`), one row per view.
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

/// The sheet: a row of the frames the agent saw, then a row per view of its model.
struct ModelSheet {
  RgbFrame image;
  std::vector<std::string> rows;  ///< top to bottom: "observation", then the views' names
  int64_t env_steps = 0;          ///< training steps of the checkpoint shown
};

/// Restores the run's agent, plays one evaluation episode with it in the run's environment and
/// tiles the frames and the model's views of them (agents::ModelViews). kInvalidArgument for an
/// agent without a world model; kNotFound for a run without a checkpoint.
Result<ModelSheet> RenderModelSheet(const ModelSheetRequest& request);

}  // namespace eh::harness
