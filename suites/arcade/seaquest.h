// Seaquest on the 10×10 grid (MinAtar rules, Young & Tian 2019): a two-cell submarine shoots
// fish and enemy subs, rescues divers and must surface with them before its oxygen runs out.
#pragma once

#include <memory>
#include <vector>

#include "suites/arcade/game.h"

namespace eh::suites::arcade {

/// Registry name of the game.
inline constexpr char kSeaquestName[] = "arcade/seaquest";

/// Oxygen of a full tank, in frames below the surface.
inline constexpr int kSeaquestMaxOxygen = 200;

/// Most divers the submarine carries.
inline constexpr int kSeaquestMaxDivers = 6;

/// +1 per enemy shot; surfacing with six divers empties the sub and pays one point per tenth of
/// oxygen left. The game ends on contact with a fish, sub or enemy bullet, when oxygen runs
/// out, or on surfacing with no diver. With ramping, each surfacing shortens the enemy spawn
/// interval by one and, every other time, their move interval.
class Seaquest final : public Game {
 public:
  /// A bullet: position and direction.
  struct Bullet {
    int row = 0, col = 0;
    bool right = false;
  };

  /// A fish, an enemy sub or a diver: position, direction and frames until it next moves;
  /// subs also count down to their next shot.
  struct Swimmer {
    int row = 0, col = 0;
    bool right = false;
    int move_timer = 0;
    int shot_timer = 0;  ///< enemy subs only
  };

  /// The whole game state; public so tests can build a position and play from it.
  struct State {
    int row = 0, col = 5;  ///< submarine front cell; row 0 is the surface
    bool facing_right = false;
    int oxygen = kSeaquestMaxOxygen;
    int divers = 0;  ///< divers on board
    std::vector<Bullet> shots, enemy_shots;
    std::vector<Swimmer> fish, subs, swimmers;  ///< swimmers: divers to rescue
    int enemy_spawn_interval = 20, enemy_spawn_timer = 20;
    int diver_spawn_timer = 30;
    int move_interval = 5;  ///< frames between moves of newly spawned enemies
    int ramp_index = 0;
    int shot_timer = 0;
    bool surfaced = true;  ///< at the surface since the last refill (surfacing counts once)
    bool over = false;
  };

  /// A game that ramps its difficulty when `ramping` is true (the published default).
  explicit Seaquest(bool ramping);

  const GameInfo& info() const override { return info_; }
  void Reset(Rng* rng) override;
  StepOutcome Act(GameAction action, Rng* rng) override;
  void Draw(Grid* grid) const override;
  int difficulty() const override { return s_.ramp_index; }
  std::unique_ptr<Game> Clone() const override { return std::make_unique<Seaquest>(*this); }

  /// The current state.
  const State& state() const { return s_; }

  /// Replaces the state (tests: constructed positions).
  void set_state(const State& s) { s_ = s; }

 private:
  void SpawnEnemy(Rng* rng);
  void SpawnDiver(Rng* rng);
  int Surface();
  bool AtSub(int row, int col) const { return row == s_.row && col == s_.col; }
  // Removes the first player bullet at (row, col); true if there was one.
  bool TakeShotAt(int row, int col);
  // Moves enemies of one kind, ending the game on contact; subs also fire.
  void MoveEnemies(std::vector<Swimmer>* enemies, bool fire, StepOutcome* out);
  // The steps of one frame, in Act's order.
  void MovePlayer(GameAction action);  ///< fire, or move one cell
  void MoveShots(StepOutcome* out);    ///< the player's bullets, and what they hit
  void MoveDivers();                   ///< divers swim, or are picked up
  void MoveEnemyShots();               ///< the enemy subs' bullets, and a hit on the sub
  void Breathe(StepOutcome* out);      ///< oxygen, and surfacing

  GameInfo info_;
  bool ramping_;
  State s_;
};

/// A new Seaquest game.
std::unique_ptr<Game> MakeSeaquest(bool ramping);

}  // namespace eh::suites::arcade
