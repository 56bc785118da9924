import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")
