#!/usr/bin/env python3
"""A protocol agent that fails in one chosen way at its first act, for the failure-mode tests.

    misbehaving_agent.py MODE    MODE: crash | segv | hang | garbage | huge_claim | wrong_shape |
                                       nan | out_of_range | exception | bad_version | bad_log |
                                       preempted (at its 200th act, SIGTERM to every evalharness
                                       process above it, then to itself: a preempted Slurm step;
                                       once: .preempted-once in the folder argv[2] remembers it)
                                       (any other: acts well, zeros, and is not resumable)
"""

import os
import signal
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "clients", "python"))
from evalharness_client import PROTOCOL_VERSION, connect, recv, send  # noqa: E402

MODE = sys.argv[1]


class Misbehaving:
    def __init__(self, hello):
        self.dim = hello["action_spec"]["shape"][0]
        self.high = np.asarray(hello["action_spec"]["high"])
        self.sock = None
        self.acts = 0

    def act(self, obs, mode):
        self.acts += 1
        marker = os.path.join(sys.argv[2], ".preempted-once") if len(sys.argv) > 2 else None
        if MODE == "preempted" and self.acts == 200 and marker and not os.path.exists(marker):
            open(marker, "w").close()
            for pid in _evalharness_ancestors():
                os.kill(pid, signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGTERM)  # the default action: it dies of it
            time.sleep(3600)
        if MODE == "crash":
            print("misbehaving agent: about to crash", file=sys.stderr, flush=True)
            os._exit(3)
        if MODE == "segv":
            os.kill(os.getpid(), signal.SIGSEGV)
        if MODE == "hang":
            print("misbehaving agent: hanging", file=sys.stderr, flush=True)
            time.sleep(3600)
        if MODE == "garbage":
            self.sock.socket.sendall(b"this is not a protocol frame at all\n" * 4)
            time.sleep(3600)
        if MODE == "huge_claim":
            # A well-formed header whose payload length claims 200 MiB, then nothing.
            import json
            import struct
            h = json.dumps({"type": "action"}).encode()
            self.sock.socket.sendall(b"EHP1" + struct.pack("<I", len(h)) + h +
                                     struct.pack("<Q", 200 << 20))
            time.sleep(3600)
        if MODE == "wrong_shape":
            return np.zeros(self.dim + 1)
        if MODE == "nan":
            a = np.zeros(self.dim)
            a[0] = np.nan
            return a
        if MODE == "out_of_range":
            return self.high + 1.0
        if MODE == "bad_log":
            # Past log_scalars' own check, as another client might send it.
            send(self.sock, {"type": "log", "scalars": {"q": "high"}})
        if MODE == "exception":
            raise ValueError("the policy network exploded")
        return np.zeros(self.dim)


def _evalharness_ancestors():
    """The evalharness processes above this one (its worker and the pool), as /proc says."""
    out, pid = [], os.getppid()
    while pid > 1:
        with open("/proc/%d/comm" % pid, encoding="utf-8") as f:
            comm = f.read().strip()
        if comm == "evalharness":
            out.append(pid)
        with open("/proc/%d/stat" % pid, encoding="utf-8") as f:
            pid = int(f.read().rsplit(")", 1)[1].split()[1])
    return out


def main():
    if MODE == "bad_version":
        sock = connect()
        recv(sock)
        send(sock, {"type": "hello", "protocol": PROTOCOL_VERSION + 41})
        time.sleep(3600)
    # serve_agent, with access to the socket for the garbage mode: the session's connection,
    # which serve_agent keeps for log_scalars, is open by the time make() is called.
    from evalharness_client import agent as agent_module

    def make(hello):
        a = Misbehaving(hello)
        a.sock = agent_module._connection["sock"]
        return a

    agent_module.serve_agent(make)


if __name__ == "__main__":
    main()
