#!/usr/bin/env python3
"""CPU time of evalharness start-up: the median of N starts of each command that never trains a
learner, beside a bare process start (/bin/true, the floor of any command) in the same run.

  /usr/bin/python3 benchmarks/startup.py build/harness/evalharness [--starts 20]

CPU is user + system time of the child (getrusage), so a busy machine slows the wall clock but
hardly the figure. Each command runs in a temporary folder, on an empty database that `merge`
creates (a merge of no shards)."""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile


def cpu_ms(argv, cwd, env):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.decode()[-400:]}")
    return 1000.0 * ((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("binary")
    ap.add_argument("--starts", type=int, default=20)
    args = ap.parse_args()
    binary = os.path.abspath(args.binary)
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, XDG_CONFIG_HOME=os.path.join(tmp, "config"))
        for k in ("EVALHARNESS_DB", "EVALHARNESS_AGENTS", "EVALHARNESS_TASKS"):
            env.pop(k, None)
        db = os.path.join(tmp, "empty.db")
        # An empty database with the current schema: a merge of no shards into it creates it.
        empty_dir = os.path.join(tmp, "no-shards")
        os.mkdir(empty_dir)
        subprocess.run([binary, "merge", empty_dir, "--into", db], cwd=tmp, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if not os.path.exists(db):
            sys.exit("could not create an empty database with `merge`")
        commands = [
            ("/bin/true (floor)", ["/bin/true"]),
            ("--version", [binary, "--version"]),
            ("list categories", [binary, "list", "categories"]),
            ("list agents", [binary, "list", "agents"]),
            ('query "select 1"', [binary, "--db", db, "query", "select 1"]),
            ("status", [binary, "--db", db, "status"]),
            ("report (empty db)", [binary, "--db", db, "report"]),
        ]
        print(f"{'command':<22} {'median CPU ms':>14} {'min':>8} {'max':>8}  ({args.starts} starts)")
        for name, argv in commands:
            cpu_ms(argv, tmp, env)  # warm the page cache
            xs = [cpu_ms(argv, tmp, env) for _ in range(args.starts)]
            print(f"{name:<22} {statistics.median(xs):>14.1f} {min(xs):>8.1f} {max(xs):>8.1f}")


if __name__ == "__main__":
    main()
