"""The agent side of the protocol: a loop that answers the harness's requests."""

import math

import numpy as np

from .protocol import (PROTOCOL_VERSION, decode_observation, messages, observation_layout, send,
                       serve)


_connection = {"sock": None}  # the running serve_agent's socket, for log_scalars


def log_scalars(scalars):
    """Logs ``{name: number}`` (at most 64 finite numbers) from inside a running agent's
    ``act``, ``observe`` or episode hooks (protocol 1.3): the harness writes each training
    episode's means to the run's loss log beside the built-in learners' losses
    (``<db>.losses/run-<id>.jsonl``). Outside ``serve_agent`` it does nothing."""
    sock = _connection["sock"]
    if sock is None:
        return
    values = {str(k): float(v) for k, v in scalars.items()}
    for k, v in values.items():
        if not math.isfinite(v):
            raise ValueError("log_scalars: %r is not a finite number (%r)" % (k, v))
    send(sock, {"type": "log", "scalars": values})


def _encode_action(action, discrete):
    if discrete:
        return {"type": "action", "action": int(action)}, b""
    a = np.ascontiguousarray(np.asarray(action, dtype="<f8").reshape(-1))
    return {"type": "action", "shape": [a.shape[0]], "dtype": "float64"}, a.tobytes()


def serve_agent(make_agent):
    """Runs one agent for one run. ``make_agent(hello)`` gets the handshake (a dict: specs,
    augmentation, seed, budget_steps, run_id, config, ...; see docs/protocol.md) and returns the
    agent. Returns when the harness closes the connection.

    Checkpoint hooks: an agent with ``save(path)`` is asked after every evaluation block to save
    its state at ``path`` (one file or folder it creates, under ``<db>.checkpoints/run-<id>/``;
    the name ends in ``.partial`` and the harness renames it once ``save`` returns); returning
    ``False`` declines that one. An agent with ``restore(path)`` is asked, right after the hello
    of a resumed run, to load what ``save`` wrote at (the renamed) ``path``; returning ``False``
    declines (the run starts over, without a warning), raising makes the harness start the run
    over with a fresh agent and a warning."""
    serve(lambda conn, hello: _session(conn, hello, make_agent))


def _session(sock, hello, make_agent):
    _connection["sock"] = sock
    shape, state_dim = observation_layout(hello["observation_spec"])
    discrete = hello["action_spec"]["type"] == "discrete"
    agent = make_agent(hello)
    # An agent with save(path) asks for the runner's checkpoint requests (protocol 1.1),
    # one with restore(path) for its restore requests (1.2).
    send(sock, {"type": "hello", "protocol": PROTOCOL_VERSION,
                "resumable": bool(getattr(agent, "resumable", False)),
                "checkpoint": callable(getattr(agent, "save", None)),
                "restore": callable(getattr(agent, "restore", None))})
    last_obs = None
    last_action = None
    for header, payload in messages(sock):
        kind = header["type"]
        if kind == "act":
            if header.get("obs") == "previous":
                obs = last_obs
            else:
                obs = decode_observation(payload, shape, state_dim)
            last_action = agent.act(obs, header["mode"])
            h, p = _encode_action(last_action, discrete)
            send(sock, h, p)
            last_obs = obs
        elif kind == "observe":
            next_obs = decode_observation(payload, shape, state_dim)
            if hasattr(agent, "observe"):
                action = header["action"]
                agent.observe(last_obs, action if discrete else np.asarray(action),
                              header["reward"], header["discount"], header["last"], next_obs)
            last_obs = next_obs
        elif kind == "episode_start":
            last_obs = None
            if hasattr(agent, "begin_episode"):
                agent.begin_episode(header["seed"], header["mode"])
            send(sock, {"type": "ok"})
        elif kind == "episode_end":
            if hasattr(agent, "end_episode"):
                agent.end_episode()
            send(sock, {"type": "ok"})
        elif kind == "checkpoint":
            # save(path) may return False to decline this one (answered "unsupported").
            saved = agent.save(header["path"]) if hasattr(agent, "save") else False
            send(sock, {"type": "ok" if saved is not False else "unsupported"})
        elif kind == "restore":
            # restore(path) may return False to decline (answered "unsupported"); an
            # exception is answered "error" like any other.
            restored = agent.restore(header["path"]) if hasattr(agent, "restore") else False
            send(sock, {"type": "ok" if restored is not False else "unsupported"})
        else:
            raise RuntimeError("unknown message type %r" % kind)
