from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class DType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    DTYPE_UNSPECIFIED: _ClassVar[DType]
    DTYPE_UINT8: _ClassVar[DType]
    DTYPE_INT32: _ClassVar[DType]
    DTYPE_INT64: _ClassVar[DType]
    DTYPE_FLOAT16: _ClassVar[DType]
    DTYPE_FLOAT32: _ClassVar[DType]
    DTYPE_FLOAT64: _ClassVar[DType]

class Encoding(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ENCODING_RAW: _ClassVar[Encoding]
    ENCODING_JPEG: _ClassVar[Encoding]
DTYPE_UNSPECIFIED: DType
DTYPE_UINT8: DType
DTYPE_INT32: DType
DTYPE_INT64: DType
DTYPE_FLOAT16: DType
DTYPE_FLOAT32: DType
DTYPE_FLOAT64: DType
ENCODING_RAW: Encoding
ENCODING_JPEG: Encoding

class Tensor(_message.Message):
    __slots__ = ("dtype", "shape", "data", "encoding")
    DTYPE_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    ENCODING_FIELD_NUMBER: _ClassVar[int]
    dtype: DType
    shape: _containers.RepeatedScalarFieldContainer[int]
    data: bytes
    encoding: Encoding
    def __init__(self, dtype: _Optional[_Union[DType, str]] = ..., shape: _Optional[_Iterable[int]] = ..., data: _Optional[bytes] = ..., encoding: _Optional[_Union[Encoding, str]] = ...) -> None: ...

class Timing(_message.Message):
    __slots__ = ("queue_us", "compute_us", "total_us", "batch_size")
    QUEUE_US_FIELD_NUMBER: _ClassVar[int]
    COMPUTE_US_FIELD_NUMBER: _ClassVar[int]
    TOTAL_US_FIELD_NUMBER: _ClassVar[int]
    BATCH_SIZE_FIELD_NUMBER: _ClassVar[int]
    queue_us: int
    compute_us: int
    total_us: int
    batch_size: int
    def __init__(self, queue_us: _Optional[int] = ..., compute_us: _Optional[int] = ..., total_us: _Optional[int] = ..., batch_size: _Optional[int] = ...) -> None: ...

class GetServerInfoRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class TensorSpec(_message.Message):
    __slots__ = ("dtype", "shape")
    DTYPE_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    dtype: DType
    shape: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, dtype: _Optional[_Union[DType, str]] = ..., shape: _Optional[_Iterable[int]] = ...) -> None: ...

class CameraSpec(_message.Message):
    __slots__ = ("name", "image")
    NAME_FIELD_NUMBER: _ClassVar[int]
    IMAGE_FIELD_NUMBER: _ClassVar[int]
    name: str
    image: TensorSpec
    def __init__(self, name: _Optional[str] = ..., image: _Optional[_Union[TensorSpec, _Mapping]] = ...) -> None: ...

class Limits(_message.Message):
    __slots__ = ("max_message_bytes", "max_sessions", "session_ttl_s", "max_session_age_s", "max_instruction_bytes")
    MAX_MESSAGE_BYTES_FIELD_NUMBER: _ClassVar[int]
    MAX_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    SESSION_TTL_S_FIELD_NUMBER: _ClassVar[int]
    MAX_SESSION_AGE_S_FIELD_NUMBER: _ClassVar[int]
    MAX_INSTRUCTION_BYTES_FIELD_NUMBER: _ClassVar[int]
    max_message_bytes: int
    max_sessions: int
    session_ttl_s: float
    max_session_age_s: float
    max_instruction_bytes: int
    def __init__(self, max_message_bytes: _Optional[int] = ..., max_sessions: _Optional[int] = ..., session_ttl_s: _Optional[float] = ..., max_session_age_s: _Optional[float] = ..., max_instruction_bytes: _Optional[int] = ...) -> None: ...

class ServerInfo(_message.Message):
    __slots__ = ("protocol_version", "model_id", "mode", "horizon", "num_blocks", "block_size", "steps_per_block", "action_dim", "control_hz", "cameras", "proprio", "tactile", "tactile_on_start", "tactile_on_push", "image_encodings", "limits", "device", "active_sessions", "schedule_window", "context_encoder", "replica_id", "reads_last_action")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    MODEL_ID_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    HORIZON_FIELD_NUMBER: _ClassVar[int]
    NUM_BLOCKS_FIELD_NUMBER: _ClassVar[int]
    BLOCK_SIZE_FIELD_NUMBER: _ClassVar[int]
    STEPS_PER_BLOCK_FIELD_NUMBER: _ClassVar[int]
    ACTION_DIM_FIELD_NUMBER: _ClassVar[int]
    CONTROL_HZ_FIELD_NUMBER: _ClassVar[int]
    CAMERAS_FIELD_NUMBER: _ClassVar[int]
    PROPRIO_FIELD_NUMBER: _ClassVar[int]
    TACTILE_FIELD_NUMBER: _ClassVar[int]
    TACTILE_ON_START_FIELD_NUMBER: _ClassVar[int]
    TACTILE_ON_PUSH_FIELD_NUMBER: _ClassVar[int]
    IMAGE_ENCODINGS_FIELD_NUMBER: _ClassVar[int]
    LIMITS_FIELD_NUMBER: _ClassVar[int]
    DEVICE_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    SCHEDULE_WINDOW_FIELD_NUMBER: _ClassVar[int]
    CONTEXT_ENCODER_FIELD_NUMBER: _ClassVar[int]
    REPLICA_ID_FIELD_NUMBER: _ClassVar[int]
    READS_LAST_ACTION_FIELD_NUMBER: _ClassVar[int]
    protocol_version: str
    model_id: str
    mode: str
    horizon: int
    num_blocks: int
    block_size: int
    steps_per_block: int
    action_dim: int
    control_hz: float
    cameras: _containers.RepeatedCompositeFieldContainer[CameraSpec]
    proprio: TensorSpec
    tactile: TensorSpec
    tactile_on_start: bool
    tactile_on_push: bool
    image_encodings: _containers.RepeatedScalarFieldContainer[Encoding]
    limits: Limits
    device: str
    active_sessions: int
    schedule_window: int
    context_encoder: str
    replica_id: str
    reads_last_action: bool
    def __init__(self, protocol_version: _Optional[str] = ..., model_id: _Optional[str] = ..., mode: _Optional[str] = ..., horizon: _Optional[int] = ..., num_blocks: _Optional[int] = ..., block_size: _Optional[int] = ..., steps_per_block: _Optional[int] = ..., action_dim: _Optional[int] = ..., control_hz: _Optional[float] = ..., cameras: _Optional[_Iterable[_Union[CameraSpec, _Mapping]]] = ..., proprio: _Optional[_Union[TensorSpec, _Mapping]] = ..., tactile: _Optional[_Union[TensorSpec, _Mapping]] = ..., tactile_on_start: _Optional[bool] = ..., tactile_on_push: _Optional[bool] = ..., image_encodings: _Optional[_Iterable[_Union[Encoding, str]]] = ..., limits: _Optional[_Union[Limits, _Mapping]] = ..., device: _Optional[str] = ..., active_sessions: _Optional[int] = ..., schedule_window: _Optional[int] = ..., context_encoder: _Optional[str] = ..., replica_id: _Optional[str] = ..., reads_last_action: _Optional[bool] = ...) -> None: ...

class StartChunkRequest(_message.Message):
    __slots__ = ("session_id", "sequence", "images", "proprio", "instruction", "tactile", "seed", "request_id", "open_session_id", "last_action")
    class ImagesEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: Tensor
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[Tensor, _Mapping]] = ...) -> None: ...
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    IMAGES_FIELD_NUMBER: _ClassVar[int]
    PROPRIO_FIELD_NUMBER: _ClassVar[int]
    INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    TACTILE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    OPEN_SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    LAST_ACTION_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    sequence: int
    images: _containers.MessageMap[str, Tensor]
    proprio: Tensor
    instruction: str
    tactile: Tensor
    seed: int
    request_id: str
    open_session_id: str
    last_action: Tensor
    def __init__(self, session_id: _Optional[str] = ..., sequence: _Optional[int] = ..., images: _Optional[_Mapping[str, Tensor]] = ..., proprio: _Optional[_Union[Tensor, _Mapping]] = ..., instruction: _Optional[str] = ..., tactile: _Optional[_Union[Tensor, _Mapping]] = ..., seed: _Optional[int] = ..., request_id: _Optional[str] = ..., open_session_id: _Optional[str] = ..., last_action: _Optional[_Union[Tensor, _Mapping]] = ...) -> None: ...

class PushTactileRequest(_message.Message):
    __slots__ = ("session_id", "sequence", "chunk_id", "tactile")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    CHUNK_ID_FIELD_NUMBER: _ClassVar[int]
    TACTILE_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    sequence: int
    chunk_id: int
    tactile: Tensor
    def __init__(self, session_id: _Optional[str] = ..., sequence: _Optional[int] = ..., chunk_id: _Optional[int] = ..., tactile: _Optional[_Union[Tensor, _Mapping]] = ...) -> None: ...

class BlockReply(_message.Message):
    __slots__ = ("session_id", "sequence", "chunk_id", "block_index", "first_step", "actions", "last_block", "seed", "replayed", "timing", "flow_times")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    CHUNK_ID_FIELD_NUMBER: _ClassVar[int]
    BLOCK_INDEX_FIELD_NUMBER: _ClassVar[int]
    FIRST_STEP_FIELD_NUMBER: _ClassVar[int]
    ACTIONS_FIELD_NUMBER: _ClassVar[int]
    LAST_BLOCK_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    REPLAYED_FIELD_NUMBER: _ClassVar[int]
    TIMING_FIELD_NUMBER: _ClassVar[int]
    FLOW_TIMES_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    sequence: int
    chunk_id: int
    block_index: int
    first_step: int
    actions: Tensor
    last_block: bool
    seed: int
    replayed: bool
    timing: Timing
    flow_times: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, session_id: _Optional[str] = ..., sequence: _Optional[int] = ..., chunk_id: _Optional[int] = ..., block_index: _Optional[int] = ..., first_step: _Optional[int] = ..., actions: _Optional[_Union[Tensor, _Mapping]] = ..., last_block: _Optional[bool] = ..., seed: _Optional[int] = ..., replayed: _Optional[bool] = ..., timing: _Optional[_Union[Timing, _Mapping]] = ..., flow_times: _Optional[_Iterable[float]] = ...) -> None: ...

class StreamRequest(_message.Message):
    __slots__ = ("start_chunk", "push_tactile", "timeout_ms")
    START_CHUNK_FIELD_NUMBER: _ClassVar[int]
    PUSH_TACTILE_FIELD_NUMBER: _ClassVar[int]
    TIMEOUT_MS_FIELD_NUMBER: _ClassVar[int]
    start_chunk: StartChunkRequest
    push_tactile: PushTactileRequest
    timeout_ms: int
    def __init__(self, start_chunk: _Optional[_Union[StartChunkRequest, _Mapping]] = ..., push_tactile: _Optional[_Union[PushTactileRequest, _Mapping]] = ..., timeout_ms: _Optional[int] = ...) -> None: ...

class StreamError(_message.Message):
    __slots__ = ("code", "message")
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    code: str
    message: str
    def __init__(self, code: _Optional[str] = ..., message: _Optional[str] = ...) -> None: ...

class StreamReply(_message.Message):
    __slots__ = ("block", "error")
    BLOCK_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    block: BlockReply
    error: StreamError
    def __init__(self, block: _Optional[_Union[BlockReply, _Mapping]] = ..., error: _Optional[_Union[StreamError, _Mapping]] = ...) -> None: ...

class EndSessionRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class EndSessionReply(_message.Message):
    __slots__ = ("session_id", "freed_bytes")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    FREED_BYTES_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    freed_bytes: int
    def __init__(self, session_id: _Optional[str] = ..., freed_bytes: _Optional[int] = ...) -> None: ...
