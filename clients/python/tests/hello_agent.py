"""A protocol agent that writes the harness's hello to the file named by its first argument,
then plays uniform-random actions: how a test reads the protocol version the binary speaks."""

import json
import sys

import numpy as np

from evalharness_client import serve_agent

OUT = sys.argv[1]


class HelloAgent:
    # Actions depend only on the episode seed.
    resumable = True

    def __init__(self, hello):
        with open(OUT, "w", encoding="utf-8") as f:
            json.dump(hello, f)
        spec = hello["action_spec"]
        self.n = spec.get("n", 0)
        self.low = np.asarray(spec.get("low", []), dtype=np.float64)
        self.high = np.asarray(spec.get("high", []), dtype=np.float64)
        self.rng = np.random.default_rng(0)

    def begin_episode(self, seed, mode):
        """Reseeds from the episode's seed."""
        self.rng = np.random.default_rng(seed)

    def act(self, obs, mode):
        """A uniform-random action of the task's kind."""
        if self.n:
            return int(self.rng.integers(self.n))
        return self.rng.uniform(self.low, self.high)


if __name__ == "__main__":
    serve_agent(HelloAgent)
