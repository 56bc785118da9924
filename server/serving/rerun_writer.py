"""Every Rerun call of the server's session recording: the only server module that imports ``rerun``.

Used by the recording thread of :class:`~tacforcing.server.serving.rerun_log.RerunObserver` only;
the entity tree and the blueprint are described there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from tacforcing.client.viz import DEFAULT_FINGERTIPS, chunk_flow_times, log_touch_tiled, tiled_touch_views
from tacforcing.server.serving.options import RerunOptions
from tacforcing.server.serving.rerun_log import Ended, Event, Refused, Served, ServedConfig

APP_ID = "tacforcing_server"
TABS = 16  # per-session tabs in the blueprint (the newest sessions); every session stays recorded


@dataclass
class _Seen:
    """What the recording thread knows of a session."""

    step: int = 0  # control steps served so far
    chunk: int = 0


class RerunWriter:
    """Every Rerun call; used by the recording thread only."""

    def __init__(self, opt: RerunOptions, config: ServedConfig) -> None:
        import rerun as rr  # optional dependency (the viz extra): imported here only

        self.rr, self.config = rr, config
        m = config.num_fingertips
        self.fingertips = (
            DEFAULT_FINGERTIPS if m == len(DEFAULT_FINGERTIPS) else tuple(f"tip{i}" for i in range(m))
        )
        self.rec = rr.RecordingStream(APP_ID)
        self.sessions: dict[str, _Seen] = {}
        self.started = time.perf_counter()
        sinks: list[Any] = []
        if opt.save is not None:
            sinks.append(rr.FileSink(str(opt.save)))
        if opt.connect is not None:
            sinks.append(rr.GrpcSink(opt.connect))
        self.rec.set_sinks(*sinks, default_blueprint=self.blueprint())

    # ---------------------------------------------------------------- events
    def write(self, event: Event) -> None:
        if isinstance(event, Served):
            self._served(event)
        elif isinstance(event, Refused):
            self._refused(event)
        else:
            self._ended(event)

    def _served(self, ev: Served) -> None:
        rr, b = self.rr, ev.block
        seen, root = self._session(b.session_id), f"sessions/{b.session_id}"
        self._time(ev.at, seen.step)
        if ev.block.replayed:
            self._event(
                root, f"block {b.block_index} of chunk {b.chunk_id} sent again (retry over {ev.transport})"
            )
            return
        if b.chunk_id != seen.chunk:
            seen.chunk = b.chunk_id
            self._event(root, f"chunk {b.chunk_id} started over {ev.transport} (seed {b.seed})")
        if ev.tactile is not None:
            log_touch_tiled(rr, self.rec, f"{root}/tactile", ev.tactile)
        actions = np.asarray(b.actions, np.float64)
        n = actions.shape[0]
        self.rec.send_columns(
            f"{root}/actions",
            indexes=[
                rr.TimeColumn("step", sequence=seen.step + np.arange(n)),
                rr.TimeColumn("time", duration=np.full(n, ev.at - self.started)),
            ],
            columns=rr.Scalars.columns(scalars=actions),
        )
        self.rec.log(f"{root}/schedule/block_index", rr.Scalars(float(b.block_index)))
        self.rec.log(f"{root}/schedule/chunk_id", rr.Scalars(float(b.chunk_id)))
        lam = chunk_flow_times(b, self.config.num_blocks)
        if lam is not None:
            self.rec.log(f"{root}/schedule/flow_time", rr.Scalars(lam))
        t = b.timing
        for name, us in (("queue_ms", t.queue_us), ("compute_ms", t.compute_us), ("total_ms", t.total_us)):
            self.rec.log(f"{root}/timing/{name}", rr.Scalars(us / 1e3))
        self.rec.log(f"{root}/timing/batch_size", rr.Scalars(float(t.batch_size)))
        seen.step += n

    def _refused(self, ev: Refused) -> None:
        known = ev.session_id in self.sessions  # an unknown id gets no subtree of its own
        root = f"sessions/{ev.session_id}" if known else "server"
        self._time(ev.at, self.sessions[ev.session_id].step if known else None)
        who = "" if known or not ev.session_id else f" (session {ev.session_id})"
        self._event(root, f"{ev.kind} refused over {ev.transport}: {ev.code.value}{who}", "WARN")

    def _ended(self, ev: Ended) -> None:
        if ev.session_id in self.sessions:
            self._time(ev.at, self.sessions[ev.session_id].step)
            self._event(f"sessions/{ev.session_id}", "session ended by the client")

    def _session(self, sid: str) -> _Seen:
        seen = self.sessions.get(sid)
        if seen is None:
            seen = self.sessions[sid] = _Seen()
            self._names(f"sessions/{sid}")
            self.rec.send_blueprint(self.blueprint())
        return seen

    def _time(self, at: float, step: int | None) -> None:
        self.rec.reset_time()  # a server line has no step; a session's has its own
        self.rec.set_time("time", duration=at - self.started)
        if step is not None:
            self.rec.set_time("step", sequence=step)

    def _event(self, root: str, text: str, level: str = "INFO") -> None:
        self.rec.log(f"{root}/events", self.rr.TextLog(text, level=level))

    def _names(self, root: str) -> None:
        """Series names, logged once per session as static data."""
        rr, cfg = self.rr, self.config
        self.rec.log(
            f"{root}/actions", rr.SeriesLines(names=[f"a{i}" for i in range(cfg.action_dim)]), static=True
        )
        blocks = [f"block {k + 1}" for k in range(cfg.num_blocks)]
        self.rec.log(f"{root}/schedule/flow_time", rr.SeriesLines(names=blocks), static=True)
        short = root.rsplit("/", 1)[-1][:8]  # the fleet tab shows every session's series side by side
        for path, name in (("timing/total_ms", "total_ms"), ("schedule/block_index", "block_index")):
            self.rec.log(f"{root}/{path}", rr.SeriesLines(names=[f"{name} {short}"]), static=True)

    # ---------------------------------------------------------------- blueprint
    def blueprint(self) -> Any:
        """The fleet tab, then one tab per session (the newest :data:`TABS`)."""
        rrb = self.rr.blueprint
        recent = list(self.sessions)[-TABS:][::-1]
        fleet = rrb.Vertical(
            rrb.TimeSeriesView(
                origin="sessions",
                contents=[f"sessions/{s}/timing/total_ms" for s in recent],
                name="server time per block (ms), every session",
            ),
            rrb.TimeSeriesView(
                origin="sessions",
                contents=[f"sessions/{s}/schedule/block_index" for s in recent],
                name="block index, every session",
            ),
            rrb.TextLogView(origin="/", name="events, every session"),
            name="fleet",
        )
        tabs = [fleet, *(self._session_tab(s) for s in recent)]
        return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=0, name="sessions"), collapse_panels=True)

    def _session_tab(self, sid: str) -> Any:
        rrb, root = self.rr.blueprint, f"sessions/{sid}"
        touch = tiled_touch_views(rrb, f"{root}/tactile", self.fingertips)
        series = rrb.TimeSeriesView
        return rrb.Vertical(
            rrb.Horizontal(*touch, name="touch as received"),
            rrb.Horizontal(
                series(origin=f"{root}/actions", name="actions as served"),
                series(origin=f"{root}/schedule/flow_time", name="flow time per block"),
                series(origin=f"{root}/schedule", contents="$origin/block_index", name="block index"),
                series(origin=f"{root}/timing", name="server time (ms) and batch size"),
            ),
            rrb.TextLogView(origin=f"{root}/events", name="events"),
            row_shares=[4, 3, 1],
            name=sid[:8],
        )

    def close(self) -> None:
        self.rec.flush(timeout_sec=10.0)
        self.rec.disconnect()
