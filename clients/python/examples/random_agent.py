#!/usr/bin/env python3
"""Uniform-random agent over the protocol: the smallest complete evalharness agent.

    evalharness agents register py-random --command "/path/to/venv/bin/python clients/python/examples/random_agent.py"

The interpreter must see the installed client (`pip install ./clients/python`, docs/python.md).
"""

import numpy as np

from evalharness_client import serve_agent


class RandomAgent:
    # Actions depend only on the episode seed, so an interrupted run can continue.
    resumable = True

    def __init__(self, hello):
        spec = hello["action_spec"]
        self.discrete = spec["type"] == "discrete"
        self.n = spec.get("n", 0)
        self.low = np.asarray(spec.get("low", []), dtype=np.float64)
        self.high = np.asarray(spec.get("high", []), dtype=np.float64)
        self.rng = np.random.default_rng(hello["seed"])

    def begin_episode(self, seed, mode):
        self.rng = np.random.default_rng(seed)

    def act(self, obs, mode):
        if self.discrete:
            return int(self.rng.integers(self.n))
        return self.rng.uniform(self.low, self.high)


if __name__ == "__main__":
    serve_agent(RandomAgent)
