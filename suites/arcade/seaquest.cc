#include "suites/arcade/seaquest.h"

#include <algorithm>

namespace eh::suites::arcade {
namespace {

constexpr int kInitialSpawnInterval = 20;
constexpr int kDiverSpawnInterval = 30;
constexpr int kInitialMoveInterval = 5;
constexpr int kShotCooldown = 5;
constexpr int kEnemyShotInterval = 10;
constexpr int kDiverMoveInterval = 5;
constexpr int kLowestRow = kGridSize - 2;  // the bottom row holds the gauges

enum Channel {
  kSubFront = 0,
  kSubBack,
  kShot,
  kTrail,
  kEnemyShot,
  kFish,
  kEnemySub,
  kOxygen,
  kDiverGauge,
  kDiver
};

bool Outside(int col) { return col < 0 || col >= kGridSize; }

}  // namespace

Seaquest::Seaquest(bool ramping) : ramping_(ramping) {
  info_.task = kSeaquestName;
  info_.title = "Seaquest";
  info_.channels = {"sub_front",  "sub_back",  "friendly_bullet", "trail",       "enemy_bullet",
                    "enemy_fish", "enemy_sub", "oxygen_gauge",    "diver_gauge", "diver"};
  info_.minimal_actions = {GameAction::kNoop,  GameAction::kLeft, GameAction::kUp,
                           GameAction::kRight, GameAction::kDown, GameAction::kFire};
  info_.colours = {{{255, 255, 0}},  {{200, 170, 0}},  {{255, 255, 255}}, {{70, 70, 90}},
                   {{255, 120, 0}},  {{0, 200, 120}},  {{220, 40, 40}},   {{40, 140, 255}},
                   {{200, 90, 255}}, {{255, 150, 200}}};
  info_.draw_order = {kOxygen,   kDiverGauge, kTrail, kDiver,   kFish,
                      kEnemySub, kEnemyShot,  kShot,  kSubBack, kSubFront};
  info_.max_steps = 27000;
}

void Seaquest::Reset(Rng*) {
  s_ = State{};
  s_.enemy_spawn_interval = s_.enemy_spawn_timer = kInitialSpawnInterval;
  s_.diver_spawn_timer = kDiverSpawnInterval;
  s_.move_interval = kInitialMoveInterval;
}

void Seaquest::SpawnEnemy(Rng* rng) {
  // Side, kind (a third are subs), then row 1..8.
  const bool from_left = rng->Below(2) == 0;
  const bool is_sub = rng->Unit() < 1.0 / 3.0;
  const int row = 1 + rng->Below(kLowestRow);
  // Never send an enemy into a row where one travels the other way: they would overlap.
  auto opposed = [&](const Swimmer& e) { return e.row == row && e.right != from_left; };
  if (std::any_of(s_.subs.begin(), s_.subs.end(), opposed) ||
      std::any_of(s_.fish.begin(), s_.fish.end(), opposed)) {
    return;
  }
  Swimmer e;
  e.row = row;
  e.col = from_left ? 0 : kGridSize - 1;
  e.right = from_left;
  e.move_timer = s_.move_interval;
  e.shot_timer = kEnemyShotInterval;
  (is_sub ? s_.subs : s_.fish).push_back(e);
}

void Seaquest::SpawnDiver(Rng* rng) {
  const bool from_left = rng->Below(2) == 0;
  Swimmer d;
  d.row = 1 + rng->Below(kLowestRow);
  d.col = from_left ? 0 : kGridSize - 1;
  d.right = from_left;
  d.move_timer = kDiverMoveInterval;
  s_.swimmers.push_back(d);
}

bool Seaquest::TakeShotAt(int row, int col) {
  for (size_t i = 0; i < s_.shots.size(); ++i) {
    if (s_.shots[i].row == row && s_.shots[i].col == col) {
      s_.shots.erase(s_.shots.begin() + static_cast<std::ptrdiff_t>(i));
      return true;
    }
  }
  return false;
}

void Seaquest::MoveEnemies(std::vector<Swimmer>* enemies, bool fire, StepOutcome* out) {
  // Newest first, as the published game walks its lists.
  for (size_t k = enemies->size(); k-- > 0;) {
    Swimmer& e = (*enemies)[k];
    if (AtSub(e.row, e.col)) s_.over = true;
    bool gone = false;
    if (e.move_timer == 0) {
      e.move_timer = s_.move_interval;
      e.col += e.right ? 1 : -1;
      if (Outside(e.col)) {
        gone = true;
      } else if (AtSub(e.row, e.col)) {
        s_.over = true;
      } else if (TakeShotAt(e.row, e.col)) {
        out->reward += 1;
        gone = true;
      }
    } else {
      --e.move_timer;
    }
    if (fire && !gone) {
      if (e.shot_timer == 0) {
        e.shot_timer = kEnemyShotInterval;
        s_.enemy_shots.push_back({e.row, e.col, e.right});
      } else {
        --e.shot_timer;
      }
    }
    if (gone) enemies->erase(enemies->begin() + static_cast<std::ptrdiff_t>(k));
  }
}

int Seaquest::Surface() {
  s_.surfaced = true;
  int reward = 0;
  if (s_.divers == kSeaquestMaxDivers) {
    // A full load: all divers leave and every tenth of oxygen left scores.
    reward = s_.oxygen * 10 / kSeaquestMaxOxygen;
    s_.divers = 0;
  } else {
    --s_.divers;
  }
  s_.oxygen = kSeaquestMaxOxygen;
  if (ramping_ && (s_.enemy_spawn_interval > 1 || s_.move_interval > 2)) {
    if (s_.move_interval > 2 && s_.ramp_index % 2 == 1) --s_.move_interval;
    if (s_.enemy_spawn_interval > 1) --s_.enemy_spawn_interval;
    ++s_.ramp_index;
  }
  return reward;
}

// The player: fire (when the gun has cooled down) or move one cell.
void Seaquest::MovePlayer(GameAction action) {
  if (action == GameAction::kFire && s_.shot_timer == 0) {
    s_.shots.push_back({s_.row, s_.col, s_.facing_right});
    s_.shot_timer = kShotCooldown;
  } else if (action == GameAction::kLeft) {
    s_.col = std::max(0, s_.col - 1);
    s_.facing_right = false;
  } else if (action == GameAction::kRight) {
    s_.col = std::min(kGridSize - 1, s_.col + 1);
    s_.facing_right = true;
  } else if (action == GameAction::kUp) {
    s_.row = std::max(0, s_.row - 1);
  } else if (action == GameAction::kDown) {
    s_.row = std::min(kLowestRow, s_.row + 1);
  }
}

// Player bullets move every frame and hit a fish before a sub.
void Seaquest::MoveShots(StepOutcome* out) {
  for (size_t k = s_.shots.size(); k-- > 0;) {
    Bullet& b = s_.shots[k];
    b.col += b.right ? 1 : -1;
    bool gone = Outside(b.col);
    for (auto* enemies : {&s_.fish, &s_.subs}) {
      if (gone) break;
      for (size_t j = 0; j < enemies->size(); ++j) {
        if ((*enemies)[j].row == b.row && (*enemies)[j].col == b.col) {
          enemies->erase(enemies->begin() + static_cast<std::ptrdiff_t>(j));
          out->reward += 1;
          gone = true;
          break;
        }
      }
    }
    if (gone) s_.shots.erase(s_.shots.begin() + static_cast<std::ptrdiff_t>(k));
  }
}

// Divers are picked up on contact while there is room on board.
void Seaquest::MoveDivers() {
  for (size_t k = s_.swimmers.size(); k-- > 0;) {
    Swimmer& d = s_.swimmers[k];
    const bool room = s_.divers < kSeaquestMaxDivers;
    bool gone = false;
    if (AtSub(d.row, d.col) && room) {
      ++s_.divers;
      gone = true;
    } else if (d.move_timer == 0) {
      d.move_timer = kDiverMoveInterval;
      d.col += d.right ? 1 : -1;
      if (Outside(d.col)) {
        gone = true;
      } else if (AtSub(d.row, d.col) && room) {
        ++s_.divers;
        gone = true;
      }
    } else {
      --d.move_timer;
    }
    if (gone) s_.swimmers.erase(s_.swimmers.begin() + static_cast<std::ptrdiff_t>(k));
  }
}

// Enemy bullets move every frame; contact before or after the move sinks the sub.
void Seaquest::MoveEnemyShots() {
  for (size_t k = s_.enemy_shots.size(); k-- > 0;) {
    Bullet& b = s_.enemy_shots[k];
    if (AtSub(b.row, b.col)) s_.over = true;
    b.col += b.right ? 1 : -1;
    if (Outside(b.col)) {
      s_.enemy_shots.erase(s_.enemy_shots.begin() + static_cast<std::ptrdiff_t>(k));
    } else if (AtSub(b.row, b.col)) {
      s_.over = true;
    }
  }
}

// Oxygen: used below the surface; refilled by surfacing with at least one diver on board.
void Seaquest::Breathe(StepOutcome* out) {
  if (s_.oxygen < 0) s_.over = true;
  if (s_.row > 0) {
    --s_.oxygen;
    s_.surfaced = false;
  } else if (!s_.surfaced) {
    if (s_.divers == 0) {
      s_.over = true;
    } else {
      out->reward += Surface();
    }
  }
}

StepOutcome Seaquest::Act(GameAction action, Rng* rng) {
  StepOutcome out;
  if (s_.over) {
    out.terminal = true;
    return out;
  }
  if (s_.enemy_spawn_timer == 0) {
    SpawnEnemy(rng);
    s_.enemy_spawn_timer = s_.enemy_spawn_interval;
  }
  if (s_.diver_spawn_timer == 0) {
    SpawnDiver(rng);
    s_.diver_spawn_timer = kDiverSpawnInterval;
  }

  MovePlayer(action);
  MoveShots(&out);
  MoveDivers();
  MoveEnemies(&s_.subs, /*fire=*/true, &out);
  MoveEnemyShots();
  MoveEnemies(&s_.fish, /*fire=*/false, &out);
  if (s_.enemy_spawn_timer > 0) --s_.enemy_spawn_timer;
  if (s_.diver_spawn_timer > 0) --s_.diver_spawn_timer;
  if (s_.shot_timer > 0) --s_.shot_timer;

  Breathe(&out);
  out.terminal = s_.over;
  return out;
}

void Seaquest::Draw(Grid* grid) const {
  grid->Clear();
  grid->Set(kSubFront, s_.row, s_.col);
  grid->Set(kSubBack, s_.row, s_.facing_right ? s_.col - 1 : s_.col + 1);
  const int oxygen_cells = std::max(0, s_.oxygen) * 10 / kSeaquestMaxOxygen;
  for (int c = 0; c < oxygen_cells; ++c) grid->Set(kOxygen, kGridSize - 1, c);
  for (int c = kGridSize - 1 - s_.divers; c < kGridSize - 1; ++c) {
    grid->Set(kDiverGauge, kGridSize - 1, c);
  }
  for (const auto& b : s_.shots) grid->Set(kShot, b.row, b.col);
  for (const auto& b : s_.enemy_shots) grid->Set(kEnemyShot, b.row, b.col);
  auto swimmers = [&](const std::vector<Swimmer>& list, int channel) {
    for (const auto& e : list) {
      grid->Set(channel, e.row, e.col);
      grid->Set(kTrail, e.row, e.right ? e.col - 1 : e.col + 1);
    }
  };
  swimmers(s_.fish, kFish);
  swimmers(s_.subs, kEnemySub);
  swimmers(s_.swimmers, kDiver);
}

std::unique_ptr<Game> MakeSeaquest(bool ramping) { return std::make_unique<Seaquest>(ramping); }

}  // namespace eh::suites::arcade
