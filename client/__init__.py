"""TacForcing robot client: numpy, grpcio, protobuf, pyzmq and msgpack only.

Never imports torch, mujoco, rerun or the server/simulator packages at import time.
"""

__version__ = "0.1.0"
