#include "suites/arcade/arcade_env.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "suites/env_options.h"

namespace eh::suites::arcade {

const char* ToString(GameAction a) { return kGameActionNames.ToString(a); }

Status CheckArcadeOptions(const std::string& task, const EnvOptions& options) {
  if (options.pipeline.distractor != categories::Distractor::kNone) {
    return Fail(ErrorCode::kUnavailable,
                task +
                    ": the arcade games have no background to replace (distractor must be "
                    "'none')");
  }
  if (options.pipeline.centring != categories::Centring::kCentred) {
    return Fail(ErrorCode::kUnavailable,
                task + ": the arcade games have no camera to move (centring must be 'centred')");
  }
  const double p = options.arcade.sticky_action_prob;
  if (!(p >= 0.0 && p <= 1.0)) {
    return Fail(ErrorCode::kInvalidArgument,
                task + ": sticky action probability must be in [0, 1], got " + std::to_string(p));
  }
  return {};
}

GridPainter::GridPainter(const GameInfo& info, int height, int width)
    : colours_(info.colours), order_(info.draw_order), height_(height), width_(width) {
  if (order_.empty()) {
    for (int c = 0; c < static_cast<int>(info.channels.size()); ++c) order_.push_back(c);
  }
  for (int y = 0; y < height_; ++y) row_cell_.push_back(y * kGridSize / height_);
  for (int x = 0; x < width_; ++x) col_cell_.push_back(x * kGridSize / width_);
}

void GridPainter::Paint(const Grid& grid, uint8_t* rgb) const {
  // The colour of each cell: the last channel in draw order that marks it.
  std::array<std::array<uint8_t, 3>, kGridCells> cell{};
  for (int c : order_) {
    const uint8_t* marks = grid.data() + c * kGridCells;
    for (int i = 0; i < kGridCells; ++i) {
      if (marks[i]) cell[static_cast<size_t>(i)] = colours_[static_cast<size_t>(c)];
    }
  }
  const size_t plane = static_cast<size_t>(height_) * static_cast<size_t>(width_);
  const auto w = static_cast<size_t>(width_);
  for (size_t p = 0; p < 3; ++p) {
    uint8_t* out = rgb + p * plane;
    for (int y = 0; y < height_; ++y) {
      uint8_t* line = out + static_cast<size_t>(y) * w;
      if (y > 0 && row_cell_[static_cast<size_t>(y)] == row_cell_[static_cast<size_t>(y - 1)]) {
        std::memcpy(line, line - w, w);  // same grid row as the line above
        continue;
      }
      const auto* row = &cell[static_cast<size_t>(row_cell_[static_cast<size_t>(y)] * kGridSize)];
      for (size_t x = 0; x < w; ++x) line[x] = row[col_cell_[x]][p];
    }
  }
}

ArcadeEnv::ArcadeEnv(std::unique_ptr<Game> game, const EnvOptions& options)
    : game_(std::move(game)),
      options_(options),
      painter_(game_->info(), options.render.height, options.render.width),
      stack_(options.frame_stack, 3 * static_cast<size_t>(options.render.height) *
                                      static_cast<size_t>(options.render.width)),
      grid_(static_cast<int>(game_->info().channels.size())) {
  const GameInfo& info = game_->info();
  spec_.task = info.task;
  spec_.observation.has_pixels = options.pixels;
  spec_.observation.frame_stack = options.frame_stack;
  spec_.observation.channels = 3 * options.frame_stack;
  spec_.observation.height = options.render.height;
  spec_.observation.width = options.render.width;
  spec_.observation.state_dim =
      options.state ? static_cast<int>(info.channels.size()) * kGridCells : 0;
  spec_.action.type = categories::ActionType::kDiscrete;
  spec_.action.num_actions = static_cast<int>(info.minimal_actions.size());
  spec_.action_repeat = options.action_repeat > 0 ? options.action_repeat : 1;
  spec_.max_env_steps = info.max_steps;
}

Result<std::unique_ptr<ArcadeEnv>> ArcadeEnv::Create(std::unique_ptr<Game> game,
                                                     const EnvOptions& options) {
  if (!game) return Fail(ErrorCode::kInternal, "arcade: no game to wrap");
  EH_TRY(ValidateEnvOptions(options));
  EH_TRY(CheckArcadeOptions(game->info().task, options));
  return std::unique_ptr<ArcadeEnv>(new ArcadeEnv(std::move(game), options));
}

void ArcadeEnv::Observe(TimeStep* out, bool first) {
  game_->Draw(&grid_);
  if (options_.pixels) {
    painter_.Paint(grid_, stack_.NextSlot());
    if (first) stack_.FillWithNewest();
    out->observation.pixels.resize(stack_.stacked_bytes());
    stack_.CopyTo(out->observation.pixels.data());
  } else {
    out->observation.pixels.clear();
  }
  if (options_.state) {
    const int n = grid_.channels() * kGridCells;
    out->observation.state.resize(static_cast<size_t>(n));
    const uint8_t* cells = grid_.data();
    for (int i = 0; i < n; ++i) out->observation.state[static_cast<size_t>(i)] = cells[i];
  } else {
    out->observation.state.clear();
  }
}

Status ArcadeEnv::Reset(uint64_t seed, TimeStep* out) {
  // Two streams from one seed: the game's randomness does not shift when stickiness changes.
  Rng seeder(seed);
  game_rng_.Seed(seeder.Next());
  sticky_rng_.Seed(seeder.Next());
  game_->Reset(&game_rng_);
  last_action_ = GameAction::kNoop;
  frames_ = 0;
  running_ = true;
  out->type = StepType::kFirst;
  out->reward = 0.0;
  out->discount = 1.0;
  out->truncated = false;
  out->env_steps = 0;
  Observe(out, /*first=*/true);
  return {};
}

Status ArcadeEnv::Step(const Action& action, TimeStep* out) {
  if (!running_) {
    return Fail(ErrorCode::kInternal,
                spec_.task + ": Step called without a running episode (call Reset first)");
  }
  const auto& actions = game_->info().minimal_actions;
  if (action.discrete < 0 || action.discrete >= static_cast<int>(actions.size())) {
    return Fail(ErrorCode::kAgent, spec_.task + ": action " + std::to_string(action.discrete) +
                                       " is outside 0.." + std::to_string(actions.size() - 1));
  }
  const GameAction wanted = actions[static_cast<size_t>(action.discrete)];
  const double sticky = options_.arcade.sticky_action_prob;
  double reward = 0.0;
  int consumed = 0;
  bool terminal = false, truncated = false;
  while (consumed < spec_.action_repeat && !terminal && !truncated) {
    // Sticky actions: the stuck action is the one executed last frame (it may be outside the
    // minimal set only as no-op, which every game has).
    const bool stuck = sticky > 0.0 && sticky_rng_.Chance(sticky);
    if (!stuck) last_action_ = wanted;
    const StepOutcome o = game_->Act(last_action_, &game_rng_);
    ++frames_;
    ++consumed;
    reward += o.reward;
    if (o.terminal) {
      (o.time_limit ? truncated : terminal) = true;
    } else if (frames_ >= spec_.max_env_steps) {
      truncated = true;
    }
  }
  const bool last = terminal || truncated;
  running_ = !last;
  out->type = last ? StepType::kLast : StepType::kMid;
  out->reward = reward;
  out->discount = terminal ? 0.0 : 1.0;
  out->truncated = truncated && !terminal;
  out->env_steps = consumed;
  Observe(out, /*first=*/false);
  return {};
}

}  // namespace eh::suites::arcade
