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
    authenticates: bool  # every call must present credentials that name a principal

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
    the foreign ones. When any of them requires credentials, all must (ValueError), except those
    ``opt.allow_unauthenticated`` names: one open port would undo the others' protection."""
    started: dict[str, Listener] = {}
    try:
        for name, make in LISTENERS.items():
            if (sub := getattr(opt, name)) is not None:
                started[name] = make(core, sub)
        check_auth(started, opt.allow_unauthenticated)
    except BaseException:
        for listener in started.values():
            listener.stop(0.0)
        raise
    return started


def check_auth(listeners: dict[str, Listener], allowed: str = "") -> None:
    """ValueError when some listeners authenticate and another, not allowed to, does not."""
    open_ok = {name.strip() for name in allowed.split(",") if name.strip()}
    unknown = open_ok - set(LISTENERS)
    if unknown:
        raise ValueError(f"--allow-unauthenticated: unknown listener(s) {sorted(unknown)}")
    secured = [name for name, lst in listeners.items() if lst.authenticates]
    exposed = [name for name, lst in listeners.items() if not lst.authenticates and name not in open_ok]
    if secured and exposed:
        raise ValueError(
            f"{', '.join(secured)} require(s) credentials but {', '.join(exposed)} would accept anyone: "
            f"configure auth there too (--token / --token-file), turn it off (port -1), or pass "
            f"--allow-unauthenticated {','.join(exposed)}"
        )
