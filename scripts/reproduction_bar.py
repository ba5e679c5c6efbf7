#!/usr/bin/env python3
"""How strict a reproduction bar is, measured on the published seeds themselves.

A bar such as "every seed of ours inside the published seeds' [min, max] at 16k and 48k, and our
mean within 2 standard errors of theirs at 48k" can fail for a learner identical to the
published one: a new seed lands outside the range of n published seeds with probability 2/(n+1)
at each step. This script applies the bar to the published seeds, held out from each other, so a
failed check can be read against how often the reference fails it:

- leave-one-out: how many published seeds lie inside the other seeds' range at every step;
- k-of-n: of every k published seeds, held against the other n - k, how many subsets pass the
  whole bar (every seed inside the others' range at every step, and their mean within 2 SE of
  the others' mean at the last step).

With --ours, each of our points is placed among the published seeds (z-score, rank) and the bar
is checked against all of them.

Both files are CSV with a header holding at least `seed,step,score` (the `evalharness import`
curve format: agent,task,seed,step,score[,augmentation]). Standard library only; run it with any
Python 3 (python3 or /usr/bin/python3).

    reproduction_bar.py drq_cartpole.csv --steps 16000,48000 --k 3 --ours ours.csv
"""

import argparse
import csv
import itertools
import statistics
import sys


def read_points(path):
    """{(seed, step): score} from a CSV with seed, step and score columns."""
    points = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = {"seed", "step", "score"} - set(reader.fieldnames or [])
        if missing:
            raise SystemExit(f"{path}: no column {', '.join(sorted(missing))} in the header")
        for line, row in enumerate(reader, start=2):
            try:
                points[(int(row["seed"]), int(row["step"]))] = float(row["score"])
            except ValueError as e:
                raise SystemExit(f"{path}:{line}: {e}") from None
    return points


def inside(value, others):
    """Whether value lies within [min, max] of others."""
    return min(others) <= value <= max(others)


def mean_within(values, others, n_se=2.0):
    """Whether the mean of values is within n_se standard errors of the mean of others."""
    se = statistics.stdev(others) / len(others) ** 0.5
    return abs(statistics.mean(values) - statistics.mean(others)) <= n_se * se


def passes(chosen, rest, points, steps):
    """The bar for the seeds `chosen` against the seeds `rest` of `points`."""
    for step in steps:
        others = [points[(s, step)] for s in rest]
        if not all(inside(points[(s, step)], others) for s in chosen):
            return False
    last = steps[-1]
    return mean_within([points[(s, last)] for s in chosen], [points[(s, last)] for s in rest])


def calibrate(points, steps, k):
    """(seeds inside the rest at every step, seed count, k-subsets passing, k-subset count)."""
    seeds = sorted({s for s, t in points if all((s, u) in points for u in steps)})
    if len(seeds) < k + 2:
        raise SystemExit(f"{len(seeds)} seeds have every step: too few for k = {k}")
    loo = sum(
        all(inside(points[(s, t)], [points[(o, t)] for o in seeds if o != s]) for t in steps)
        for s in seeds)
    subsets = list(itertools.combinations(seeds, k))
    passing = sum(passes(c, [s for s in seeds if s not in c], points, steps) for c in subsets)
    return loo, len(seeds), passing, len(subsets)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("reference", help="published per-seed points (CSV: seed, step, score)")
    p.add_argument("--steps", required=True, help="the bar's steps, comma-separated")
    p.add_argument("--k", type=int, default=3, help="seeds per reproduction (default 3)")
    p.add_argument("--ours", help="our per-seed points (CSV: seed, step, score)")
    a = p.parse_args(argv)
    steps = [int(s) for s in a.steps.split(",")]
    ref = read_points(a.reference)
    ref_seeds = sorted({s for s, _ in ref})
    for step in steps:
        v = [ref[(s, step)] for s in ref_seeds if (s, step) in ref]
        if len(v) < 2:
            raise SystemExit(f"{a.reference}: fewer than 2 seeds at step {step}")
        print(f"reference at {step}: {len(v)} seeds, mean {statistics.mean(v):.1f} "
              f"[{min(v):.1f}, {max(v):.1f}], sd {statistics.stdev(v):.1f}, "
              f"se {statistics.stdev(v) / len(v) ** 0.5:.1f}")
    loo, n, passing, subsets = calibrate(ref, steps, a.k)
    print(f"leave-one-out: {loo} of {n} reference seeds inside the other {n - 1}'s range at "
          f"every step")
    print(f"{a.k} of {n}: {passing} of {subsets} subsets pass the whole bar against the other "
          f"{n - a.k} ({100.0 * passing / subsets:.0f}%)")
    if not a.ours:
        return 0
    ours = read_points(a.ours)
    for (seed, step), score in sorted(ours.items(), key=lambda x: (x[0][1], x[0][0])):
        v = [ref[(s, step)] for s in ref_seeds if (s, step) in ref]
        if len(v) < 2:
            continue
        z = (score - statistics.mean(v)) / statistics.stdev(v)
        below = sum(x < score for x in v)
        where = "inside" if inside(score, v) else ("above" if score > max(v) else "below")
        print(f"ours seed {seed} at {step}: {score:.1f}, z {z:+.2f}, above {below} of {len(v)} "
              f"reference seeds ({where} their range)")
    our_seeds = sorted({s for s, t in ours if all((s, u) in ours for u in steps)})
    if our_seeds:
        ok_range = all(
            inside(ours[(s, t)], [ref[(r, t)] for r in ref_seeds if (r, t) in ref])
            for s in our_seeds for t in steps)
        last = steps[-1]
        ok_mean = mean_within([ours[(s, last)] for s in our_seeds],
                              [ref[(r, last)] for r in ref_seeds if (r, last) in ref])
        print(f"ours, {len(our_seeds)} seed(s) with every step: every point inside "
              f"{'yes' if ok_range else 'no'}; mean within 2 SE at {last} "
              f"{'yes' if ok_mean else 'no'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
