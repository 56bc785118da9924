"""``serve --random-init`` builds a model that fits our own simulated robot: ``run`` drives it."""

from __future__ import annotations

import json

from tacforcing.client.cli import main
from tacforcing.server.serving.app import ServingApp
from tacforcing.server.serving.options import ModelSource, ServeOptions
from tacforcing.server.serving.serve_main import load_policy
from tacforcing.sim.registry import task_classes
from tests.client.conftest import app_options


def test_random_init_serves_a_model_our_robot_runs(tmp_path, capsys, caplog):
    policy = load_policy(ModelSource(random_init=True), ServeOptions(size="tiny"))
    longest = max(len(c.instruction.encode()) for c in task_classes().values())
    assert policy.config.max_instruction_bytes >= longest  # our own instructions fit whole

    app = ServingApp(policy, app_options())
    try:
        out = tmp_path / "summary.json"
        rc = main(
            ["run", "--task", "lift_can", "--server", app.address("zmq"), "--transport", "zmq"]
            + ["--max-steps", "12", "--json", str(out)]
        )
    finally:
        app.drain()
    printed = capsys.readouterr()
    assert rc == 0, printed.err
    assert "INCOMPATIBLE" not in printed.err
    assert not [r for r in caplog.records if "truncated" in r.getMessage()]
    summary = json.loads(out.read_text())
    assert summary["aborted"] == 0 and not summary["rejected"] and summary["hold_ticks"] == 0
