import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def tiny_vlm(tmp_path_factory):
    """A tiny random SmolVLM/Idefics3 saved like real weights (model + processor + tokenizer)."""
    from tests.vlm import write_tiny_vlm

    return write_tiny_vlm(tmp_path_factory.mktemp("vlm") / "tiny-idefics3")
