"""A CamSim-style UDP bridge: serve a PTZ simulation (``harness serve``) and drive it with ``PTZRemote-v0``.

The server runs :class:`harness.env.PTZEnv` itself and the client forwards
``reset``/``step``, so a remote episode equals a local one for the same
seed. The protocol is written down in ``docs/protocol.md`` and implemented
in :mod:`harness.remote.protocol`.

Importing this package loads neither SAPIEN nor a detector framework;
the server builds its world and detector when it starts.
"""

from __future__ import annotations

from typing import Any

from .client import ClientConfig, PTZRemoteEnv, RemoteClient, RemoteError, RemoteTimeout

__all__ = ["PTZRemoteEnv", "ClientConfig", "RemoteClient", "RemoteError", "RemoteTimeout", "PTZServer", "ServerConfig"]


def __getattr__(name: str) -> Any:
    # the server module is only needed where a simulator runs
    if name in ("PTZServer", "ServerConfig"):
        from . import server

        return getattr(server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
