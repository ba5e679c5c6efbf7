"""Python client for the evalharness out-of-process protocol (docs/protocol.md), numpy only.

Agents: subclass nothing; give ``serve_agent`` a factory ``make(hello) -> agent`` whose agent
has ``act(obs, mode)`` and optionally ``begin_episode``, ``observe``, ``end_episode``, ``save``,
``restore`` and a ``resumable`` attribute. Environments: give ``serve_environment`` a factory
``make(hello) -> env`` with ``spec()``, ``reset(seed)`` and ``step(action)``.
"""

from .protocol import PROTOCOL_VERSION, Connection, Observation, ProtocolError, connect, recv, send
from .agent import serve_agent
from .environment import serve_environment

__all__ = [
    "PROTOCOL_VERSION",
    "Connection",
    "Observation",
    "ProtocolError",
    "connect",
    "recv",
    "send",
    "serve_agent",
    "serve_environment",
]
