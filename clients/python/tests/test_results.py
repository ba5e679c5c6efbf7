"""evalharness_client.results against a real database made by the CLI, and its scores against
what `evalharness report --format json` says about the same database."""

import json
import os
import sqlite3
import unittest

import numpy as np
import pandas as pd
import scipy.stats

from evalharness_client import results

import support

# A few seconds of runs that still give the report everything it distinguishes: two cells of one
# category set (C1 and C3 share the arcade runs), two suites, learning curves, three variants of
# one agent (budgets and observation modes), a rerun of a (task, seed) scored otherwise,
# imported final scores and curves, and a failed run.
PUBLISHED = """agent,task,seed,score,steps,family
published,dmc/cartpole-swingup,0,500,100000,Contrastive
published,dmc/cartpole-swingup,1,600,100000,Contrastive
published,dmc/reacher-easy,0,700,100000,Contrastive
published,dmc/reacher-easy,1,800,100000,Contrastive
"""
CURVES = """agent,task,seed,step,score
random,dmc/cartpole-swingup,0,500,100
random,dmc/cartpole-swingup,0,1000,200
random,dmc/reacher-easy,0,500,10
random,dmc/reacher-easy,0,1000,20
"""
AT = 500  # report --at: cuts the curves, leaves out runs evaluated only later


def _run(ws, *args):
    ws.eh("run", "--agents", "random", "--workers", "1", "--no-report", "--db", ws.path("eh.db"),
          *args)


def _report(ws, *extra):
    r = ws.eh("--db", ws.path("eh.db"), "report", "--format", "json", "--reps", "200",
              "--comparison-reps", "100", *extra)
    return json.loads(r.stdout)


class ResultsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ws = ws = support.Workspace("eh-pyclient-results-")
        cls.db = ws.path("eh.db")
        _run(ws, "--category", "C1", "--seeds", "3", "--steps", "600", "--eval-every", "300",
             "--eval-episodes", "2", "--observation", "state")
        _run(ws, "--category", "C1", "--tasks", "arcade/breakout", "--seeds", "2", "--steps",
             "600", "--eval-every", "300", "--eval-episodes", "2", "--observation", "pixels")
        _run(ws, "--category", "C8", "--tasks", "dmc/cartpole-swingup,dmc/reacher-easy",
             "--seeds", "2", "--steps", "1000", "--eval-every", "500", "--eval-episodes", "1",
             "--observation", "state")
        # The same (task, seed) again with two evaluation episodes, so another score: the
        # evaluation schedule does not make a variant, so the report keeps one of the two runs,
        # the first in (seed, config_hash, id) order.
        _run(ws, "--category", "C8", "--tasks", "dmc/cartpole-swingup", "--seeds", "1",
             "--steps", "1000", "--eval-every", "500", "--eval-episodes", "2", "--observation",
             "state")
        for name, text, source in (("published.csv", PUBLISHED, "Table 1"),
                                   ("curves.csv", CURVES, "curves")):
            with open(ws.path(name), "w", encoding="utf-8") as f:
                f.write(text)
            ws.eh("--db", cls.db, "import", ws.path(name), "--source", source)
        # An agent whose command exits at once: a failed run, counted but never scored.
        ws.eh("run", "--category", "C8", "--tasks", "dmc/cartpole-swingup", "--seeds", "1",
              "--steps", "1000", "--eval-episodes", "1", "--observation", "state", "--workers",
              "1", "--no-report", "--agent-command", "exit 3", "--agent-name", "broken",
              "--db", cls.db, check=False)
        cls.report = _report(ws)
        cls.report_at = _report(ws, "--at", str(AT))
        cls.runs = results.read_runs(cls.db)
        cls.evaluations = results.read_evaluations(cls.db)

    @classmethod
    def tearDownClass(cls):
        cls.ws.close()

    def query(self, sql):
        """Rows of a read-only query through the CLI, as dicts."""
        return json.loads(self.ws.eh("--db", self.db, "query", "--format", "json", sql).stdout)

    # -- the readers -------------------------------------------------------------------------

    def test_read_runs_has_every_run_with_its_properties(self):
        stored = self.query("SELECT id, agent, task, seed, status, source FROM runs ORDER BY id")
        self.assertEqual(self.runs["run_id"].tolist(), [r["id"] for r in stored])
        self.assertEqual(self.runs["status"].tolist(), [r["status"] for r in stored])
        self.assertEqual(self.runs["seed"].tolist(), [r["seed"] for r in stored])
        by_task = self.runs.drop_duplicates("task").set_index("task")
        # C3 takes the arcade games whose Atari namesakes are human optimal or score exploit.
        self.assertEqual(by_task.loc["arcade/breakout", "cells"], ("C1", "C3"))
        self.assertEqual(by_task.loc["arcade/space-invaders", "cells"], ("C1",))
        self.assertEqual(by_task.loc["dmc/reacher-easy", "cells"], ("C8",))
        self.assertEqual(by_task.loc["dmc/reacher-easy", "suite"], "dmc")
        published = self.runs[self.runs["agent"] == "published"]
        self.assertEqual(set(published["imported_source"]), {"Table 1"})
        self.assertEqual(set(published["family"]), {"Contrastive"})
        self.assertTrue(self.runs[self.runs["source"] == "harness"]["imported_source"].isna().all())
        self.assertEqual(self.runs[self.runs["agent"] == "broken"]["status"].tolist(), ["failed"])
        pixels = self.runs[(self.runs["agent"] == "random") & (self.runs["source"] == "harness")
                           & (self.runs["task"] == "arcade/breakout")]
        self.assertEqual(sorted(set(pixels["observation"])), ["pixels", "state"])

    def test_labels_are_the_reports(self):
        labels = set(self.runs["label"])
        for cell in self.report["categories"]:
            for agent in cell["agents"]:
                self.assertIn(agent["agent"], labels)
        # What sets each variant apart: budget and observation among harness runs, the source
        # for the imported curves; the failed external agent has one variant, its bare name.
        self.assertTrue({"random (state) [steps=600]", "random [steps=600]",
                         "random (state) [steps=1000]", "random (imported: curves)", "published",
                         "broken"} <= labels, labels)

    def test_read_evaluations_matches_the_stored_episodes(self):
        stored = self.query("SELECT e.run_id, e.eval_step, AVG(e.return) AS mean, COUNT(*) AS n "
                            "FROM episodes e WHERE e.phase = 'eval' GROUP BY e.run_id, "
                            "e.eval_step ORDER BY e.run_id, e.eval_step")
        points = self.evaluations.dropna(subset=["eval_step"])
        self.assertEqual(len(points), len(stored))
        for (_, row), s in zip(points.iterrows(), stored):
            self.assertEqual((row["run_id"], row["eval_step"], row["episodes"]),
                             (s["run_id"], s["eval_step"], s["n"]))
            self.assertAlmostEqual(row["return"], s["mean"], places=9)
        # Normalised by the task's stored pair; DMC's is return / 1000.
        dmc = points[(points["suite"] == "dmc")]
        np.testing.assert_allclose(dmc["score"], dmc["return"] / 1000, rtol=1e-12, atol=1e-15)
        # Every run appears; the failed one, never evaluated, once without a step.
        self.assertEqual(set(self.evaluations["run_id"]), set(self.runs["run_id"]))
        broken = self.evaluations[self.evaluations["agent"] == "broken"]
        self.assertEqual(len(broken), 1)
        self.assertTrue(broken["eval_step"].isna().all())
        # The last point of each run is marked, and curve points carry the nominal block step.
        last = points[points["last"]]
        self.assertEqual(sorted(last["run_id"]), sorted(set(points["run_id"])))
        arcade = points[(points["suite"] == "arcade") & ~points["at_budget"]]
        self.assertTrue((arcade["step"] == 300).all(), arcade["step"].tolist())

    def test_read_episodes_by_phase(self):
        counts = {r["phase"]: r["n"] for r in
                  self.query("SELECT phase, COUNT(*) AS n FROM episodes GROUP BY phase")}
        train = results.read_episodes(self.db, phase="train")
        evals = results.read_episodes(self.db, phase="eval")
        both = results.read_episodes(self.db)
        self.assertEqual(len(train), counts["train"])
        self.assertEqual(len(evals), counts["eval"])
        self.assertEqual(len(both), counts["train"] + counts["eval"])
        self.assertTrue(train["eval_step"].isna().all())
        self.assertFalse(evals["eval_step"].isna().any())
        # The episode scores average to the evaluation points' scores.
        mean = evals.groupby(["run_id", "eval_step"])["score"].mean()
        points = self.evaluations.dropna(subset=["eval_step"]).set_index(["run_id", "eval_step"])
        np.testing.assert_allclose(mean.sort_index(), points["score"].sort_index(), rtol=1e-12)
        with self.assertRaises(ValueError):
            results.read_episodes(self.db, phase="test")

    # -- score_dict against the report -------------------------------------------------------

    def assert_scores_match(self, report, at, evaluations=None, include_unfinished=False):
        evaluations = self.evaluations if evaluations is None else evaluations
        checked = 0
        for cell in report["categories"]:
            key = "%s/%s" % (cell["id"], cell["suite"])
            for agent in cell["agents"]:
                if not agent["tasks"]:
                    continue  # no scored run (the failed agent): no matrix
                one = evaluations[evaluations["label"] == agent["agent"]]
                scores = results.score_dict(one, key, at=at,
                                            include_unfinished=include_unfinished)
                self.assertEqual(list(scores), [agent["agent"]])
                m = scores[agent["agent"]]
                self.assertEqual(m.shape, (agent["runs_per_task"][0], len(agent["tasks"])))
                for j, task in enumerate(agent["tasks"]):
                    # Exactly the report's numbers, in its order (JSON keeps every bit).
                    self.assertEqual(m[:, j].tolist(), task["scores"], (key, agent["agent"]))
                # rliable's aggregates of the matrix are the report's points.
                metrics = agent["metrics"]
                self.assertAlmostEqual(scipy.stats.trim_mean(m.ravel(), 0.25),
                                       metrics["iqm"]["point"], places=12)
                self.assertAlmostEqual(m.mean(axis=0).mean(), metrics["mean"]["point"], places=12)
                self.assertAlmostEqual(np.median(m.mean(axis=0)), metrics["median"]["point"],
                                       places=12)
                checked += 1
        return checked

    def test_score_dict_is_the_reports_final_scores(self):
        self.assertGreaterEqual(self.assert_scores_match(self.report, "final"), 6)

    def test_score_dict_at_steps_is_report_at(self):
        self.assertGreaterEqual(self.assert_scores_match(self.report_at, AT), 3)
        # At 500 steps only the imported curves have a DMC point.
        c8 = results.score_dict(self.evaluations, "C8", at=AT)
        self.assertEqual(list(c8), ["random (imported: curves)"])
        np.testing.assert_array_equal(c8["random (imported: curves)"], [[0.1, 0.01]])

    def test_score_dict_of_unfinished_runs_is_report_include_unfinished(self):
        # Two runs of the database put back to 'running', as if still going: one with a
        # checkpoint that seals all its evaluations (scored at 600), one whose checkpoint seals
        # only its first (its score at 600 is not known yet: not scored).
        going = self.ws.path("going.db")
        src, dst = sqlite3.connect(self.db), sqlite3.connect(going)
        src.backup(dst)
        src.close()
        # Of two variants (state and pixels), so each row still fills its [runs, tasks] matrix.
        whole, first_only = (dst.execute(
            "SELECT MIN(id) FROM runs WHERE budget_steps = 600 AND config_json LIKE ?",
            ('%%"%s":true%%' % mode,)).fetchone()[0] for mode in ("state", "pixels"))
        self.assertNotEqual(whole, first_only)
        n_evals = dst.execute("SELECT COUNT(*) FROM episodes WHERE run_id = ? AND phase = 'eval'",
                              (whole,)).fetchone()[0]
        self.assertGreater(n_evals, 2)  # an evaluation block and the final evaluation
        for run_id, sealed in ((whole, n_evals), (first_only, 2)):
            dst.execute("UPDATE runs SET status = 'running' WHERE id = ?", (run_id,))
            dst.execute("INSERT INTO checkpoints (run_id, env_steps, path, created_at, "
                        "train_episodes, eval_episodes) VALUES (?, 600, 'p', 0, 0, ?)",
                        (run_id, sealed))
        dst.commit()
        dst.close()
        report = json.loads(self.ws.eh(
            "--db", going, "report", "--format", "json", "--reps", "200", "--comparison-reps",
            "100", "--at", "600", "--include-unfinished").stdout)
        said = [w for w in report["warnings"] if "--include-unfinished" in w]
        self.assertEqual(len(said), 1, report["warnings"])
        self.assertTrue(said[0].endswith("run %d" % whole), said[0])
        evaluations = results.read_evaluations(going)
        marked = evaluations[evaluations["run_id"] == first_only]
        self.assertEqual(marked["sealed"].tolist(), [True, False])
        self.assertGreaterEqual(
            self.assert_scores_match(report, 600, evaluations, include_unfinished=True), 3)
        with self.assertRaises(ValueError):
            results.score_dict(evaluations, "C1/arcade", include_unfinished=True)

    def test_score_dict_of_a_whole_cell(self):
        c8 = results.score_dict(self.evaluations, "C8")
        report = next(c for c in self.report["categories"] if c["id"] == "C8")
        scored = [a["agent"] for a in report["agents"] if a["tasks"]]
        self.assertEqual(list(c8), sorted(scored))
        self.assertNotIn("broken", c8)
        # The rerun is left out: two runs per task, as in the report, which says so.
        label = "random (state) [steps=1000]"
        self.assertEqual(c8[label].shape, (2, 2))
        self.assertTrue(any("left out as a second run" in w for w in self.report["warnings"]),
                        self.report["warnings"])
        twins = self.evaluations[(self.evaluations["label"] == label) & self.evaluations["last"]
                                 & (self.evaluations["task"] == "dmc/cartpole-swingup")
                                 & (self.evaluations["seed"] == 0)]
        self.assertEqual(len(twins), 2)
        self.assertNotEqual(twins["score"].iloc[0], twins["score"].iloc[1])
        kept = twins.sort_values(["config_hash", "run_id"]).iloc[0]
        self.assertEqual(c8[label][0, 0], kept["score"])  # cartpole-swingup sorts first
        # C1/arcade mixes a variant run on breakout only with ones on every game: rliable needs
        # one task set, so the whole cell is refused, saying which variant lacks what.
        with self.assertRaisesRegex(ValueError, r"random \[steps=600\] has no scored run on "
                                                r"arcade/asterix"):
            results.score_dict(self.evaluations, "C1")
        c1 = results.score_dict(self.evaluations, "C1", tasks=["arcade/breakout"])
        self.assertEqual(c1["random [steps=600]"].shape, (2, 1))
        self.assertEqual(c1["random (state) [steps=600]"].shape, (3, 1))

    def test_user_categories_file(self):
        # A user cell over both suites: two report cells, C9/arcade and C9/dmc.
        path = self.ws.path("categories.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump({"categories": [{"id": "C9", "description": "everything unaugmented",
                                       "where": {"distractor": "none",
                                                 "augmentation": "none"}}]}, f)
        evals = results.read_evaluations(self.db, categories_file=path)
        self.assertTrue(all("C9" in c for c in evals["cells"]))
        r = self.ws.eh("--db", self.db, "--categories-file", path, "report", "--category", "C9",
                       "--format", "json", "--reps", "200", "--comparison-reps", "100")
        report = json.loads(r.stdout)
        self.assertEqual(sorted(c["suite"] for c in report["categories"]), ["arcade", "dmc"])
        with self.assertRaisesRegex(ValueError, "suites arcade, dmc"):
            results.score_dict(evals, "C9")
        dmc = next(c for c in report["categories"] if c["suite"] == "dmc")
        scores = results.score_dict(evals, "C9/dmc")
        for agent in dmc["agents"]:
            if agent["tasks"]:
                for j, task in enumerate(agent["tasks"]):
                    self.assertEqual(scores[agent["agent"]][:, j].tolist(), task["scores"])
        with self.assertRaisesRegex(ValueError, "already defined"):
            results.read_runs(self.db, categories_file=os.path.join(
                support.SOURCE_DIR, "categories", "data", "categories.json"))

    def test_a_user_cell_is_read_from_the_database_without_its_file(self):
        # The binary stores each cell a run was made under; the client reads cells from the
        # database alone, as a report without --categories-file does.
        ws = support.Workspace("eh-pyclient-cells-")
        try:
            path = ws.path("mine.json")
            with open(path, "w", encoding="utf-8") as f:
                json.dump({"categories": [{"id": "MINE", "where": {
                    "suite": "dmc", "tasks": ["dmc/cartpole-swingup"], "distractor": "none",
                    "augmentation": "none"}}]}, f)
            db = ws.path("eh.db")
            ws.eh("--categories-file", path, "run", "--category", "MINE", "--agents", "random",
                  "--seeds", "1", "--steps", "1000", "--eval-every", "0", "--eval-episodes",
                  "1", "--observation", "state", "--workers", "1", "--no-report", "--db", db)
            runs = results.read_runs(db)
            self.assertEqual(runs["cells"][0], ("C8", "MINE"))
            r = ws.eh("--db", db, "report", "--category", "MINE", "--format", "json", "--reps",
                      "200", "--comparison-reps", "100")
            report = json.loads(r.stdout)
            scores = results.score_dict(results.read_evaluations(db), "MINE")
            task = report["categories"][0]["agents"][0]["tasks"][0]
            self.assertEqual(scores["random"][:, 0].tolist(), task["scores"])
            # One id, two meanings: the binary refuses to run a second definition into it.
            with open(path, "w", encoding="utf-8") as f:
                json.dump({"categories": [{"id": "MINE", "where": {"tasks": [
                    "dmc/cheetah-run"]}}]}, f)
            again = ws.eh("--categories-file", path, "run", "--category", "MINE", "--agents",
                          "random", "--seeds", "1", "--steps", "1000", "--no-report", "--db", db,
                          check=False)
            self.assertEqual(again.returncode, 2)
            self.assertIn("stored in this database with another definition", again.stderr)
        finally:
            ws.close()

    def test_the_stored_builtin_cells_are_the_binarys(self):
        con = results._snapshot(self.db)
        try:
            stored = results.load_categories(con)
        finally:
            con.close()
        with open(os.path.join(support.SOURCE_DIR, "categories", "data", "categories.json"),
                  encoding="utf-8") as f:
            source = results._parse_categories(json.load(f), "builtin")
        self.assertEqual(stored, source)

    def test_score_dict_refuses_what_it_cannot_answer(self):
        with self.assertRaisesRegex(ValueError, "no run"):
            results.score_dict(self.evaluations, "C4")
        with self.assertRaisesRegex(ValueError, "no run"):
            results.score_dict(self.evaluations, "C8/arcade")
        with self.assertRaises(ValueError):
            results.score_dict(self.evaluations, "C8", at="last")
        with self.assertRaises(KeyError):
            results.score_dict(self.runs.drop(columns=["cells"]), "C8")

    # -- opening the file --------------------------------------------------------------------

    def test_reads_a_live_wal_database_without_changing_it(self):
        con = results.connect(self.db)
        try:
            self.assertEqual(con.execute("PRAGMA journal_mode").fetchone()[0], "wal")
        finally:
            con.close()
        writer = sqlite3.connect(self.db, isolation_level=None)
        try:
            # A committed transaction that is still in the WAL only (the writer stays open, so
            # nothing folds it into the main file), then a writer holding the write lock with
            # more uncommitted, as a running `evalharness run` does. The meta table is one no
            # reader here looks at, so the runs read below are unchanged.
            writer.execute("INSERT INTO meta (key, value) VALUES ('client-test', 'committed')")
            self.assertGreater(os.path.getsize(self.db + "-wal"), 0)
            writer.execute("BEGIN IMMEDIATE")
            writer.execute("UPDATE meta SET value = 'uncommitted' WHERE key = 'client-test'")
            pd.testing.assert_frame_equal(results.read_runs(self.db), self.runs)
            con = results.connect(self.db)
            try:
                self.assertEqual(con.execute("SELECT value FROM meta WHERE key = 'client-test'")
                                 .fetchone()[0], "committed")
                with self.assertRaises(sqlite3.OperationalError):
                    con.execute("DELETE FROM runs")
            finally:
                con.close()
            writer.execute("ROLLBACK")
        finally:
            writer.close()

    def test_missing_file_is_not_created(self):
        missing = self.ws.path("no-such.db")
        with self.assertRaises(FileNotFoundError):
            results.read_runs(missing)
        self.assertFalse(os.path.exists(missing))
        with self.assertRaises(IsADirectoryError):
            results.read_runs(self.ws.dir)


if __name__ == "__main__":
    unittest.main()
