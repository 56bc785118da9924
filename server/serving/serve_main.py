"""The body of `tacforcing serve`: build the policy from the flags, start the app, wait for a signal."""

from __future__ import annotations

import dataclasses
import errno
import logging
import socket

from tacforcing.client.errors import UsageError
from tacforcing.client.redact import protect
from tacforcing.client.transports import Security
from tacforcing.server.serving.app import ServingApp
from tacforcing.server.serving.auth import tokens
from tacforcing.server.serving.logs import configure_logging
from tacforcing.server.serving.options import (
    AppOptions,
    GrpcOptions,
    MetricsOptions,
    ModelSource,
    OpenpiOptions,
    RerunOptions,
    ServeOptions,
    ZmqOptions,
)


def load_policy(source: ModelSource, opts: ServeOptions):  # noqa: ANN201 - TacForcingPolicy (torch loads here)
    import torch

    from tacforcing.server.model import TacForcingPolicy
    from tacforcing.server.serving.random_init import sim_robot_policy

    if opts.torch_threads:
        torch.set_num_threads(opts.torch_threads)
    if not source.random_init:
        checkpoint = source.checkpoint
        if checkpoint is None:
            from tacforcing.server.assets import demo_checkpoint

            checkpoint = demo_checkpoint()
            logging.getLogger("tacforcing.serve").info(
                "no --checkpoint: serving the shipped demo checkpoint %s", checkpoint
            )
        changes: dict[str, object] = {}
        if opts.context_path is not None:
            changes["context_path"] = str(opts.context_path)
        if opts.continuity_actions is not None:
            changes["continuity_actions"] = opts.continuity_actions
        return TacForcingPolicy.from_pretrained(checkpoint, opts.device, **changes)
    return sim_robot_policy(opts.size, opts.mode, opts.device)


def app_options(opts: ServeOptions, app: AppOptions | None = None) -> AppOptions:
    """``app`` (the session and batching flags) with the listeners ``opts`` describes."""
    token = Security(opts.token).with_env_token().token
    pairs = tokens(None, opts.token_file)
    max_bytes = int(opts.max_message_mb * (1 << 20))
    grpc = (
        None
        if opts.grpc_port < 0
        else GrpcOptions(
            host=opts.host,
            port=opts.grpc_port,
            max_message_bytes=max_bytes,
            reflection=opts.reflection,
            token=token,
            tokens=pairs,
            tls_cert=opts.tls_cert,
            tls_key=opts.tls_key,
            tls_client_ca=opts.tls_client_ca,
        )
    )
    zmq = (
        None
        if opts.zmq_port < 0
        else ZmqOptions(
            host=opts.host,
            port=opts.zmq_port,
            max_message_bytes=max_bytes,
            token=token,
            tokens=pairs,
            curve_secret_key=opts.zmq_curve_key,
            curve_clients_dir=opts.zmq_curve_clients,
        )
    )
    openpi = (
        None
        if opts.openpi_port < 0
        else OpenpiOptions(host=opts.host, port=opts.openpi_port, max_message_bytes=max_bytes, token=token)
    )
    return dataclasses.replace(
        app or AppOptions(),
        grpc=grpc,
        zmq=zmq,
        openpi=openpi,
        metrics=None if opts.metrics_port < 0 else MetricsOptions(opts.host, opts.metrics_port),
        rerun=rerun_options(opts),
        max_wait_s=opts.max_wait_ms / 1000,
        max_message_bytes=max_bytes,
    )


def rerun_options(opts: ServeOptions) -> RerunOptions | None:
    if opts.rerun_save is None and opts.rerun_connect is None:
        return None
    return RerunOptions(save=opts.rerun_save, connect=opts.rerun_connect)


def start_app(policy: object, options: AppOptions) -> ServingApp:
    """The app on its ports; a port another process holds is the user's to change (UsageError)."""
    import zmq

    for what, flag, listener in (
        ("gRPC", "--grpc-port", options.grpc),
        ("ZeroMQ", "--zmq-port", options.zmq),
        ("metrics", "--metrics-port", options.metrics),
        ("openpi", "--openpi-port", options.openpi),
    ):
        if listener is not None and listener.port > 0 and not port_free(listener.host, listener.port):
            raise busy(what, listener.host, listener.port, flag)
    try:  # the listeners' own errors as well, for a port taken between the check and the bind
        return ServingApp(policy, options)  # type: ignore[arg-type]
    except RuntimeError as exc:  # grpcio: "Failed to bind to address HOST:PORT; ..."
        if "Failed to bind" not in str(exc) or options.grpc is None:
            raise
        raise busy("gRPC", options.grpc.host, options.grpc.port, "--grpc-port") from None
    except zmq.ZMQError as exc:
        if exc.errno != errno.EADDRINUSE or options.zmq is None:
            raise
        raise busy("ZeroMQ", options.zmq.host, options.zmq.port, "--zmq-port") from None
    except OSError as exc:  # the metrics endpoint's HTTP server, or openpi's websocket
        if exc.errno != errno.EADDRINUSE:
            raise
        raise UsageError(f"a port is busy ({exc}): choose others (0 = any free port)") from None


def port_free(host: str, port: int) -> bool:
    """Whether ``host:port`` can be bound now. Checked before gRPC binds: grpcio would log a C-core
    error first, and with SO_REUSEPORT it even shares a port another gRPC server holds."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT is no owner
        try:
            probe.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                return False
            raise
    return True


def check_host(host: str) -> None:
    """UsageError unless ``host`` is an address this machine can bind (``--host``)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind((host, 0))
    except (OSError, OverflowError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise UsageError(
            f"--host {host}: not an address of this machine ({reason}); use 127.0.0.1 or 0.0.0.0"
        ) from None


def busy(what: str, host: str, port: int, flag: str) -> UsageError:
    return UsageError(f"{what} port {host}:{port} busy, choose another: {flag} N (0 = any free port)")


def serve(source: ModelSource, opts: ServeOptions, app_opts: AppOptions | None = None) -> int:
    """Serve until SIGTERM/SIGINT; a flag, file or port it cannot use is a UsageError (one line, exit 2)."""
    configure_logging(opts.log_level, opts.log_format, secrets=[Security(opts.token).with_env_token().token])
    check_host(opts.host)  # before the model loads: a mistyped address fails in a moment
    try:
        options = app_options(opts, app_opts)
        listeners = (options.grpc, options.zmq)  # --token-file's tokens, masked like --token
        protect(logging.getLogger().handlers, [t for sub in listeners if sub for _, t in sub.tokens])
        policy = load_policy(source, opts)
        app = start_app(policy, options)
    except UsageError:
        raise  # the command prints it as one line and exits 2 (a missing extra too)
    except (OSError, ValueError) as exc:  # other files or flags: the user's to fix, one line
        raise UsageError(f"cannot start: {exc}") from None
    app.wait()
    return 0
