"""The server's listeners by transport name: one per key of the client's ``TRANSPORTS`` registry.

:class:`~tacforcing.server.serving.options.AppOptions` has one field per key (None = that listener
off); the app starts ``LISTENERS[name](core, options.<name>)`` for each one that is set.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from tacforcing.client.transports import TRANSPORTS
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.grpc_service import GrpcServer
from tacforcing.server.serving.options import AppOptions
from tacforcing.server.serving.zmq_service import ZmqServer


class Listener(Protocol):
    address: str  # where clients of this transport connect

    def describe(self) -> str: ...

    def set_serving(self, serving: bool) -> None: ...

    def stop(self, grace_s: float) -> None: ...


LISTENERS: dict[str, Callable[[PolicyCore, Any], Listener]] = {"grpc": GrpcServer, "zmq": ZmqServer}
if set(LISTENERS) != set(TRANSPORTS):  # a transport without a listener (or the reverse) is a bug
    raise ImportError(f"listeners {sorted(LISTENERS)} do not match the transports {sorted(TRANSPORTS)}")


def start_listeners(core: PolicyCore, opt: AppOptions) -> dict[str, Listener]:
    """The listeners ``opt`` turns on, started, in the order of :data:`TRANSPORTS`."""
    return {
        name: LISTENERS[name](core, sub) for name in TRANSPORTS if (sub := getattr(opt, name)) is not None
    }
