#!/usr/bin/env python3
"""A uniform-random protocol agent with the checkpoint hooks, for the checkpoint and resume tests.

    checkpointing_agent.py save             # save(path) writes a JSON file at path; restore(path)
                                            # reads it back (hello: "checkpoint" and "restore")
    checkpointing_agent.py save-only        # save only, no restore (a protocol 1.1 agent)
    checkpointing_agent.py decline          # save(path) returns False: the harness gets
                                            # "unsupported"; no restore
    checkpointing_agent.py restore-decline  # saves; restore(path) returns False ("unsupported")
    checkpointing_agent.py restore-fail     # saves; restore(path) raises (an "error" reply)

The file holds what the agent has seen (episodes begun, transitions observed, restores), so a test
can tell the checkpoint came after the evaluation block it follows, and that a resumed run's
later checkpoints continue the counts of the one it restored. A restore of a file saved for
another run (run id, or run key when both have one) is refused with an error.
"""

import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..",
                                "clients", "python"))
from evalharness_client import serve_agent  # noqa: E402

MODE = sys.argv[1] if len(sys.argv) > 1 else "save"
MODES = ("save", "save-only", "decline", "restore-decline", "restore-fail")


class CheckpointingAgent:
    """Saves (or declines to); has no restore method, so its hello does not offer restores."""

    def __init__(self, hello):
        spec = hello["action_spec"]
        self.discrete = spec["type"] == "discrete"
        self.n = spec.get("n", 0)
        self.low = np.asarray(spec.get("low", []), dtype=np.float64)
        self.high = np.asarray(spec.get("high", []), dtype=np.float64)
        self.rng = np.random.default_rng(hello["seed"])
        self.run_id = hello["run_id"]
        self.run_key = hello.get("run_key", "")  # sent by protocol 1.2 harnesses
        self.episodes = 0
        self.observed = 0
        self.restored = 0

    def begin_episode(self, seed, mode):
        self.rng = np.random.default_rng(seed)
        self.episodes += 1

    def act(self, obs, mode):
        if self.discrete:
            return int(self.rng.integers(self.n))
        return self.rng.uniform(self.low, self.high)

    def observe(self, obs, action, reward, discount, last, next_obs):
        self.observed += 1

    def save(self, path):
        if MODE == "decline":
            return False
        with open(path, "w") as f:
            json.dump({"run_id": self.run_id, "run_key": self.run_key, "episodes": self.episodes,
                       "observed": self.observed, "restored": self.restored}, f)
        return True


class RestoringAgent(CheckpointingAgent):
    """Also restores what save wrote (or declines, or fails, by mode)."""

    def restore(self, path):
        if MODE == "restore-decline":
            return False
        if MODE == "restore-fail":
            raise RuntimeError("restore-fail: refusing to restore %s on purpose" % path)
        with open(path) as f:
            saved = json.load(f)
        if saved["run_id"] != self.run_id or (
                self.run_key and saved.get("run_key") and saved["run_key"] != self.run_key):
            raise ValueError("%s was saved for run %s (%r), this is run %s (%r)"
                             % (path, saved["run_id"], saved.get("run_key"), self.run_id,
                                self.run_key))
        self.episodes = saved["episodes"]
        self.observed = saved["observed"]
        self.restored = saved.get("restored", 0) + 1
        return True


if __name__ == "__main__":
    if MODE not in MODES:
        raise SystemExit("checkpointing_agent.py: unknown mode %r (known: %s)"
                         % (MODE, ", ".join(MODES)))
    serve_agent(CheckpointingAgent if MODE in ("save-only", "decline") else RestoringAgent)
