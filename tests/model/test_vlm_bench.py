"""`tacforcing bench model --vlm PATH`: scratch and VLM figures side by side, from one run."""

from __future__ import annotations

import pytest

from tacforcing.server.benchmarks.model_bench import print_report, run_model_bench
from tacforcing.server.model import tiny_config

pytest.importorskip("transformers")


def test_vlm_bench_model_reports_both_encoders(tiny_vlm, capsys):
    result = run_model_bench(tiny_config(), repeats=3, vlm=str(tiny_vlm))
    for key in (
        "chunk_start_ms",
        "streaming_ms_per_block",
        "vlm_chunk_start_ms",
        "vlm_streaming_ms_per_block",
    ):
        assert result[key] > 0
    assert result["vlm_prefix_tokens"] > result["config"]["max_instruction_bytes"]
    # the prefix K/V a session keeps: one key and one value per expert layer and prefix token (float32)
    cfg = tiny_config()
    expert_prefix = 2 * cfg.expert_layers * result["vlm_prefix_tokens"] * cfg.d_model * 4
    assert result["vlm_state_bytes_per_session"] - result["state_bytes_per_session"] == expert_prefix - (
        2 * cfg.expert_layers * (len(cfg.cameras) * cfg.image_grid**2 + 2) * cfg.d_model * 4
    )
    assert result["vlm_backbone_kv_bytes"] > 0 and result["vlm_backbone_params"] > 0
    print_report(result)
    out = capsys.readouterr().out
    assert "context encoders side by side" in out and "vlm" in out
