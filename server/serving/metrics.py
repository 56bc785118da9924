"""Prometheus metrics of one serving process (``tacforcing serve --metrics-port P``).

On the request path only counters and histogram observations (from the reply's own
:class:`~tacforcing.client.protocol.messages.Timing`); live sessions, evictions and the batcher's
counters are read when Prometheus scrapes. Each app has its own registry, so several apps (tests)
can live in one process.
"""

from __future__ import annotations

from collections.abc import Iterator
from importlib import metadata
from typing import TYPE_CHECKING, Protocol

from prometheus_client import (
    CollectorRegistry,
    Counter,
    GCCollector,
    Histogram,
    Info,
    PlatformCollector,
    ProcessCollector,
    start_http_server,
)
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.registry import Collector

from tacforcing.client.protocol.errors import Code
from tacforcing.client.protocol.messages import Block, Reply, Request
from tacforcing.server.serving.options import MetricsOptions

if TYPE_CHECKING:
    from tacforcing.server.serving.core import PolicyCore

# Seconds: per-block server time is milliseconds on a GPU, tens of ms on a CPU.
TIME_BUCKETS = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
BATCH_BUCKETS = (1, 2, 4, 8, 16, 32, 64, 128)
STAGES = ("queue", "compute", "total")


class Dropping(Protocol):
    """What the metrics read of the Rerun recorder (``RerunObserver``)."""

    dropped: int


class ServingMetrics:
    """The :class:`~tacforcing.server.serving.observe.Observer` that counts for Prometheus."""

    def __init__(
        self, core: PolicyCore, registry: CollectorRegistry | None = None, rerun: Dropping | None = None
    ) -> None:
        self.registry = registry or CollectorRegistry()
        r = self.registry
        self.chunks = Counter("tacforcing_chunks", "chunks started", ["transport"], registry=r)
        self.blocks = Counter(
            "tacforcing_blocks", "blocks served (replays excluded)", ["transport"], registry=r
        )
        self.replays = Counter("tacforcing_replays", "cached blocks sent again", ["transport"], registry=r)
        self.errors = Counter("tacforcing_errors", "requests refused", ["code", "transport"], registry=r)
        self.block_seconds = Histogram(
            "tacforcing_block_seconds",
            "server time per block by stage (queue: waiting for the model; total excludes the transport)",
            ["stage"],
            buckets=TIME_BUCKETS,
            registry=r,
        )
        self.batch_size = Histogram(
            "tacforcing_batch_size",
            "size of the model call each block came from",
            buckets=BATCH_BUCKETS,
            registry=r,
        )
        self._stage = {stage: self.block_seconds.labels(stage) for stage in STAGES}
        r.register(_LiveCollector(core, rerun))
        # The process's own families (process_*, python_*), which the default registry would have.
        ProcessCollector(registry=r)
        PlatformCollector(registry=r)
        GCCollector(registry=r)
        info = Info("tacforcing_build", "package version and the model served", registry=r)
        info.info(build_info(core))

    # ---------------------------------------------------------------- Observer
    def replied(self, transport: str, request: Request, reply: Reply) -> None:
        if not isinstance(reply, Block):
            return
        if reply.replayed:
            self.replays.labels(transport).inc()
            return
        self.blocks.labels(transport).inc()
        if reply.block_index == 1:
            self.chunks.labels(transport).inc()
        t = reply.timing
        self._stage["queue"].observe(t.queue_us / 1e6)
        self._stage["compute"].observe(t.compute_us / 1e6)
        self._stage["total"].observe(t.total_us / 1e6)
        if t.batch_size:
            self.batch_size.observe(t.batch_size)

    def failed(self, transport: str, request: Request | None, code: Code) -> None:
        self.errors.labels(code.value, transport).inc()

    # ---------------------------------------------------------------- endpoint
    def serve(self, opt: MetricsOptions) -> MetricsEndpoint:
        return MetricsEndpoint(self.registry, opt)


class MetricsEndpoint:
    """``GET /metrics`` over plain HTTP on a daemon thread."""

    def __init__(self, registry: CollectorRegistry, opt: MetricsOptions) -> None:
        self._server, self._thread = start_http_server(opt.port, addr=opt.host, registry=registry)
        self.port: int = self._server.server_port
        self.address = f"{opt.host}:{self.port}"

    def describe(self) -> str:
        return f"metrics: http://{self.address}/metrics (Prometheus text format)"

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()


class _LiveCollector(Collector):
    """Read at scrape time: live sessions, retained bytes, evictions, the batcher's counters."""

    def __init__(self, core: PolicyCore, rerun: Dropping | None = None) -> None:
        self.core, self.rerun = core, rerun

    def collect(self) -> Iterator[GaugeMetricFamily | CounterMetricFamily]:
        store, stats = self.core.store, self.core.batcher.stats
        yield GaugeMetricFamily("tacforcing_sessions_live", "open sessions", value=len(store))
        yield GaugeMetricFamily("tacforcing_sessions_max", "open sessions at most", value=store.max_sessions)
        yield CounterMetricFamily(
            "tacforcing_evictions", "sessions expired (idle TTL or age cap)", value=store.evictions
        )
        yield CounterMetricFamily("tacforcing_model_calls", "batched model calls", value=stats.calls)
        yield CounterMetricFamily("tacforcing_model_jobs", "requests served by model calls", value=stats.jobs)
        yield GaugeMetricFamily("tacforcing_batch_largest", "largest batch so far", value=stats.largest)
        yield GaugeMetricFamily(
            "tacforcing_draining", "1 while the server drains", value=float(self.core.draining)
        )
        if self.rerun is not None:
            yield CounterMetricFamily(
                "tacforcing_rerun_dropped",
                "Rerun events dropped because the recording queue was full (--rerun-save/--rerun-connect)",
                value=self.rerun.dropped,
            )


def build_info(core: PolicyCore) -> dict[str, str]:
    cfg = core.config
    try:
        version = metadata.version("tacforcing")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return {
        "version": version,
        "model_id": str(core.policy.model_id),
        "mode": str(cfg.mode),
        "device": str(core.policy.device),
    }
