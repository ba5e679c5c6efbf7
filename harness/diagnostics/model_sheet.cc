#include "harness/diagnostics/model_sheet.h"

#include <fmt/format.h>

#include <algorithm>

#include "agents/agent.h"
#include "harness/run/runner.h"

namespace eh::harness {
namespace {

// A channels-first RGB image as a frame for Tile.
RgbFrame FrameOf(const std::vector<uint8_t>& chw, int height, int width) {
  const suites::ObservationSpec spec = [&] {
    suites::ObservationSpec s;
    s.channels = 3;
    s.height = height;
    s.width = width;
    return s;
  }();
  suites::Observation obs;
  obs.pixels = chw;
  return NewestFrame(obs, spec);
}

}  // namespace

Result<ModelSheet> RenderModelSheet(const ModelSheetRequest& req) {
  if (req.frames < 1) return Fail(ErrorCode::kInvalidArgument, "--frames must be at least 1");
  EH_ASSIGN_OR_RETURN(RestoredRun run, RestoreRunFromCheckpoint(req.db_path, req.run_id));
  // A world model adds its views; any other learner's sheet is the episode its policy plays.
  auto* views = dynamic_cast<agents::ModelViews*>(run.agent.get());
  const auto& spec = run.env->spec();
  if (!spec.observation.has_pixels) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("run {} observes state, not pixels", req.run_id));
  }
  // One evaluation episode: the frames seen and the action that led to each.
  std::vector<suites::Observation> seen;
  std::vector<suites::Action> led_to;
  suites::TimeStep ts;
  EH_TRY(run.env->Reset(req.seed, &ts));
  EH_TRY(run.agent->BeginEpisode(req.seed, agents::Mode::kEval));
  suites::Action action;
  led_to.emplace_back();
  ModelSheet sheet;
  sheet.env_steps = run.env_steps;
  for (int t = 0;; ++t) {
    seen.push_back(ts.observation);
    if (ts.last() || (req.steps > 0 && t >= req.steps)) break;
    EH_TRY(run.agent->Act(ts.observation, agents::Mode::kEval, &action));
    EH_TRY(run.env->Step(action, &ts));
    led_to.push_back(action);
    sheet.episode_return += ts.reward;
  }
  EH_TRY(run.agent->EndEpisode());
  sheet.agent_steps = static_cast<int>(seen.size()) - 1;  // the first frame came from the reset
  std::vector<agents::ModelView> rows;
  if (views) {
    EH_ASSIGN_OR_RETURN(rows, views->Views(seen, led_to));
  }
  // Column k shows frame round(k (n − 1) / (frames − 1)).
  const int n = static_cast<int>(seen.size());
  const int columns = std::min(req.frames, n);
  std::vector<size_t> picked;
  for (int k = 0; k < columns; ++k) {
    picked.push_back(static_cast<size_t>(
        columns == 1 ? 0 : static_cast<int>(1.0 * k * (n - 1) / (columns - 1) + 0.5)));
  }
  std::vector<RgbFrame> tiles;
  sheet.rows.emplace_back("observation");
  for (size_t i : picked) tiles.push_back(NewestFrame(seen[i], spec.observation));
  for (const auto& row : rows) {
    sheet.rows.push_back(row.name);
    for (size_t i : picked) {
      RgbFrame f = FrameOf(row.images.at(i), row.height, row.width);
      // The model's views are of what it saw (under crop, the centre); a row of another size
      // than the observation's is placed on a white frame of that size.
      if (f.width != tiles.front().width || f.height != tiles.front().height) {
        RgbFrame framed;
        framed.width = tiles.front().width;
        framed.height = tiles.front().height;
        framed.rgb.assign(static_cast<size_t>(framed.width) * framed.height * 3, 255);
        const int x0 = std::max(0, (framed.width - f.width) / 2);
        const int y0 = std::max(0, (framed.height - f.height) / 2);
        for (int y = 0; y < std::min(f.height, framed.height); ++y) {
          for (int x = 0; x < std::min(f.width, framed.width); ++x) {
            for (int c = 0; c < 3; ++c) {
              framed.rgb[(static_cast<size_t>(y0 + y) * framed.width + (x0 + x)) * 3 + c] =
                  f.rgb[(static_cast<size_t>(y) * f.width + x) * 3 + c];
            }
          }
        }
        f = std::move(framed);
      }
      tiles.push_back(std::move(f));
    }
  }
  sheet.image = Tile(tiles, columns);
  return sheet;
}

}  // namespace eh::harness
