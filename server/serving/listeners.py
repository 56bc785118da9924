"""The server's listeners by name: one per key of the client's ``TRANSPORTS`` registry, plus the
listeners of foreign protocols that our own client does not speak (openpi's websocket).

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


def _openpi(core: PolicyCore, opt: Any) -> Listener:
    # Imported when switched on: the websocket library is needed only by servers that speak openpi.
    from tacforcing.server.serving.openpi_service import OpenpiServer

    return OpenpiServer(core, opt)


TRANSPORT_LISTENERS: dict[str, Callable[[PolicyCore, Any], Listener]] = {"grpc": GrpcServer, "zmq": ZmqServer}
if set(TRANSPORT_LISTENERS) != set(TRANSPORTS):  # a transport without a listener (or the reverse) is a bug
    raise ImportError(
        f"listeners {sorted(TRANSPORT_LISTENERS)} do not match the transports {sorted(TRANSPORTS)}"
    )
FOREIGN_LISTENERS: dict[str, Callable[[PolicyCore, Any], Listener]] = {"openpi": _openpi}
LISTENERS = {**TRANSPORT_LISTENERS, **FOREIGN_LISTENERS}


def start_listeners(core: PolicyCore, opt: AppOptions) -> dict[str, Listener]:
    """The listeners ``opt`` turns on, started: our transports in the order of :data:`TRANSPORTS`, then
    the foreign ones."""
    return {
        name: make(core, sub) for name, make in LISTENERS.items() if (sub := getattr(opt, name)) is not None
    }
