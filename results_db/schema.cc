#include "results_db/schema.h"

namespace eh::db {

// Never edit a released migration: append a new one. PRAGMA user_version holds the version.
const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> kMigrations = {
      {1, R"sql(
CREATE TABLE meta (
  key   TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
CREATE TABLE tasks (
  name           TEXT PRIMARY KEY,
  suite          TEXT NOT NULL,
  action_type    TEXT NOT NULL,
  reward_density TEXT NOT NULL,
  groups_json    TEXT NOT NULL DEFAULT '[]',
  norm_random    REAL NOT NULL,
  norm_reference REAL NOT NULL,
  norm_source    TEXT NOT NULL DEFAULT ''
);
CREATE TABLE agents (
  name        TEXT NOT NULL,
  version     TEXT NOT NULL,
  family      TEXT NOT NULL,
  config_json TEXT NOT NULL DEFAULT '{}',
  PRIMARY KEY (name, version)
);
CREATE TABLE runs (
  id            INTEGER PRIMARY KEY,
  config_hash   TEXT NOT NULL,
  seed          INTEGER NOT NULL,
  agent         TEXT NOT NULL,
  agent_version TEXT NOT NULL,
  task          TEXT NOT NULL,
  distractor    TEXT NOT NULL,
  centring      TEXT NOT NULL,
  augmentation  TEXT NOT NULL,
  budget_steps  INTEGER NOT NULL,
  eval_every    INTEGER NOT NULL,
  eval_episodes INTEGER NOT NULL,
  config_json   TEXT NOT NULL,
  source        TEXT NOT NULL DEFAULT 'harness',
  status        TEXT NOT NULL DEFAULT 'pending'
                CHECK (status IN ('pending', 'running', 'done', 'failed')),
  error         TEXT NOT NULL DEFAULT '',
  host          TEXT NOT NULL DEFAULT '',
  pid           INTEGER NOT NULL DEFAULT 0,
  heartbeat     REAL NOT NULL DEFAULT 0,
  created_at    REAL NOT NULL,
  started_at    REAL NOT NULL DEFAULT 0,
  ended_at      REAL NOT NULL DEFAULT 0,
  attempts      INTEGER NOT NULL DEFAULT 0,
  versions_json TEXT NOT NULL DEFAULT '{}',
  threads       INTEGER NOT NULL DEFAULT 1,
  UNIQUE (config_hash, seed)
);
CREATE INDEX runs_by_agent_task ON runs (agent, task);
CREATE TABLE episodes (
  run_id    INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  phase     TEXT NOT NULL CHECK (phase IN ('train', 'eval')),
  idx       INTEGER NOT NULL,
  eval_step INTEGER,
  env_steps INTEGER NOT NULL,
  return    REAL NOT NULL,
  length    INTEGER NOT NULL,
  wall_s    REAL NOT NULL,
  PRIMARY KEY (run_id, phase, idx)
) WITHOUT ROWID;
)sql"},
      {2, R"sql(
CREATE TABLE measured_tags (
  task          TEXT NOT NULL,
  key           TEXT NOT NULL,
  value         REAL NOT NULL,
  episodes      INTEGER NOT NULL,
  seed          INTEGER NOT NULL,
  settings_json TEXT NOT NULL DEFAULT '{}',
  measured_at   REAL NOT NULL,
  PRIMARY KEY (task, key)
) WITHOUT ROWID;
)sql"},
      {3, R"sql(
CREATE TABLE imports (
  id          INTEGER PRIMARY KEY,
  source      TEXT NOT NULL,
  file        TEXT NOT NULL,
  format      TEXT NOT NULL,
  rows        INTEGER NOT NULL,
  imported_at REAL NOT NULL
);
CREATE INDEX runs_by_source ON runs (source);
)sql"},
      {4, R"sql(
CREATE TABLE checkpoints (
  run_id     INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  eval_step  INTEGER NOT NULL,
  path       TEXT NOT NULL,
  created_at REAL NOT NULL,
  PRIMARY KEY (run_id, eval_step)
) WITHOUT ROWID;
)sql"},
      // Resuming from checkpoints: a checkpoint may be taken between any two episodes, not only
      // after an evaluation, so it is keyed by env steps and says how many episodes of each phase
      // precede it; rows written by version 4 get -1 counts (written before resume existed).
      // runs.warning keeps what went wrong without failing the run, across attempts.
      {5, R"sql(
ALTER TABLE checkpoints RENAME COLUMN eval_step TO env_steps;
ALTER TABLE checkpoints ADD COLUMN train_episodes INTEGER NOT NULL DEFAULT -1;
ALTER TABLE checkpoints ADD COLUMN eval_episodes INTEGER NOT NULL DEFAULT -1;
ALTER TABLE checkpoints ADD COLUMN bytes INTEGER NOT NULL DEFAULT 0;
ALTER TABLE checkpoints ADD COLUMN write_s REAL NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN warning TEXT NOT NULL DEFAULT '';
)sql"},
      // Cells remembered: the definition of every cell a run was planned or imported under
      // (the built-ins too), so later reports, status and the Python client know a user cell
      // without its file, and read membership from the database alone.
      {6, R"sql(
CREATE TABLE cells (
  id         TEXT PRIMARY KEY,
  origin     TEXT NOT NULL,
  definition TEXT NOT NULL,
  stored_at  REAL NOT NULL
) WITHOUT ROWID;
)sql"},
      // An external agent's files (path -> content hash) as they were when its run was
      // planned, so a changed script is noticed before its stale results are reused.
      {7, R"sql(
ALTER TABLE runs ADD COLUMN agent_files TEXT NOT NULL DEFAULT '{}';
)sql"},
  };
  return kMigrations;
}

}  // namespace eh::db
