"""The wire contract, importable by the robot client: generated protobuf/gRPC code
(``policy_pb2``, ``policy_pb2_grpc``; regenerate with ``python protos/generate.py``), the numpy <-> proto
``Tensor`` conversion (``tensors``) and the msgpack ndarray codec of the ZeroMQ transport
(``msgpack_codec``). numpy, protobuf, grpcio and msgpack only: never torch or server code.
"""

PROTOCOL_VERSION = "tacforcing.v1"
GRPC_SERVICE = "tacforcing.v1.PolicyService"

# Error codes: gRPC status names, used verbatim in ZeroMQ error replies (protos/ZMQ_SPEC.md).
ERROR_CODES = (
    "INVALID_ARGUMENT", "NOT_FOUND", "FAILED_PRECONDITION", "RESOURCE_EXHAUSTED",
    "UNAVAILABLE", "UNAUTHENTICATED", "DEADLINE_EXCEEDED", "INTERNAL",
)
