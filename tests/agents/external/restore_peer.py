#!/usr/bin/env python3
"""A scripted protocol agent for the restore tests: it offers restores in its hello reply and
answers the first `restore` as told, so replies the Python client never sends can be tested.

    restore_peer.py ok        # {"type":"ok"}, if the hello was protocol 1.2 with a run_key and the
                              # request carries a path (otherwise an error saying what was wrong)
    restore_peer.py bogus     # {"type":"action","action":0}: not a reply to a restore
    restore_peer.py bare-error  # {"type":"error"} without a message
    restore_peer.py hang      # no reply at all
    restore_peer.py silent    # offers no restores (a 1.1 agent) and answers one with an error

After its reply it answers `episode_start`/`episode_end` with ok and anything else with an error.
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "clients", "python"))
from evalharness_client import PROTOCOL_VERSION, connect, recv, send  # noqa: E402

MODE = sys.argv[1]


def restore_reply(hello, request):
    if MODE == "silent":
        return {"type": "error", "message": "restore_peer: sent a restore it did not offer"}
    if MODE == "bogus":
        return {"type": "action", "action": 0}
    if MODE == "bare-error":
        return {"type": "error"}
    if MODE == "hang":
        time.sleep(3600)
    problems = []
    if hello.get("protocol_minor", 0) < 2:
        problems.append("hello protocol_minor %r < 2" % hello.get("protocol_minor"))
    if not hello.get("run_key"):
        problems.append("hello without a run_key")
    if not isinstance(request.get("path"), str) or not request["path"]:
        problems.append("restore without a path")
    if problems:
        return {"type": "error", "message": "; ".join(problems)}
    return {"type": "ok"}


def main():
    sock = connect()
    hello, _ = recv(sock)
    send(sock, {"type": "hello", "protocol": PROTOCOL_VERSION, "resumable": False,
                "checkpoint": True, "restore": MODE != "silent"})
    while True:
        try:
            header, _ = recv(sock)
        except EOFError:
            return
        kind = header["type"]
        if kind == "restore":
            send(sock, restore_reply(hello, header))
        elif kind in ("episode_start", "episode_end"):
            send(sock, {"type": "ok"})
        elif kind == "close":
            return
        else:
            send(sock, {"type": "error", "message": "restore_peer: unexpected %r" % kind})


if __name__ == "__main__":
    main()
