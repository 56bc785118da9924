"""The body of `tacforcing serve`: build the policy from the flags, start the app, wait for a signal."""

from __future__ import annotations

import dataclasses
import logging

from tacforcing.client.transports import Security
from tacforcing.server.serving.app import ServingApp
from tacforcing.server.serving.auth import tokens
from tacforcing.server.serving.logs import configure_logging
from tacforcing.server.serving.options import (
    AppOptions,
    GrpcOptions,
    MetricsOptions,
    ModelSource,
    ServeOptions,
    ZmqOptions,
)


def load_policy(source: ModelSource, opts: ServeOptions):  # noqa: ANN201 - TacForcingPolicy (torch loads here)
    import torch

    from tacforcing.server.model import (
        ModelConfig,
        TacForcingPolicy,
        load_checkpoint,
        model_id,
        random_policy,
        tiny_config,
    )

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
        model, norm, _ = load_checkpoint(checkpoint, opts.device)
        return TacForcingPolicy(model, norm, opts.device, model_id=model_id(checkpoint))
    config = tiny_config() if opts.size == "tiny" else ModelConfig()
    if opts.mode:
        config = config.replace(mode=opts.mode)
    return random_policy(config, device=opts.device)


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
    return dataclasses.replace(
        app or AppOptions(),
        grpc=grpc,
        zmq=zmq,
        metrics=None if opts.metrics_port < 0 else MetricsOptions(opts.host, opts.metrics_port),
        max_wait_s=opts.max_wait_ms / 1000,
        max_message_bytes=max_bytes,
    )


def serve(source: ModelSource, opts: ServeOptions, app_opts: AppOptions | None = None) -> int:
    """Serve until SIGTERM/SIGINT; 1 when the server cannot start."""
    configure_logging(opts.log_level, opts.log_format)
    log = logging.getLogger("tacforcing.serve")
    try:
        options = app_options(opts, app_opts)
        policy = load_policy(source, opts)
        app = ServingApp(policy, options)
    except (OSError, ValueError) as exc:  # bad flags, missing files, busy ports: one clear line
        log.error("cannot start: %s", exc)
        return 1
    app.wait()
    return 0
