"""The session store's memory budget: a new session is refused (RESOURCE_EXHAUSTED) when one more of
the largest retained size would not fit; the budget defaults to a share of the device's free memory."""

from __future__ import annotations

import pytest
import torch

from tacforcing.client.protocol.errors import Code, PolicyError
from tacforcing.server.serving import memory
from tacforcing.server.serving.sessions import SessionStore


def test_budget_refuses_the_session_that_would_not_fit():
    store = SessionStore(max_sessions=10, max_bytes=2500, session_bytes=1000)
    (first, _), _ = store.open(), store.open()  # open() also says whether the session is new
    with pytest.raises(PolicyError) as err:
        store.open()
    assert err.value.code == Code.RESOURCE_EXHAUSTED and "2,500" in err.value.message
    store.end(first.id)
    store.open()  # the ended session's share is free again
    assert len(store) == 2


def test_budget_learns_the_largest_session_seen():
    store = SessionStore(max_sessions=10, max_bytes=2500, session_bytes=1)
    big, _ = store.open()
    big.nbytes = lambda: 2000  # type: ignore[method-assign] - a session holding a large VLM prefix
    with pytest.raises(PolicyError):
        store.open()
    store.end(big.id)
    store.open()
    with pytest.raises(PolicyError):  # still known to be 2000 bytes a session after it ended
        store.open()


def test_no_budget_keeps_the_count_cap_only():
    store = SessionStore(max_sessions=3, session_bytes=1 << 40)
    for _ in range(3):
        store.open()
    with pytest.raises(PolicyError):
        store.open()


def test_memory_budget_from_the_device(monkeypatch):
    meminfo = "MemTotal:       24000000 kB\nMemAvailable:   10000000 kB\n"
    assert memory.available_bytes_from_meminfo(meminfo) == 10_000_000 * 1024
    assert memory.session_budget(3.0, "cpu") == 3 << 20
    assert 0 < memory.session_budget(0.0, "cpu") < memory.free_bytes("cpu")
    monkeypatch.setattr(torch.cuda, "mem_get_info", lambda device: (8 << 30, 80 << 30))
    assert memory.free_bytes("cuda:0") == 8 << 30  # the GPU's memory, not the host's
    assert memory.session_budget(0.0, "cuda") == int((8 << 30) * memory.AUTO_FRACTION)
