"""The gRPC adapter: a servicer of thin methods over the core, plus health, reflection, auth, TLS.

Every servicer method converts, calls ``core.handle`` and converts back; any failure becomes a
status code with a one-line message (never a traceback).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from concurrent import futures
from pathlib import Path

import grpc
from google.protobuf.message import DecodeError
from grpc_health.v1 import health, health_pb2, health_pb2_grpc

from tacforcing.client.protocol import GRPC_SERVICE
from tacforcing.client.protocol import policy_pb2 as pb
from tacforcing.client.protocol import policy_pb2_grpc as pb_grpc
from tacforcing.client.protocol import proto_codec as conv
from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.client.protocol.messages import GetServerInfo, Request
from tacforcing.client.protocol.routing import header_value, merge_header
from tacforcing.server.serving.auth import TokenAuthInterceptor, TokenTable, grpc_principal, tokens
from tacforcing.server.serving.core import PolicyCore
from tacforcing.server.serving.grpc_stream import serve_stream
from tacforcing.server.serving.messages import CallContext
from tacforcing.server.serving.options import GrpcOptions

log = logging.getLogger(__name__)


class PolicyServicer(pb_grpc.PolicyServiceServicer):
    def __init__(self, core: PolicyCore, tokens: TokenTable | None = None) -> None:
        self.core, self.tokens = core, tokens or TokenTable()

    def _context(self, context: grpc.ServicerContext) -> CallContext:
        remaining = context.time_remaining()
        deadline = None if remaining is None else time.monotonic() + remaining
        return CallContext(deadline, "grpc", grpc_principal(self.tokens, context))

    def _call(self, context: grpc.ServicerContext, build: Callable[[], Request], out: Callable):  # noqa: ANN202
        request: Request | None = None
        try:
            try:  # refusals before the core are counted here; the core counts its own
                request = merge_header(build(), header_value(context.invocation_metadata()))
                call = self._context(context)
            except PolicyError as exc:
                self.core.refused("grpc", exc.code, request)
                raise
            return out(self.core.handle(request, call))
        except PolicyError as exc:
            context.abort(grpc.StatusCode[exc.code.value], exc.message)
        except Exception:  # a bug: log it here, tell the client nothing but the code
            log.exception("internal error in %s", getattr(build, "__name__", "request"))
            context.abort(grpc.StatusCode.INTERNAL, "internal server error")

    def GetServerInfo(self, request: pb.GetServerInfoRequest, context: grpc.ServicerContext) -> pb.ServerInfo:
        return self._call(context, GetServerInfo, conv.info_to_proto)

    def StartChunk(self, request: pb.StartChunkRequest, context: grpc.ServicerContext) -> pb.Block:
        return self._call(context, lambda: conv.start_from_proto(request), conv.block_to_proto)

    def PushTactile(self, request: pb.PushTactileRequest, context: grpc.ServicerContext) -> pb.Block:
        return self._call(context, lambda: conv.push_from_proto(request), conv.block_to_proto)

    def EndSession(self, request: pb.EndSessionRequest, context: grpc.ServicerContext) -> pb.EndSessionReply:
        return self._call(context, lambda: conv.end_from_proto(request), conv.end_reply_to_proto)

    def Stream(self, requests: Iterator[object], context: grpc.ServicerContext) -> Iterator[pb.StreamReply]:
        parsed = (None if isinstance(m, _Undecodable) else m for m in requests)
        principal = grpc_principal(self.tokens, context)
        header = header_value(context.invocation_metadata())  # the stream's session, if it names one
        return serve_stream(self.core, parsed, context, principal, header)  # type: ignore[arg-type]


class _Undecodable:
    """Stands in for a request whose bytes are not the message: answered INVALID_ARGUMENT."""


def _lenient(message_type: type) -> Callable[[bytes], object]:
    # grpc's own deserializer failure is INTERNAL; garbage from a client is the client's error.
    def parse(data: bytes) -> object:
        try:
            return message_type.FromString(data)
        except DecodeError:
            return _Undecodable()

    return parse


def _guarded(method: Callable) -> Callable:
    def call(request: object, context: grpc.ServicerContext) -> object:
        if isinstance(request, _Undecodable):
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, "request bytes are not a valid protobuf message")
        return method(request, context)

    return call


def _policy_handlers(servicer: PolicyServicer, stream: bool = True) -> grpc.GenericRpcHandler:
    """The generated registration, with a lenient request parser (see :func:`_lenient`); without
    ``stream`` the server lacks the Stream method (answers UNIMPLEMENTED)."""
    methods = {
        "GetServerInfo": (pb.GetServerInfoRequest, servicer.GetServerInfo),
        "StartChunk": (pb.StartChunkRequest, servicer.StartChunk),
        "PushTactile": (pb.PushTactileRequest, servicer.PushTactile),
        "EndSession": (pb.EndSessionRequest, servicer.EndSession),
    }
    handlers = {
        name: grpc.unary_unary_rpc_method_handler(
            _guarded(fn),
            request_deserializer=_lenient(req),
            response_serializer=lambda m: m.SerializeToString(),
        )
        for name, (req, fn) in methods.items()
    }
    if stream:
        handlers["Stream"] = grpc.stream_stream_rpc_method_handler(
            servicer.Stream,
            request_deserializer=_lenient(pb.StreamRequest),
            response_serializer=lambda m: m.SerializeToString(),
        )
    return grpc.method_handlers_generic_handler(GRPC_SERVICE, handlers)


def _channel_options(opt: GrpcOptions) -> list[tuple[str, int]]:
    ms = int(opt.keepalive_s * 1000)
    return [
        ("grpc.max_receive_message_length", opt.max_message_bytes),
        ("grpc.max_send_message_length", opt.max_message_bytes),
        ("grpc.keepalive_time_ms", ms),  # ping idle clients so dead robots are noticed
        ("grpc.keepalive_timeout_ms", 10_000),
        ("grpc.keepalive_permit_without_calls", 1),
        ("grpc.http2.min_ping_interval_without_data_ms", 5_000),  # clients may ping every 5 s
        ("grpc.http2.max_pings_without_data", 0),
        ("grpc.so_reuseport", 0),  # two servers on one port would split sessions between them
    ]


def _credentials(opt: GrpcOptions) -> grpc.ServerCredentials | None:
    if opt.tls_cert is None and opt.tls_key is None:
        return None
    if opt.tls_cert is None or opt.tls_key is None:
        raise ValueError("TLS needs both --tls-cert and --tls-key")
    ca = Path(opt.tls_client_ca).read_bytes() if opt.tls_client_ca else None
    pair = [(Path(opt.tls_key).read_bytes(), Path(opt.tls_cert).read_bytes())]
    return grpc.ssl_server_credentials(pair, root_certificates=ca, require_client_auth=ca is not None)


class GrpcServer:
    """A started gRPC server: ``port`` is the bound one; ``drain`` then ``stop`` shut it down."""

    def __init__(self, core: PolicyCore, opt: GrpcOptions) -> None:
        table = TokenTable(tokens(opt.token) + opt.tokens)
        interceptors = [TokenAuthInterceptor(table)] if table else []
        self.server = grpc.server(
            futures.ThreadPoolExecutor(opt.max_workers, thread_name_prefix="grpc"),
            interceptors=interceptors,
            options=_channel_options(opt),
            maximum_concurrent_rpcs=opt.max_workers * 4,
        )
        self.server.add_generic_rpc_handlers((_policy_handlers(PolicyServicer(core, table), opt.stream),))
        self.health = health.HealthServicer()
        health_pb2_grpc.add_HealthServicer_to_server(self.health, self.server)
        if opt.reflection:
            from grpc_reflection.v1alpha import reflection  # server extra

            names = (
                pb.DESCRIPTOR.services_by_name["PolicyService"].full_name,
                health.SERVICE_NAME,
                reflection.SERVICE_NAME,
            )
            reflection.enable_server_reflection(names, self.server)
        address = f"{opt.host}:{opt.port}"
        creds = _credentials(opt)
        self.port = (
            self.server.add_secure_port(address, creds) if creds else self.server.add_insecure_port(address)
        )
        if self.port == 0:
            raise OSError(f"gRPC could not bind {address}")
        self.address = f"{opt.host}:{self.port}"
        self.tls, self.token_auth = creds is not None, bool(table)
        self.authenticates = bool(table) or opt.tls_client_ca is not None  # every call names a principal
        self.server.start()
        self.set_serving(True)

    def describe(self) -> str:
        auth = ", token auth" if self.token_auth else ""
        return f"gRPC listening on {self.address} ({'TLS' if self.tls else 'insecure'}{auth})"

    def set_serving(self, serving: bool) -> None:
        """The health service's answer (NOT_SERVING while draining)."""
        status = (
            health_pb2.HealthCheckResponse.SERVING if serving else health_pb2.HealthCheckResponse.NOT_SERVING
        )
        for name in ("", GRPC_SERVICE):
            self.health.set(name, status)

    def stop(self, grace_s: float) -> None:
        """Refuse new calls, let in-flight ones finish for up to ``grace_s``, then close."""
        self.server.stop(grace_s).wait()


__all__ = ["Code", "GrpcOptions", "GrpcServer", "PolicyServicer"]
