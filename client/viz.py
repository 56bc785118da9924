"""Rerun session visualisation: the only client module that imports ``rerun`` (lazily, in ``__init__``).

One recording; every episode has its own entity tree, named by task and seed, and its own tab in
the blueprint (re-sent when an episode starts, so the newest is shown and nothing needs arranging):

    episodes/<task>/seed_<seed>/cameras/<name>              camera frames (every ``image_every`` ticks)
    …/tactile/<fingertip>/{normal, shear, slip}             per taxel: normal force, |shear|, |slip|
    …/actions/executed, …/actions/planned                   what was sent each tick / each block as planned
    …/robot/held                                            1 on held ticks
    …/schedule/blocks/{block_index, next_block}             the block just received, the one due next
    …/schedule/chunk/chunk_id                               the chunk it belongs to
    …/schedule/flow_time                                    flow time of block 1 … K ("block k" series)
    …/latency/{stall_ms, rtt_ms, server_ms}                 per block
    …/events                                                faults, rejections, reconnects (text log)
    events                                                  one line as each episode starts and ends

Timelines: ``step`` (control tick of the episode, from 0: episodes line up), ``episode`` (its index
in the session) and ``time`` (seconds since the session started). Tell the recorder which episode
comes next with :meth:`SessionViz.episode` (task, seed) and how it ended with :meth:`SessionViz.end`.

Sinks: a ``.rrd`` file, a running viewer (``connect``), or a local gRPC server on 127.0.0.1 (``serve``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from tacforcing.client.api import Block, ServerInfo
from tacforcing.client.robots.base import Robot, RobotSpec

APP_ID = "tacforcing_client"
DEFAULT_FINGERTIPS = ("lh_thumb", "lh_index", "rh_thumb", "rh_index")
TOUCH_CHANNELS = ("normal", "shear", "slip")  # each in its own view: one image would hide another
TOUCH_COLORMAPS = {"normal": "turbo", "shear": "viridis", "slip": "magma"}


def chunk_flow_times(block: Block, num_blocks: int) -> np.ndarray | None:
    """Flow time of every block of the chunk once ``block`` was sent, as the server reported it:
    1 for blocks 1 … ``block_index``, then the reply's ``flow_times`` of the unfinished ones.
    None when the reply carries none for a block that is not the last."""
    if len(block.flow_times) != num_blocks - block.block_index:
        return None
    return np.concatenate([np.ones(block.block_index), np.asarray(block.flow_times, np.float64)])


def touch_views(rrb: Any, root: str, fingertips: tuple[str, ...]) -> list[Any]:
    """One 2-D view per fingertip and touch channel of what :func:`log_touch` writes under ``root``,
    channel by channel (a grid of ``len(fingertips)`` columns puts each channel on a row)."""
    return [
        rrb.Spatial2DView(origin=f"{root}/{tip}/{channel}", name=f"{tip} {channel}")
        for channel in TOUCH_CHANNELS
        for tip in fingertips
    ]


def log_touch(rr: Any, rec: Any, root: str, fingertips: tuple[str, ...], tactile: np.ndarray) -> None:
    """``root/<fingertip>/{normal, shear, slip}`` of one (M, C, h, w) reading, as depth images
    (shear and slip as the magnitudes of their x/y channels when C >= 5)."""
    for channel, maps in touch_channels(tactile).items():
        for tip, pad in zip(fingertips, maps, strict=False):
            rec.log(
                f"{root}/{tip}/{channel}", rr.DepthImage(pad, meter=1.0, colormap=TOUCH_COLORMAPS[channel])
            )


def touch_channels(tactile: np.ndarray) -> dict[str, np.ndarray]:
    """(M, h, w) per shown channel of one (M, C, h, w) reading: normal, and with C >= 5 the shear and
    slip magnitudes of their x/y channels."""
    pads = np.asarray(tactile, np.float32)
    shown = {"normal": pads[:, 0]}
    if pads.shape[1] >= 5:
        shown["shear"] = np.hypot(pads[:, 1], pads[:, 2])
        shown["slip"] = np.hypot(pads[:, 3], pads[:, 4])
    return shown


def tiled_touch_views(rrb: Any, root: str, fingertips: tuple[str, ...]) -> list[Any]:
    """One 2-D view per touch channel of what :func:`log_touch_tiled` writes under ``root``."""
    names = " | ".join(fingertips)
    return [
        rrb.Spatial2DView(origin=f"{root}/{channel}", name=f"{channel}: {names}")
        for channel in TOUCH_CHANNELS
    ]


def log_touch_tiled(rr: Any, rec: Any, root: str, tactile: np.ndarray) -> None:
    """``root/{normal, shear, slip}`` of one (M, C, h, w) reading: each channel one image with the
    fingertips side by side, a one-taxel gap between them — 3 logs a reading instead of 3·M, for a
    recorder that must keep up with a fleet (the server's)."""
    for channel, maps in touch_channels(tactile).items():
        m, h, w = maps.shape
        row = np.zeros((h, m * (w + 1) - 1), np.float32)
        for i, pad in enumerate(maps):
            row[:, i * (w + 1) : i * (w + 1) + w] = pad
        rec.log(f"{root}/{channel}", rr.DepthImage(row, meter=1.0, colormap=TOUCH_COLORMAPS[channel]))


@dataclass(frozen=True)
class Episode:
    index: int  # in the session, from 0
    task: str
    seed: int | None
    repeat: bool = False  # this task and seed already ran in the session

    @property
    def label(self) -> str:
        named = f"{self.task} seed {self.seed}" if self.seed is not None else f"{self.task} {self.index}"
        return f"{named} (#{self.index})" if self.repeat else named

    @property
    def root(self) -> str:
        """``episodes/<task>/seed_<seed>`` (``…_run<index>`` when that task and seed ran before)."""
        leaf = f"seed_{self.seed}" if self.seed is not None else f"episode_{self.index}"
        return f"episodes/{self.task}/{leaf}" + (f"_run{self.index}" if self.repeat else "")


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
        self._started, self._opened = time.monotonic(), False
        self._next: tuple[str, int | None] | None = None
        self.episodes: list[Episode] = []
        self.info: ServerInfo | None = None

    # ---------------------------------------------------------------- episodes
    def episode(self, task: str, seed: int | None = None) -> SessionViz:
        """Name the episode that starts next (its entity tree and tab); returns self, so it can be
        handed to the loop as its observer."""
        self._next = (task, seed)
        return self

    def end(self, success: bool | None, failure: str | None = None) -> None:
        """How the current episode ended: a line in its events and in the session's."""
        if not self.episodes:
            return
        ep = self.episodes[-1]
        outcome = "success" if success else f"failure: {failure or 'none'}"
        self.rec.log(f"{ep.root}/events", self.rr.TextLog(f"episode end: {outcome}", level="INFO"))
        self.rec.log("events", self.rr.TextLog(f"episode {ep.index} ({ep.label}) ended: {outcome}"))

    @property
    def root(self) -> str:
        return self.episodes[-1].root

    # ---------------------------------------------------------------- sinks and blueprint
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
        self._opened = True

    def blueprint(self, spec: RobotSpec) -> Any:
        """A tab per episode so far (the newest active) and the session's events below."""
        rrb = self.rr.blueprint
        tabs = [self._episode_tab(ep, spec) for ep in self.episodes]
        return rrb.Blueprint(
            rrb.Vertical(
                rrb.Tabs(*tabs, active_tab=len(tabs) - 1 if tabs else None, name="episodes"),
                rrb.TextLogView(origin="events", name="session: episodes"),
                row_shares=[12, 1],
            ),
            collapse_panels=True,
        )

    def _episode_tab(self, ep: Episode, spec: RobotSpec) -> Any:
        rrb, root = self.rr.blueprint, ep.root
        cams = [rrb.Spatial2DView(origin=f"{root}/cameras/{c}", name=c) for c in spec.cameras]
        touch = touch_views(rrb, f"{root}/tactile", self.fingertips)
        series = rrb.TimeSeriesView
        return rrb.Vertical(
            rrb.Horizontal(*cams, name="cameras"),
            rrb.Grid(*touch, grid_columns=len(self.fingertips), name="touch"),
            rrb.Horizontal(
                series(origin=f"{root}/actions", name="actions: executed / planned"),
                series(origin=f"{root}/robot", name="held (1 = holding)"),
            ),
            rrb.Horizontal(
                series(origin=f"{root}/schedule/blocks", name="block schedule: block index"),
                series(origin=f"{root}/schedule/chunk", name="block schedule: chunk"),
                series(origin=f"{root}/schedule/flow_time", name="block schedule: flow time per block"),
                series(origin=f"{root}/latency", name="stall / round trip (ms)"),
            ),
            rrb.TextLogView(origin=f"{root}/events", name="events"),
            row_shares=[3, 5, 2, 2, 1],
            name=ep.label,
        )

    def _names(self, spec: RobotSpec) -> None:
        """Series names, logged once per episode as static data."""
        rr, root = self.rr, self.root
        names = list(spec.action_names) or [f"a{i}" for i in range(spec.action_dim)]
        self.rec.log(f"{root}/actions/executed", rr.SeriesLines(names=names), static=True)
        self.rec.log(
            f"{root}/actions/planned", rr.SeriesPoints(names=[f"{n} (plan)" for n in names]), static=True
        )
        self.rec.log(f"{root}/robot/held", rr.SeriesLines(names=["held"]), static=True)
        for name in ("block_index", "next_block"):
            self.rec.log(f"{root}/schedule/blocks/{name}", rr.SeriesLines(names=[name]), static=True)
        self.rec.log(f"{root}/schedule/chunk/chunk_id", rr.SeriesLines(names=["chunk_id"]), static=True)
        if self.info is not None:
            blocks = [f"block {k + 1}" for k in range(self.info.num_blocks)]
            self.rec.log(f"{root}/schedule/flow_time", rr.SeriesLines(names=blocks), static=True)

    # ---------------------------------------------------------------- observer hooks
    def on_start(self, info: ServerInfo | None, spec: RobotSpec) -> None:
        task, seed = self._next or ("episode", None)
        self._next = None
        index = len(self.episodes)
        ep = Episode(index, task, seed)
        if any(e.root == ep.root for e in self.episodes):  # the same seed again: keep both
            ep = Episode(index, task, seed, repeat=True)
        self.episodes.append(ep)
        self.info = info
        if not self._opened:
            self._open(spec)
        else:
            self.rec.send_blueprint(self.blueprint(spec))
        self._names(spec)
        model = info.model_id if info else "?"
        self._time(0)
        self.rec.log(f"{ep.root}/events", self.rr.TextLog(f"episode start: {ep.label}, model {model}"))
        self.rec.log("events", self.rr.TextLog(f"episode {index} ({ep.label}) started, model {model}"))

    def _time(self, step: int) -> None:
        self.rec.set_time("episode", sequence=self.episodes[-1].index)
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("time", duration=time.monotonic() - self._started)

    def on_tick(self, step: int, robot: Robot, action: np.ndarray, held: bool) -> None:
        rr, root = self.rr, self.root
        self._time(step)
        self.rec.log(f"{root}/actions/executed", rr.Scalars(np.asarray(action, np.float64)))
        self.rec.log(f"{root}/robot/held", rr.Scalars(float(held)))
        if step % self.image_every == 0:
            for cam, image in robot.observe().images.items():
                self.rec.log(f"{root}/cameras/{cam}", rr.Image(image))
        self._log_tactile(robot.read_tactile())

    def _log_tactile(self, tactile: np.ndarray) -> None:
        log_touch(self.rr, self.rec, f"{self.root}/tactile", self.fingertips, tactile)

    def on_block(self, step: int, block: Block, stall_s: float) -> None:
        rr, root = self.rr, self.root
        self._time(step)
        n = block.actions.shape[0]
        self.rec.send_columns(
            f"{root}/actions/planned",
            indexes=[
                rr.TimeColumn("step", sequence=step + np.arange(n)),
                rr.TimeColumn("episode", sequence=np.full(n, self.episodes[-1].index)),
            ],
            columns=rr.Scalars.columns(scalars=np.asarray(block.actions, np.float64)),
        )
        k = self.info.num_blocks if self.info else block.block_index
        self.rec.log(f"{root}/schedule/chunk/chunk_id", rr.Scalars(float(block.chunk_id)))
        self.rec.log(f"{root}/schedule/blocks/block_index", rr.Scalars(float(block.block_index)))
        self.rec.log(f"{root}/schedule/blocks/next_block", rr.Scalars(float(block.block_index % k + 1)))
        lam = chunk_flow_times(block, k)
        if lam is not None:
            self.rec.log(f"{root}/schedule/flow_time", rr.Scalars(lam))
        self.rec.log(f"{root}/latency/stall_ms", rr.Scalars(stall_s * 1e3))
        self.rec.log(f"{root}/latency/rtt_ms", rr.Scalars(block.rtt_s * 1e3))
        self.rec.log(f"{root}/latency/server_ms", rr.Scalars(block.timing.total_us / 1e3))

    def on_event(self, step: int, kind: str, detail: str) -> None:
        level = "WARN" if kind == "fault" else "INFO"
        if not self.episodes:  # before any episode started: the session's log
            self.rec.log("events", self.rr.TextLog(f"{kind}: {detail}", level=level))
            return
        self._time(step)
        self.rec.log(f"{self.root}/events", self.rr.TextLog(f"{kind}: {detail}", level=level))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
