// The arcade suite's building blocks: a 10×10 multi-channel grid, the six game actions, a local
// seeded generator and the interface every grid game implements (rules only: no pixels, no
// sticky actions; those belong to ArcadeEnv).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/enum_names.h"

namespace eh::suites::arcade {

/// Side of the square playing field, in cells.
inline constexpr int kGridSize = 10;

/// Cells in one channel of the grid.
inline constexpr int kGridCells = kGridSize * kGridSize;

/// Most object channels any game has (Seaquest's ten).
inline constexpr int kMaxChannels = 10;

/// The full action set every game accepts; each game also names its minimal subset.
enum class GameAction : uint8_t { kNoop = 0, kLeft = 1, kUp = 2, kRight = 3, kDown = 4, kFire = 5 };

/// Number of actions in the full set.
inline constexpr int kNumGameActions = 6;

/// The actions' stable text forms, for docs and error messages.
inline constexpr auto kGameActionNames =
    MakeEnumNames<GameAction>("game action", {{GameAction::kNoop, "noop"},
                                              {GameAction::kLeft, "left"},
                                              {GameAction::kUp, "up"},
                                              {GameAction::kRight, "right"},
                                              {GameAction::kDown, "down"},
                                              {GameAction::kFire, "fire"}});

/// Stable text form of an action ("noop", "left", ...), for docs and error messages.
const char* ToString(GameAction a);

/// SplitMix64: tiny, fast and fully specified, so an episode is the same on every platform and
/// standard library (std::uniform_int_distribution is not). Suites must not depend on harness,
/// hence a local generator.
class Rng {
 public:
  /// A generator whose whole future follows from `seed`.
  explicit Rng(uint64_t seed = 0) : state_(seed) {}

  /// Restarts the sequence from `seed`.
  void Seed(uint64_t seed) { state_ = seed; }

  /// The next 64 random bits.
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

  /// Uniform integer in [0, n) for 1 <= n < 2^31 (multiply-shift of the top 32 bits: a bias
  /// below n / 2^32, nothing for the game's n <= 10).
  int Below(int n) { return static_cast<int>(((Next() >> 32) * static_cast<uint64_t>(n)) >> 32); }

  /// Uniform double in [0, 1) with 53 random bits.
  double Unit() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

  /// True with probability p.
  bool Chance(double p) { return Unit() < p; }

 private:
  uint64_t state_;
};

/// A channels-first binary grid [channel][row][column]; row 0 is the top of the screen.
class Grid {
 public:
  /// A grid of `channels` empty channels (at most kMaxChannels).
  explicit Grid(int channels = kMaxChannels) : channels_(channels) { cells_.fill(0); }

  /// Number of channels in use.
  int channels() const { return channels_; }

  /// Clears every cell of every channel.
  void Clear() { cells_.fill(0); }

  /// Marks (row, col) in `channel`; positions outside the field are ignored, which is what a
  /// trail behind an object on the edge needs.
  void Set(int channel, int row, int col) {
    if (row < 0 || row >= kGridSize || col < 0 || col >= kGridSize) return;
    cells_[static_cast<size_t>(channel * kGridCells + row * kGridSize + col)] = 1;
  }

  /// Whether (row, col) is marked in `channel`.
  bool at(int channel, int row, int col) const {
    return cells_[static_cast<size_t>(channel * kGridCells + row * kGridSize + col)] != 0;
  }

  /// The raw cells, channels() * kGridCells bytes of 0/1, channel-major.
  const uint8_t* data() const { return cells_.data(); }

 private:
  int channels_;
  std::array<uint8_t, kMaxChannels * kGridCells> cells_;
};

/// A set of cells of one object kind as ten 10-bit row masks (bit c = column c): cheap to shift,
/// count and compare, which keeps the brick, alien and bullet maps fast.
using RowMasks = std::array<uint16_t, kGridSize>;

/// The mask of every column of a row.
inline constexpr uint16_t kFullRow = (1u << kGridSize) - 1;

/// What one game step produced.
struct StepOutcome {
  int reward = 0;           ///< points scored this frame
  bool terminal = false;    ///< the game is over (a loss, or the clock ran out)
  bool time_limit = false;  ///< the end is the game's own clock (Freeway), not a loss
};

/// A game's fixed description.
struct GameInfo {
  std::string task;                             ///< registry name, "arcade/breakout"
  std::string title;                            ///< "Breakout"
  std::vector<std::string> channels;            ///< object channel names, in grid order
  std::vector<GameAction> minimal_actions;      ///< the actions with a distinct effect
  std::vector<std::array<uint8_t, 3>> colours;  ///< one RGB colour per channel
  /// Channels in the order they are painted (later ones cover earlier ones where several mark
  /// a cell), so the player and the moving objects stay visible over trails and gauges.
  std::vector<int> draw_order;
  int max_steps = 0;  ///< the harness's episode cap when the game has no clock of its own
};

/// One grid game's rules. Deterministic given the generator handed to Reset and Act; the game
/// never owns randomness, so ArcadeEnv decides how it is seeded.
class Game {
 public:
  virtual ~Game() = default;

  /// The game's fixed description.
  virtual const GameInfo& info() const = 0;

  /// Starts a new game, drawing any random start from `rng`.
  virtual void Reset(Rng* rng) = 0;

  /// Applies one action (from the full set) for one frame. Acting on a finished game is a no-op
  /// that returns terminal with no reward, as in the published games.
  virtual StepOutcome Act(GameAction action, Rng* rng) = 0;

  /// Writes the object channels of the current state into `grid` (cleared first).
  virtual void Draw(Grid* grid) const = 0;

  /// How far the difficulty ramp has gone (0 for games without one).
  virtual int difficulty() const = 0;

  /// An independent copy of the game in its current state, for planners that simulate ahead
  /// (the game holds no randomness, so a copy's future depends only on the generator it is given).
  virtual std::unique_ptr<Game> Clone() const = 0;
};

}  // namespace eh::suites::arcade
