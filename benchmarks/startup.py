#!/usr/bin/env python3
"""CPU time of evalharness start-up: the median of N starts of each command that never trains a
learner, beside a bare process start (/bin/true, the floor of any command) in the same run.

  /usr/bin/python3 benchmarks/startup.py build/harness/evalharness [OTHER_BINARY] [--starts 20]

With a second binary (another build, or the same code linked differently) both are measured in
the same run, their starts interleaved, so machine load hits them alike.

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
    ap.add_argument("binaries", nargs="+", help="one or two evalharness binaries")
    ap.add_argument("--starts", type=int, default=20)
    args = ap.parse_args()
    binaries = [os.path.abspath(b) for b in args.binaries]
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, XDG_CONFIG_HOME=os.path.join(tmp, "config"))
        for k in ("EVALHARNESS_DB", "EVALHARNESS_AGENTS", "EVALHARNESS_TASKS"):
            env.pop(k, None)
        db = os.path.join(tmp, "empty.db")
        # An empty database with the current schema: a merge of no shards into it creates it.
        empty_dir = os.path.join(tmp, "no-shards")
        os.mkdir(empty_dir)
        subprocess.run([binaries[0], "merge", empty_dir, "--into", db], cwd=tmp, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if not os.path.exists(db):
            sys.exit("could not create an empty database with `merge`")
        commands = [
            ("--version", ["--version"]),
            ("list categories", ["list", "categories"]),
            ("list agents", ["list", "agents"]),
            ('query "select 1"', ["--db", db, "query", "select 1"]),
            ("status", ["--db", db, "status"]),
            ("report (empty db)", ["--db", db, "report"]),
        ]
        floor = [cpu_ms(["/bin/true"], tmp, env) for _ in range(args.starts)]
        print(f"/bin/true (a bare process start): median {statistics.median(floor):.1f} ms CPU")
        header = "".join(f" | {os.path.relpath(b)} median (min-max) ms" for b in binaries)
        print(f"command{header}" + (" | ratio" if len(binaries) == 2 else ""))
        for name, argv in commands:
            runs = [[] for _ in binaries]
            for i, b in enumerate(binaries):
                cpu_ms([b] + argv, tmp, env)  # warm the page cache
            for _ in range(args.starts):
                for i, b in enumerate(binaries):
                    runs[i].append(cpu_ms([b] + argv, tmp, env))
            cells = "".join(f" | {statistics.median(x):.1f} ({min(x):.1f}-{max(x):.1f})"
                            for x in runs)
            ratio = (f" | {statistics.median(runs[1]) / statistics.median(runs[0]):.1f}x"
                     if len(binaries) == 2 else "")
            print(f"{name}{cells}{ratio}")


if __name__ == "__main__":
    main()
