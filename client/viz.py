"""Rerun session visualisation: the only client module that imports ``rerun`` (lazily, in ``__init__``).

One recording, timelines ``step`` (control ticks, counted across episodes) and ``time`` (seconds
since the session started). Entities:

    cameras/<name>                 camera frames (every ``image_every`` ticks)
    tactile/<fingertip>/normal     normal force per taxel as a heat map (``.../shear``, ``.../slip``: magnitudes)
    actions/executed               the action sent each tick (held ticks included), one series per dim
    actions/planned                each block as the server planned it, at the steps it was due
    robot/held                     1 on held ticks
    schedule/{chunk_id, block_index, next_block}, schedule/flow_time   the block schedule
    latency/{stall_ms, rtt_ms, server_ms}                              per block
    events                         faults, rejections, reconnects (text log)

Sinks: a ``.rrd`` file, a running viewer (``connect``), or a local gRPC server on 127.0.0.1 (``serve``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from tacforcing.client.api import Block, ServerInfo
from tacforcing.client.robots.base import Robot, RobotSpec

APP_ID = "tacforcing_client"
DEFAULT_FINGERTIPS = ("lh_thumb", "lh_index", "rh_thumb", "rh_index")


def chunk_flow_times(block: Block, num_blocks: int) -> np.ndarray | None:
    """Flow time of every block of the chunk once ``block`` was sent, as the server reported it:
    1 for blocks 1 … ``block_index``, then the reply's ``flow_times`` of the unfinished ones.
    None when the reply carries none for a block that is not the last (an older server)."""
    if len(block.flow_times) != num_blocks - block.block_index:
        return None
    return np.concatenate([np.ones(block.block_index), np.asarray(block.flow_times, np.float64)])


class SessionViz:
    """A :class:`~tacforcing.client.loop.LoopObserver` that logs the session to Rerun."""

    def __init__(
        self,
        *,
        save: str | None = None,
        connect: str | None = None,
        serve_port: int | None = None,
        fingertips: tuple[str, ...] = DEFAULT_FINGERTIPS,
        image_every: int = 1,
    ) -> None:
        import rerun as rr  # optional dependency (the viz extra): imported here only

        self.rr = rr
        self.rec = rr.RecordingStream(APP_ID)
        self.fingertips, self.image_every = fingertips, max(1, image_every)
        self._sinks = (save, connect, serve_port)
        self._started, self._offset, self._last_step, self._spec = time.monotonic(), 0, -1, None
        self.info: ServerInfo | None = None

    # ---------------------------------------------------------------- sinks
    def _open(self, spec: RobotSpec) -> None:
        rr, bp = self.rr, self.blueprint(spec)
        save, connect, serve_port = self._sinks
        if save:
            self.rec.save(save, default_blueprint=bp)
        elif connect:
            self.rec.connect_grpc(connect, default_blueprint=bp)
        elif serve_port is not None:
            self.rec.set_sinks(rr.GrpcServerSink(bind_ip="127.0.0.1", port=serve_port))
            self.rec.send_blueprint(bp)
        names = list(spec.action_names) or [f"a{i}" for i in range(spec.action_dim)]
        self.rec.log("actions/executed", rr.SeriesLines(names=names), static=True)
        self.rec.log("actions/planned", rr.SeriesPoints(names=[f"{n} (plan)" for n in names]), static=True)

    def blueprint(self, spec: RobotSpec) -> Any:
        rrb = self.rr.blueprint
        cams = [rrb.Spatial2DView(origin=f"cameras/{c}", name=c) for c in spec.cameras]
        touch = [rrb.Spatial2DView(origin=f"tactile/{t}", name=t) for t in self.fingertips]
        series = [
            rrb.TimeSeriesView(origin="actions", name="actions: executed / planned"),
            rrb.TimeSeriesView(origin="schedule", name="block schedule"),
            rrb.TimeSeriesView(origin="latency", name="stall / round trip (ms)"),
        ]
        return rrb.Blueprint(
            rrb.Vertical(
                rrb.Horizontal(*cams),
                rrb.Horizontal(*touch),
                rrb.Horizontal(*series),
                rrb.TextLogView(origin="events", name="events"),
                row_shares=[3, 2, 3, 1],
            ),
            collapse_panels=True,
        )

    # ---------------------------------------------------------------- observer hooks
    def on_start(self, info: ServerInfo | None, spec: RobotSpec) -> None:
        if self._spec is None:
            self._open(spec)
        self._spec, self.info = spec, info
        self._offset = self._last_step + 1  # a new episode continues the step timeline
        self.on_event(0, "episode", f"model {info.model_id if info else '?'}")

    def _time(self, step: int) -> int:
        global_step = self._offset + step
        self._last_step = max(self._last_step, global_step)
        self.rec.set_time("step", sequence=global_step)
        self.rec.set_time("time", duration=time.monotonic() - self._started)
        return global_step

    def on_tick(self, step: int, robot: Robot, action: np.ndarray, held: bool) -> None:
        rr = self.rr
        self._time(step)
        self.rec.log("actions/executed", rr.Scalars(np.asarray(action, np.float64)))
        self.rec.log("robot/held", rr.Scalars(float(held)))
        if step % self.image_every == 0:
            for cam, image in robot.observe().images.items():
                self.rec.log(f"cameras/{cam}", rr.Image(image))
        self._log_tactile(robot.read_tactile())

    def _log_tactile(self, tactile: np.ndarray) -> None:
        rr = self.rr
        for tip, pads in zip(self.fingertips, np.asarray(tactile, np.float32), strict=False):
            self.rec.log(f"tactile/{tip}/normal", rr.DepthImage(pads[0], meter=1.0, colormap="turbo"))
            if pads.shape[0] >= 5:  # shear x/y and slip x/y: show their magnitudes
                shear, slip = np.hypot(pads[1], pads[2]), np.hypot(pads[3], pads[4])
                self.rec.log(f"tactile/{tip}/shear", rr.DepthImage(shear, meter=1.0, colormap="viridis"))
                self.rec.log(f"tactile/{tip}/slip", rr.DepthImage(slip, meter=1.0, colormap="viridis"))

    def on_block(self, step: int, block: Block, stall_s: float) -> None:
        rr = self.rr
        global_step = self._time(step)
        n = block.actions.shape[0]
        self.rec.send_columns(
            "actions/planned",
            indexes=[rr.TimeColumn("step", sequence=global_step + np.arange(n))],
            columns=rr.Scalars.columns(scalars=np.asarray(block.actions, np.float64)),
        )
        k = self.info.num_blocks if self.info else block.block_index
        self.rec.log("schedule/chunk_id", rr.Scalars(float(block.chunk_id)))
        self.rec.log("schedule/block_index", rr.Scalars(float(block.block_index)))
        self.rec.log("schedule/next_block", rr.Scalars(float(block.block_index % k + 1)))
        lam = chunk_flow_times(block, k)
        if lam is not None:
            self.rec.log("schedule/flow_time", rr.Scalars(lam))
        self.rec.log("latency/stall_ms", rr.Scalars(stall_s * 1e3))
        self.rec.log("latency/rtt_ms", rr.Scalars(block.rtt_s * 1e3))
        self.rec.log("latency/server_ms", rr.Scalars(block.timing.total_us / 1e3))

    def on_event(self, step: int, kind: str, detail: str) -> None:
        self._time(step)
        level = "WARN" if kind == "fault" else "INFO"
        self.rec.log("events", self.rr.TextLog(f"{kind}: {detail}", level=level))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
