"""Runs inside openpi-client's own environment (numpy < 2; never imports tacforcing).

An unmodified ``WebsocketClientPolicy`` wrapped in ``ActionChunkBroker(policy, action_horizon=B)``,
exactly as openpi robots use it; the simulator lives in the test's process and talks to this
script over stdin/stdout: each frame is a 4-byte big-endian length and an openpi msgpack-numpy map.
In: an observation (or ``{"close": true}``); out: the broker's result for that step.
"""

import struct
import sys

from openpi_client import action_chunk_broker, msgpack_numpy, websocket_client_policy


def read_frame(stream):
    head = stream.read(4)
    if len(head) < 4:
        return None
    return msgpack_numpy.unpackb(stream.read(struct.unpack(">I", head)[0]))


def write_frame(stream, obj):
    data = msgpack_numpy.packb(obj)
    stream.write(struct.pack(">I", len(data)) + data)
    stream.flush()


def main():
    host, port = sys.argv[1], int(sys.argv[2])
    policy = websocket_client_policy.WebsocketClientPolicy(host=host, port=port)
    meta = policy.get_server_metadata()
    broker = action_chunk_broker.ActionChunkBroker(policy, action_horizon=meta["block_size"])
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    write_frame(stdout, meta)
    while True:
        obs = read_frame(stdin)
        if obs is None or obs.get("close"):
            break
        write_frame(stdout, broker.infer(obs))


if __name__ == "__main__":
    main()
