"""A results database as pandas DataFrames, and rliable's score dicts, scored as
``evalharness report`` scores them (docs/python.md).

Every reader opens the database read-only (a ``file:...?mode=ro`` URI), so it can read a database
that a running ``evalharness run`` is writing (WAL mode: readers never block the writer and see
its last committed transaction), and it can never change the file.

What the report does is restated here and must stay in step with it:

- normalisation (reports/report.cc, categories/properties.h): each episode's return becomes
  ``(return - random) / (reference - random)`` with the pair stored in the database's ``tasks``
  table, and an evaluation point's score is the mean of its episodes' normalised returns;
- a run's score is its last evaluation point (largest ``eval_step``); only ``done`` runs count,
  unless ``include_unfinished`` (``report --include-unfinished``, reports/report_scoring.cc)
  scores a pending or running run at ``at`` from the evaluations its newest checkpoint seals,
  once they reach the evaluation block of ``at``;
- cells (categories/category.cc): a run belongs to every category whose predicates its task's
  tags and its pipeline satisfy; a report cell is a category restricted to one suite;
- rows (reports/variants.cc): one row per variant of an agent, labelled by what sets it apart
  from the agent's other variants in the database ("sac [batch_size=128]", "sac (state)");
- a row counts one run per (task, pipeline, seed): the first in (seed, config_hash, id) order.
"""

import json
import math
import os
import sqlite3
import urllib.parse

import numpy as np

try:
    import pandas as pd
except ImportError as e:  # the agent side of the package needs numpy only
    raise ImportError(
        "evalharness_client.results needs pandas: install python3-pandas (Debian) or the "
        "package's 'results' extra (pip install 'evalharness-client[results]')") from e

# Suites compiled into the binary; a task of any other suite was registered by a user
# (`tasks register`), which changes how cells with per-suite instances select it.
BUILTIN_SUITES = ("dmc", "ale", "arcade")

# The text forms the binary accepts (categories/properties.h); a run with another value is left
# out of every cell, as the report leaves it out.
ACTION_TYPES = ("discrete", "continuous")
REWARD_DENSITIES = ("dense", "dense+", "sparse")
DISTRACTORS = ("none", "natural-video")
CENTRINGS = ("centred", "off-centre", "zoomed-out")
AUGMENTATIONS = ("none", "crop", "flip", "rotate", "shift", "intensity", "shift+intensity")

# The variant dimensions that are not agent_config keys, in the order labels name them.
FIXED_VARIANT_DIMS = ("version", "steps", "source", "render", "observation")

_IMPORT_PREFIX = "import:"

# The run columns repeated on every evaluation and episode row.
_KEY_COLUMNS = ["run_id", "label", "agent", "family", "version", "task", "suite", "seed",
                "distractor", "centring", "augmentation", "observation", "render", "budget_steps",
                "eval_every", "status", "source", "imported_source", "cells", "config_hash"]


# ---------------------------------------------------------------------------------------------
# Opening the database


def connect(db):
    """Opens the results database at path ``db`` read-only and returns the sqlite3 connection."""
    path = os.path.abspath(os.fspath(db))
    if os.path.isdir(path):
        # The CLI reads a folder of shards by merging them in memory; this module reads one file.
        raise IsADirectoryError("%s is a directory; give one results database (evalharness merge "
                                "folds shards into one)" % path)
    if not os.path.exists(path):
        # mode=ro never creates a file, but its error ("unable to open database file") says less.
        raise FileNotFoundError("no results database at %s" % path)
    uri = "file:%s?mode=ro" % urllib.parse.quote(path)
    # A WAL database is read through its -shm file, which a reader creates when no writer has;
    # where the folder is read-only it cannot, so the file is read as immutable, as the CLI does.
    if not os.access(os.path.dirname(path), os.W_OK) and not os.path.exists(path + "-shm"):
        uri += "&immutable=1"
    # Transactions are the readers' own (_snapshot), so several queries see one state of a live
    # database.
    con = sqlite3.connect(uri, uri=True, timeout=60, isolation_level=None)
    try:
        version = con.execute("PRAGMA user_version").fetchone()[0]
    except sqlite3.DatabaseError as e:
        con.close()
        raise sqlite3.DatabaseError("%s is not a results database: %s" % (path, e)) from e
    if version < 1:
        con.close()
        raise sqlite3.DatabaseError("%s is not a results database (no evalharness schema)" % path)
    return con


def _snapshot(db):
    # One read transaction for all of a reader's queries: a run that finishes between reading
    # the runs and their episodes would otherwise be seen half done.
    con = connect(db)
    try:
        con.execute("BEGIN")
    except BaseException:
        con.close()
        raise
    return con


def _columns(con, table):
    return {row[1] for row in con.execute("PRAGMA table_info(%s)" % table)}


# ---------------------------------------------------------------------------------------------
# Categories (cells)


def _string_list(where, key, here):
    v = where.get(key)
    if v is None:
        return []
    if isinstance(v, str):
        return [v]
    if isinstance(v, list) and all(isinstance(x, str) for x in v):
        return list(v)
    raise ValueError("%s: '%s' must be a string or a list of strings" % (here, key))


def _enum_list(where, key, here, allowed):
    values = _string_list(where, key, here)
    for v in values:
        if v not in allowed:
            raise ValueError("%s: '%s': unknown value '%s' (one of %s)"
                             % (here, key, v, ", ".join(allowed)))
    return values


def _parse_categories(doc, origin):
    if not isinstance(doc, dict) or not isinstance(doc.get("categories"), list):
        raise ValueError("%s: expected an object with a 'categories' list" % origin)
    cells = []
    for i, j in enumerate(doc["categories"]):
        here = "%s: categories[%d]" % (origin, i)
        if not isinstance(j, dict) or not isinstance(j.get("id"), str):
            raise ValueError(here + ": each category needs a string 'id'")
        here += " (%s)" % j["id"]
        where = j.get("where", {})
        if not isinstance(where, dict):
            raise ValueError(here + ": 'where' must be an object")
        known = ("suite", "action_type", "reward_density", "group", "tasks", "distractor",
                 "centring", "augmentation")
        for key in where:
            if key not in known:
                raise ValueError("%s: unknown predicate '%s'" % (here, key))
        cell = {
            "id": j["id"],
            "suites": _string_list(where, "suite", here),
            "action_types": _enum_list(where, "action_type", here, ACTION_TYPES),
            "reward_densities": _enum_list(where, "reward_density", here, REWARD_DENSITIES),
            "groups": _string_list(where, "group", here),
            "tasks": _string_list(where, "tasks", here),
            "distractors": _enum_list(where, "distractor", here, DISTRACTORS),
            "centrings": _enum_list(where, "centring", here, CENTRINGS),
            "augmentations": _enum_list(where, "augmentation", here, AUGMENTATIONS),
            "instances": [],
        }
        instances = j.get("instances", [])
        if not isinstance(instances, list):
            raise ValueError(here + ": 'instances' must be a list")
        for k, inst in enumerate(instances):
            ihere = "%s: instances[%d]" % (here, k)
            if not isinstance(inst, dict) or not isinstance(inst.get("suite"), str):
                raise ValueError(ihere + ": each instance needs a string 'suite'")
            cell["instances"].append({
                "suite": inst["suite"],
                "action_types": _enum_list(inst, "action_type", ihere, ACTION_TYPES),
                "reward_densities": _enum_list(inst, "reward_density", ihere, REWARD_DENSITIES),
                "groups": _string_list(inst, "group", ihere),
                "tasks": _string_list(inst, "tasks", ihere),
            })
        if any(c["id"] == cell["id"] for c in cells):
            raise ValueError("%s: category id '%s' defined twice" % (origin, cell["id"]))
        cells.append(cell)
    return cells


def load_categories(con, categories_file=None):
    """The cells stored in the database behind ``con`` (the built-ins C1–C8 and every user cell
    a run was made or imported under, as the binary stored them), plus those of a categories
    file, as parsed dicts; a cell the file defines replaces the stored one of its id, as in the
    binary."""
    try:
        # Built-ins first, as the binary lists them (C1 ... C8), then the user cells by id.
        stored = con.execute("SELECT id, origin, definition FROM cells "
                             "ORDER BY origin != 'builtin', id").fetchall()
    except sqlite3.OperationalError as e:
        raise ValueError(
            "the database holds no cell definitions (it was last written by an evalharness "
            "older than schema 6); a run or an import into it with this version stores them"
        ) from e
    user = []
    if categories_file is not None:
        with open(categories_file, encoding="utf-8") as f:
            user = _parse_categories(json.load(f), os.fspath(categories_file))
    cells = []
    for cell_id, origin, definition in stored:
        if any(c["id"] == cell_id for c in user):
            if origin == "builtin":
                raise ValueError("%s: category id '%s' is already defined (builtin)"
                                 % (categories_file, cell_id))
            continue
        cells += _parse_categories({"categories": [json.loads(definition)]},
                                   "stored cell from %s" % origin)
    return cells + user


def _allows(allowed, value):
    return not allowed or value in allowed


def _any_group(allowed, groups):
    return not allowed or any(g in allowed for g in groups)


def _instance_selects_task(inst, task):
    return (task["suite"] == inst["suite"] and _allows(inst["action_types"], task["action_type"])
            and _allows(inst["reward_densities"], task["reward_density"])
            and _allows(inst["tasks"], task["name"]) and _any_group(inst["groups"], task["groups"]))


def _instance_selects_tags(inst, task):
    return (not inst["tasks"] and _allows(inst["action_types"], task["action_type"])
            and _allows(inst["reward_densities"], task["reward_density"])
            and _any_group(inst["groups"], task["groups"]))


def _selects_task(cell, task):
    if not (_allows(cell["suites"], task["suite"])
            and _allows(cell["action_types"], task["action_type"])
            and _allows(cell["reward_densities"], task["reward_density"])
            and _allows(cell["tasks"], task["name"])):
        return False
    if cell["instances"]:
        own = [i for i in cell["instances"] if i["suite"] == task["suite"]]
        if own:
            if not _instance_selects_task(own[0], task):
                return False
        elif task["suite"] in BUILTIN_SUITES or not any(
                _instance_selects_tags(i, task) for i in cell["instances"]):
            # A built-in suite the cell does not instantiate stays out; a user's suite stands in
            # for any instance whose tags its task carries.
            return False
    return _any_group(cell["groups"], task["groups"])


def _cells_of(cells, task, distractor, centring, augmentation):
    if task is None or distractor not in DISTRACTORS or centring not in CENTRINGS \
            or augmentation not in AUGMENTATIONS:
        return ()
    return tuple(c["id"] for c in cells
                 if _selects_task(c, task) and _allows(c["distractors"], distractor)
                 and _allows(c["centrings"], centring)
                 and _allows(c["augmentations"], augmentation))


def _read_tasks(con):
    """Task name -> its stored tags and normalisation, for rows the report could use."""
    tasks = {}
    for name, suite, action_type, density, groups_json, lo, hi, source in con.execute(
            "SELECT name, suite, action_type, reward_density, groups_json, norm_random, "
            "norm_reference, norm_source FROM tasks"):
        try:
            groups = json.loads(groups_json)
        except ValueError:
            groups = []
        # The report cannot place a task whose tags do not parse, nor normalise by a zero range.
        if action_type not in ACTION_TYPES or density not in REWARD_DENSITIES or hi == lo:
            continue
        tasks[name] = {"name": name, "suite": suite, "action_type": action_type,
                       "reward_density": density,
                       "groups": [g for g in groups if isinstance(g, str)]
                       if isinstance(groups, list) else [],
                       "random": float(lo), "reference": float(hi), "norm_source": source}
    return tasks


# ---------------------------------------------------------------------------------------------
# Variants and their labels


def _json_text(v):
    # nlohmann's dump(): compact, keys sorted, non-ASCII as is. Floats print as Python's repr,
    # which agrees with it except from 1e15 to 1e16 in magnitude (nlohmann writes "1e+15").
    return json.dumps(v, separators=(",", ":"), sort_keys=True, ensure_ascii=False)


def _config(config_json):
    try:
        j = json.loads(config_json)
    except ValueError:
        return {}
    return j if isinstance(j, dict) else {}


def _observation(config):
    o = config.get("observation")
    if not isinstance(o, dict):
        return None
    pixels, state = o.get("pixels") is True, o.get("state") is True
    return "pixels+state" if pixels and state else "state" if state else "pixels"


def _dims_of(version, budget_steps, source, config):
    d = {}
    if version:
        d["version"] = version
    d["steps"] = str(budget_steps)
    d["source"] = source[len(_IMPORT_PREFIX):] if source.startswith(_IMPORT_PREFIX) else source
    render = config.get("render")
    if isinstance(render, str):
        d["render"] = render
    observation = _observation(config)
    if observation is not None:
        d["observation"] = observation
    agent_config = config.get("agent_config")
    if isinstance(agent_config, dict):
        for k, v in agent_config.items():
            if k not in FIXED_VARIANT_DIMS:  # a config key cannot shadow a fixed dimension
                d[k] = v if isinstance(v, str) else _json_text(v)
    return d


def _label(agent, dims, shown, explicit_pixels):
    suffix, parts = "", []
    for k in shown:
        if k not in dims:
            continue
        if k == "observation" and not explicit_pixels:
            if dims[k] != "pixels":
                suffix = " (%s)" % dims[k]
            continue
        parts.append("%s=%s" % (k, dims[k]))
    label = agent + suffix
    if parts:
        label += " [%s]" % ", ".join(parts)
    return label


def _labels_of(name, group):
    if len(group) == 1:
        return {next(iter(group)): name}
    dicts = [dict(v) for v in group]
    keys = sorted({k for d in dicts for k in d})
    differing = {k for k in keys if len({d.get(k, None) for d in dicts}) > 1}
    shown = [k for k in FIXED_VARIANT_DIMS if k in differing]
    shown += sorted(k for k in differing if k not in shown)
    plain = [_label(name, d, shown, False) for d in dicts]
    clash = len(set(plain)) < len(plain)
    return {v: _label(name, d, shown, clash) for v, d in zip(group, dicts)}


def variant_labels(runs):
    """The report's row label of every run in ``runs`` (a read_runs frame), as a Series by index.

    An agent's labels say what sets each of its variants apart from its other variants among
    ``runs``; read_runs labels a whole database, as the report does."""
    dims = {}
    variants = {}
    for idx, r in runs.iterrows():
        d = _dims_of(r["version"], r["budget_steps"], r["source"], _config(r["config_json"]))
        frozen = tuple(sorted(d.items()))
        dims[idx] = (r["agent"], frozen)
        variants.setdefault(r["agent"], set()).add(frozen)
    label_of = {}
    for agent, group in variants.items():
        # Harness runs and imported ones are labelled apart: how an import was stored (version
        # "imported", no render or observation) is not what differs between methods.
        by_source = {}
        for v in group:
            source = dict(v).get("source", "harness")
            by_source.setdefault("" if source == "harness" else source, set()).add(v)
        for source, members in by_source.items():
            name = agent if not source or len(by_source) == 1 else \
                "%s (imported: %s)" % (agent, source)
            for v, label in _labels_of(name, members).items():
                label_of[(agent, v)] = label
    return pd.Series({idx: label_of[key] for idx, key in dims.items()}, dtype=object,
                     index=runs.index)


# ---------------------------------------------------------------------------------------------
# The readers


def _read_runs(con, categories):
    cols = _columns(con, "runs")
    warning = "warning" if "warning" in cols else "'' AS warning"  # schema version 5
    q = ("SELECT id, agent, agent_version, task, distractor, centring, augmentation, seed, "
         "budget_steps, eval_every, eval_episodes, config_hash, config_json, source, status, "
         "error, %s, host, threads, attempts, created_at, started_at, ended_at FROM runs "
         "ORDER BY id" % warning)
    names = ["run_id", "agent", "version", "task", "distractor", "centring", "augmentation",
             "seed", "budget_steps", "eval_every", "eval_episodes", "config_hash", "config_json",
             "source", "status", "error", "warning", "host", "threads", "attempts", "created_at",
             "started_at", "ended_at"]
    runs = pd.DataFrame(con.execute(q).fetchall(), columns=names)
    tasks = _read_tasks(con)
    family = {}
    # The report keeps, per agent name, the family of its last version (by name, version) that
    # has one.
    for name, fam in con.execute("SELECT name, family FROM agents ORDER BY name, version"):
        if fam:
            family[name] = fam
    configs = [_config(c) for c in runs["config_json"]]
    task_rows = [tasks.get(t) for t in runs["task"]]
    runs["family"] = [family.get(a) for a in runs["agent"]]
    runs["suite"] = [t["suite"] if t else name.split("/", 1)[0]
                     for t, name in zip(task_rows, runs["task"])]
    runs["observation"] = [_observation(c) for c in configs]
    runs["render"] = [c.get("render") if isinstance(c.get("render"), str) else None
                      for c in configs]
    runs["agent_config"] = [_json_text(c.get("agent_config", {})) for c in configs]
    runs["imported_source"] = [s[len(_IMPORT_PREFIX):] if s.startswith(_IMPORT_PREFIX) else None
                               for s in runs["source"]]
    runs["cells"] = [_cells_of(categories, t, d, c, a) for t, d, c, a in
                     zip(task_rows, runs["distractor"], runs["centring"], runs["augmentation"])]
    runs["norm_random"] = [t["random"] if t else math.nan for t in task_rows]
    runs["norm_reference"] = [t["reference"] if t else math.nan for t in task_rows]
    runs["label"] = variant_labels(runs) if len(runs) else pd.Series(dtype=object)
    order = ["run_id", "label", "agent", "family", "version", "task", "suite", "seed",
             "distractor", "centring", "augmentation", "observation", "render", "agent_config",
             "budget_steps", "eval_every", "eval_episodes", "status", "source", "imported_source",
             "cells", "norm_random", "norm_reference", "config_hash", "config_json", "error",
             "warning", "host", "threads", "attempts", "created_at", "started_at", "ended_at"]
    return runs[order]


def read_runs(db, categories_file=None):
    """One row per run of the database at ``db``: its agent, variant label, task, pipeline and
    cells (category ids: the cells stored in the database, and ``categories_file``'s), status
    and settings."""
    con = _snapshot(db)
    try:
        return _read_runs(con, load_categories(con, categories_file))
    finally:
        con.close()


def _nominal_step(budget, eval_every, eval_step):
    # Curves are keyed by evaluation block, not the exact step a block began at (which depends
    # on episode lengths); the final evaluation, at or past the budget, by the budget.
    if eval_every <= 0 or eval_step >= budget:
        return budget, True
    return eval_step // eval_every * eval_every, False


def _sealed_counts(con):
    """run id -> evaluation episodes its newest checkpoint (largest env_steps, then newest)
    counts: a resume deletes and replays those after it, so only the ones before are final."""
    if "eval_episodes" not in _columns(con, "checkpoints"):
        return {}  # a database from before checkpoints counted their episodes
    sealed = {}
    for run_id, count in con.execute("SELECT run_id, eval_episodes FROM checkpoints "
                                     "ORDER BY run_id, env_steps, created_at"):
        sealed[run_id] = count  # the last row of a run is its newest
    return {r: c for r, c in sealed.items() if c >= 0}


def read_evaluations(db, categories_file=None):
    """One row per evaluation point of each run (mean raw ``return`` and normalised ``score`` of
    its eval episodes, and whether the run's newest checkpoint ``sealed`` them), plus one row
    with no step for each run that has no evaluation."""
    con = _snapshot(db)
    try:
        runs = _read_runs(con, load_categories(con, categories_file))
        rows = con.execute("SELECT run_id, eval_step, return, idx FROM episodes "
                           "WHERE phase = 'eval' ORDER BY run_id, idx").fetchall()
        sealed_counts = _sealed_counts(con)
    finally:
        con.close()
    norm = {r: (lo, hi) for r, lo, hi in
            zip(runs["run_id"], runs["norm_random"], runs["norm_reference"])}
    # Summed one episode at a time in index order, normalised first, exactly as the report's
    # EvalScores does, so a run's score here is the report's to the last bit.
    acc = {}
    for run_id, eval_step, ret, idx in rows:
        step = -1 if eval_step is None else eval_step
        lo, hi = norm.get(run_id, (math.nan, math.nan))
        a = acc.setdefault(run_id, {}).setdefault(step, [0.0, 0.0, 0, idx])
        a[0] += (ret - lo) / (hi - lo)
        a[1] += ret
        a[2] += 1
        a[3] = max(a[3], idx)
    out = []
    for r in runs[_KEY_COLUMNS].itertuples(index=False):
        points = acc.get(r.run_id)
        if not points:
            out.append(r + (pd.NA, pd.NA, False, False, 0, math.nan, math.nan, False))
            continue
        last = max(points)
        sealed_count = sealed_counts.get(r.run_id, -1)
        for step in sorted(points):
            score_sum, return_sum, n, last_idx = points[step]
            nominal, at_budget = _nominal_step(r.budget_steps, r.eval_every, step)
            out.append(r + (step, nominal, at_budget, step == last, n, return_sum / n,
                            score_sum / n, last_idx < sealed_count))
    frame = pd.DataFrame(out, columns=_KEY_COLUMNS + [
        "eval_step", "step", "at_budget", "last", "episodes", "return", "score", "sealed"])
    frame["eval_step"] = frame["eval_step"].astype("Int64")
    frame["step"] = frame["step"].astype("Int64")
    return frame


def read_episodes(db, phase=None, categories_file=None):
    """One row per episode (``phase`` "train", "eval" or None for both) with its run's columns,
    raw ``return`` and normalised ``score``."""
    if phase not in (None, "train", "eval"):
        raise ValueError("phase must be 'train', 'eval' or None, not %r" % (phase,))
    con = _snapshot(db)
    try:
        runs = _read_runs(con, load_categories(con, categories_file))
        q = ("SELECT run_id, phase, idx, eval_step, env_steps, return, length, wall_s "
             "FROM episodes")
        args = ()
        if phase is not None:
            q += " WHERE phase = ?"
            args = (phase,)
        episodes = pd.DataFrame(con.execute(q + " ORDER BY run_id, phase DESC, idx",
                                            args).fetchall(),
                                columns=["run_id", "phase", "idx", "eval_step", "env_steps",
                                         "return", "length", "wall_s"])
    finally:
        con.close()
    episodes["eval_step"] = episodes["eval_step"].astype("Int64")
    frame = episodes.merge(runs[_KEY_COLUMNS + ["norm_random", "norm_reference"]], on="run_id",
                           how="left", validate="many_to_one")
    # Elementwise, the same two IEEE operations per episode as the report's normalisation.
    frame["score"] = (frame["return"] - frame["norm_random"]) / \
        (frame["norm_reference"] - frame["norm_random"])
    return frame[_KEY_COLUMNS + ["phase", "idx", "eval_step", "env_steps", "return", "score",
                                 "length", "wall_s"]]


# ---------------------------------------------------------------------------------------------
# rliable's input


def _cell_rows(evaluations, cell):
    cell_id, _, suite = cell.partition("/")
    inside = evaluations[[cell_id in c for c in evaluations["cells"]]]
    suites = sorted(set(inside["suite"]))
    if suite:
        inside = inside[inside["suite"] == suite]
    elif len(suites) > 1:
        raise ValueError("cell %s holds runs of suites %s, which the report never pools: name one, "
                         "e.g. %s/%s" % (cell_id, ", ".join(suites), cell_id, suites[0]))
    if inside.empty:
        raise ValueError("no run of these evaluations belongs to cell %s" % cell)
    return inside


def score_dict(evaluations, cell, at="final", tasks=None, include_unfinished=False):
    """The normalised scores of cell ``cell`` ("C8" or "C1/arcade") as rliable takes them:
    ``{label: ndarray [runs, tasks]}``, each run scored at ``at`` as ``evalharness report``
    (``"final"``: its last evaluation; an int: its last at or below that many env steps, as
    ``--at``). ``include_unfinished`` (with an int ``at``, as ``--include-unfinished``) also
    scores pending and running runs there, from their sealed evaluations once those reach the
    evaluation block of ``at``.

    Columns are ``tasks`` (default: every task of the cell, sorted by name, the report's order);
    rows are the runs in (seed, config_hash, run id) order, the order of the report's
    per-task ``scores``. A label whose runs do not fill that matrix (a missing task, unequal
    run counts per task) is a ValueError saying so, since rliable needs one."""
    if not (at == "final" or (isinstance(at, (int, np.integer)) and not isinstance(at, bool)
                              and at >= 0)):
        raise ValueError("at must be 'final' or a number of env steps, not %r" % (at,))
    if include_unfinished and at == "final":
        raise ValueError("include_unfinished scores unfinished runs at a step they have passed: "
                         "give at= too")
    needed = {"run_id", "label", "task", "suite", "seed", "distractor", "centring",
              "augmentation", "status", "cells", "config_hash", "eval_step", "score"}
    if include_unfinished:
        needed |= {"step", "sealed"}
    missing = needed - set(evaluations.columns)
    if missing:
        raise KeyError("evaluations lack column(s) %s: pass a read_evaluations frame"
                       % ", ".join(sorted(missing)))
    inside = _cell_rows(evaluations, cell)
    points = {}
    sealed = {}  # run id -> its sealed points (eval_step, score, nominal step)
    has_sealed = "sealed" in inside.columns and "step" in inside.columns
    for row in inside.itertuples(index=False):
        if row.eval_step is pd.NA:
            continue
        points.setdefault(row.run_id, []).append((int(row.eval_step), float(row.score)))
        if has_sealed and row.sealed:
            sealed.setdefault(row.run_id, []).append(
                (int(row.eval_step), float(row.score), int(row.step)))
    runs = inside.drop_duplicates("run_id")
    runs = runs.sort_values(["seed", "config_hash", "run_id"])
    seen = set()
    scores = {}  # label -> task -> scores in visit order
    for r in runs.itertuples(index=False):
        # One run per (task, pipeline, seed) and variant: the first visited, whatever its status.
        key = (r.label, r.task, r.distractor, r.centring, r.augmentation, r.seed)
        if key in seen:
            continue
        seen.add(key)
        if r.status == "done":
            evals = sorted(points.get(r.run_id, []))
        elif include_unfinished and r.status in ("pending", "running"):
            kept = sealed.get(r.run_id, [])
            if not any(nominal >= at for _, _, nominal in kept):
                continue  # a score at `at` not known yet: counted unfinished by the report
            evals = sorted((step, score) for step, score, _ in kept)
        else:
            continue
        if at != "final":
            evals = [p for p in evals if p[0] <= at]
        if not evals or not math.isfinite(evals[-1][1]):
            continue  # the report counts these (failed, invalid or left out by --at), not scores
        scores.setdefault(r.label, {}).setdefault(r.task, []).append(evals[-1][1])
    columns = sorted(set(inside["task"])) if tasks is None else list(tasks)
    out = {}
    for label in sorted(scores):
        by_task = scores[label]
        lacking = [t for t in columns if t not in by_task]
        if lacking:
            raise ValueError("%s has no scored run on %s in cell %s: rliable needs the same tasks "
                             "for every agent (drop it from the evaluations, or pass tasks=)"
                             % (label, ", ".join(lacking), cell))
        counts = {t: len(by_task[t]) for t in columns}
        if len(set(counts.values())) > 1:
            raise ValueError("%s has unequal run counts per task in cell %s (%s): rliable needs "
                             "a [runs, tasks] matrix" % (label, cell, ", ".join(
                                 "%s: %d" % kv for kv in counts.items())))
        out[label] = np.array([by_task[t] for t in columns], dtype=np.float64).T
    return out
