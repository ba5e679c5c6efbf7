"""scripts/reproduction_bar.py on hand-built tables whose counts are worked out below."""

import csv
import io
import os
import sys
import tempfile
import unittest
from contextlib import redirect_stdout

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import reproduction_bar as bar  # noqa: E402


FOLDER = tempfile.TemporaryDirectory()


def tearDownModule():
    FOLDER.cleanup()


def table(rows):
    """A CSV file of (seed, step, score) rows in the module's temporary folder."""
    f = tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False, newline="", dir=FOLDER.name)
    w = csv.writer(f)
    w.writerow(["agent", "task", "seed", "step", "score"])
    for seed, step, score in rows:
        w.writerow(["drq", "dmc/cartpole-swingup", seed, step, score])
    f.close()
    return f.name


# Six seeds scoring 10, 20, ..., 60 at both steps.
SIX = [(s, t, 10.0 * (s + 1)) for s in range(6) for t in (1000, 2000)]


class ReproductionBar(unittest.TestCase):
    def test_leave_one_out_and_subsets(self):
        points = bar.read_points(table(SIX))
        loo, n, passing, subsets = bar.calibrate(points, [1000, 2000], 2)
        # The lowest and the highest seed are outside the others' range: 4 of 6 inside.
        self.assertEqual((loo, n), (4, 6))
        # A pair passes the range check only when it leaves both extremes among the rest: the
        # 6 pairs of seeds 1-4. Each also passes the mean check: the rest's sd is 21.6 (e.g.
        # 10, 40, 50, 60), its se 10.8, and every such pair's mean is within 15 of the rest's.
        self.assertEqual((passing, subsets), (6, 15))

    def test_mean_check(self):
        self.assertTrue(bar.mean_within([25.0], [10.0, 40.0, 50.0, 60.0]))
        self.assertFalse(bar.mean_within([100.0], [10.0, 20.0, 30.0]))

    def test_ours_are_placed_among_the_reference(self):
        out = io.StringIO()
        ours = table([(0, 1000, 65.0), (0, 2000, 35.0)])
        with redirect_stdout(out):
            self.assertEqual(bar.main([table(SIX), "--steps", "1000,2000", "--k", "2",
                                       "--ours", ours]), 0)
        text = out.getvalue()
        self.assertIn("reference at 1000: 6 seeds, mean 35.0 [10.0, 60.0], sd 18.7, se 7.6", text)
        self.assertIn("ours seed 0 at 1000: 65.0, z +1.60, above 6 of 6 reference seeds "
                      "(above their range)", text)
        self.assertIn("ours seed 0 at 2000: 35.0, z +0.00, above 3 of 6", text)
        self.assertIn("every point inside no; mean within 2 SE at 2000 yes", text)

    def test_a_table_without_scores_is_refused(self):
        bad = tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False, dir=FOLDER.name)
        bad.write("seed,step\n0,1000\n")
        bad.close()
        with self.assertRaises(SystemExit) as e:
            bar.read_points(bad.name)
        self.assertIn("no column score", str(e.exception))


if __name__ == "__main__":
    unittest.main()
