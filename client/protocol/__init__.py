"""The wire contract, importable by the robot client.

- ``messages``: the vocabulary (``ServerInfo``, ``Block``, the requests), used by both sides;
- ``errors``: the one error ``Code`` enum and ``PolicyError``;
- ``proto_codec`` (gRPC) and ``msgpack_codec`` (ZeroMQ): one codec per wire format, both directions;
- ``tensors`` (numpy <-> proto ``Tensor``), ``msgpack_ndarray`` (msgpack's ndarray extension);
- generated ``policy_pb2`` / ``policy_pb2_grpc`` (regenerate with ``python protos/generate.py``).

numpy, protobuf, grpcio and msgpack only: never torch or server code.
"""

PROTOCOL_VERSION = "tacforcing.v1"
GRPC_SERVICE = "tacforcing.v1.PolicyService"
MAX_MESSAGE_BYTES = 4 << 20  # default cap on one message, both sides and both transports
