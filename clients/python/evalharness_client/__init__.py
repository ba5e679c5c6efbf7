"""Python client for the evalharness out-of-process protocol (docs/protocol.md), numpy only.

Agents: subclass nothing; give ``serve_agent`` a factory ``make(hello) -> agent`` whose agent
has ``act(obs, mode)`` and optionally ``begin_episode``, ``observe``, ``end_episode``, ``save``,
``restore`` and a ``resumable`` attribute. Environments: give ``serve_environment`` a factory
``make(hello) -> env`` with ``spec()``, ``reset(seed)`` and ``step(action)``.

Results: ``evalharness_client.results`` reads a results database into pandas DataFrames and
rliable's score dicts (needs pandas, the ``results`` extra); it is not imported here, so agents
need numpy only.
"""

from .protocol import (PROTOCOL_MINOR_VERSION, PROTOCOL_VERSION, PROTOCOL_VERSION_INFO, Connection,
                       Observation, ProtocolError, connect, recv, send)
from .agent import log_scalars, serve_agent
from .environment import serve_environment

# The package's version is the protocol version it speaks ("1.3"), so an installed client says
# which harnesses it can talk to.
__version__ = "%d.%d" % PROTOCOL_VERSION_INFO

__all__ = [
    "PROTOCOL_MINOR_VERSION",
    "PROTOCOL_VERSION",
    "PROTOCOL_VERSION_INFO",
    "Connection",
    "Observation",
    "ProtocolError",
    "connect",
    "recv",
    "send",
    "log_scalars",
    "serve_agent",
    "serve_environment",
]
