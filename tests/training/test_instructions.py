"""The model takes the data's instructions whole: the limit is sized from them when a run starts."""

from __future__ import annotations

import json

from tacforcing.server.model import load_checkpoint
from tacforcing.server.training.random_demos import write_random_demos
from tacforcing.server.training.trainer import Trainer, TrainOptions

# 79 UTF-8 bytes, more than the default 64 (an instruction of the earlier lift_can task)
LIFT_CAN = "pick up the can with the right hand and lift it without dropping or crushing it"


def _opts(tmp_path, data, **kw) -> TrainOptions:
    base = dict(data=data, out=str(tmp_path / "run"), steps=2, batch_size=2, warmup=1, val_every=2)
    return TrainOptions(**{**base, **kw})


def test_a_fresh_run_sizes_the_limit_from_the_data(tmp_path, capsys):
    data = write_random_demos(tmp_path / "demos", episodes=2, length=12, instruction=LIFT_CAN)
    Trainer(_opts(tmp_path, data)).run()
    model, _, _ = load_checkpoint(tmp_path / "run" / "checkpoint")
    assert model.config.max_instruction_bytes == len(LIFT_CAN.encode()) == 79
    assert "truncated" not in capsys.readouterr().out


def test_short_instructions_keep_the_default_limit(tmp_path):
    data = write_random_demos(tmp_path / "demos", episodes=2, length=12)
    trainer = Trainer(_opts(tmp_path, data))
    assert trainer.config.max_instruction_bytes == 64  # today's model, bit for bit


def test_a_run_started_with_64_bytes_keeps_them_and_says_so(tmp_path, capsys):
    data = write_random_demos(tmp_path / "demos", episodes=2, length=12, instruction=LIFT_CAN)
    started = _opts(tmp_path, data)
    Trainer(started).run()
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    config["max_instruction_bytes"] = 64  # as a run started before the limit followed the data
    (tmp_path / "run" / "config.json").write_text(json.dumps(config))
    (tmp_path / "run" / "train_state.pt").unlink()
    capsys.readouterr()
    resumed = Trainer(started)
    assert resumed.config.max_instruction_bytes == 64
    assert "truncated" in capsys.readouterr().out
