"""The environment side of the protocol: the harness asks for resets and steps."""

import numpy as np

from .protocol import PROTOCOL_VERSION, encode_observation, messages, send, serve


def _timestep(step_type, reward, discount, truncated, env_steps):
    return {"type": "timestep", "step_type": step_type, "reward": float(reward),
            "discount": float(discount), "truncated": bool(truncated), "env_steps": int(env_steps)}


def serve_environment(make_env):
    """Serves one environment. ``make_env(hello)`` returns an object with

    * ``spec``: dict with ``observation_spec`` and ``action_spec`` (as in docs/protocol.md),
      ``action_repeat`` and ``max_env_steps``;
    * ``reset(seed) -> Observation``;
    * ``step(action) -> (Observation, reward, discount, last, truncated, env_steps)``.
    """
    serve(lambda conn, hello: _session(conn, make_env(hello)))


def _session(sock, env):
    send(sock, {"type": "hello", "protocol": PROTOCOL_VERSION, "spec": env.spec})
    discrete = env.spec["action_spec"]["type"] == "discrete"
    for header, payload in messages(sock):
        kind = header["type"]
        if kind == "reset":
            obs = env.reset(int(header["seed"]))
            send(sock, _timestep("first", 0.0, 1.0, False, 0), encode_observation(obs))
        elif kind == "step":
            if discrete:
                action = int(header["action"])
            else:
                action = np.frombuffer(payload, "<f8").copy()
            obs, reward, discount, last, truncated, env_steps = env.step(action)
            send(sock, _timestep("last" if last else "mid", reward, discount, truncated,
                                 env_steps), encode_observation(obs))
        else:
            raise RuntimeError("unknown message type %r" % kind)
