"""The body of `tacforcing serve`: build the policy from the flags, start the app, wait for a signal."""

from __future__ import annotations

import argparse
import logging
import os

from tacforcing.client.options import options_from
from tacforcing.server.serving.app import ServingApp
from tacforcing.server.serving.options import AppOptions, GrpcOptions, ZmqOptions


def load_policy(args: argparse.Namespace):  # noqa: ANN201 - TacForcingPolicy (torch loads here)
    import torch

    from tacforcing.server.model import (
        ModelConfig,
        TacForcingPolicy,
        load_checkpoint,
        model_id,
        random_policy,
        tiny_config,
    )

    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    if not args.random_init:
        checkpoint = args.checkpoint
        if checkpoint is None:
            from tacforcing.server.assets import demo_checkpoint

            checkpoint = demo_checkpoint()
            logging.getLogger("tacforcing.serve").info(
                "no --checkpoint: serving the shipped demo checkpoint %s", checkpoint
            )
        model, norm, _ = load_checkpoint(checkpoint, args.device)
        return TacForcingPolicy(model, norm, args.device, model_id=model_id(checkpoint))
    config = tiny_config() if args.size == "tiny" else ModelConfig()
    if args.mode:
        config = config.replace(mode=args.mode)
    return random_policy(config, device=args.device)


def app_options(args: argparse.Namespace) -> AppOptions:
    token = args.token or os.environ.get("TACFORCING_TOKEN") or None
    max_bytes = int(args.max_message_mb * (1 << 20))
    grpc = (
        None
        if args.grpc_port < 0
        else GrpcOptions(
            host=args.host,
            port=args.grpc_port,
            max_message_bytes=max_bytes,
            reflection=not args.no_reflection,
            token=token,
            tls_cert=args.tls_cert,
            tls_key=args.tls_key,
            tls_client_ca=args.tls_client_ca,
        )
    )
    zmq = (
        None
        if args.zmq_port < 0
        else ZmqOptions(
            host=args.host,
            port=args.zmq_port,
            max_message_bytes=max_bytes,
            token=token,
            curve_secret_key=args.zmq_curve_key,
            curve_clients_dir=args.zmq_curve_clients,
        )
    )
    return options_from(
        args, AppOptions, grpc=grpc, zmq=zmq, max_wait_s=args.max_wait_ms / 1000, max_message_bytes=max_bytes
    )


def serve(args: argparse.Namespace) -> int:
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    log = logging.getLogger("tacforcing.serve")
    try:
        opts = app_options(args)
        policy = load_policy(args)
        app = ServingApp(policy, opts)
    except (OSError, ValueError) as exc:  # bad flags, missing files, busy ports: one clear line
        log.error("cannot start: %s", exc)
        return 1
    app.wait()
    return 0
