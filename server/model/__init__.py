"""The TacForcing model (torch). Import from here; nothing here imports serving or training."""

from tacforcing.server.model.checkpoint import load_checkpoint, model_id, save_checkpoint
from tacforcing.server.model.config import MODES, ModelConfig, tiny_config
from tacforcing.server.model.normalization import NormStats
from tacforcing.server.model.policy import TacForcingPolicy, fake_observation, random_policy
from tacforcing.server.model.state import StreamState
from tacforcing.server.model.tacforcing import ContextInputs, TacForcingModel

__all__ = [
    "MODES", "ContextInputs", "ModelConfig", "NormStats", "StreamState", "TacForcingModel",
    "TacForcingPolicy", "fake_observation", "load_checkpoint", "model_id", "random_policy",
    "save_checkpoint", "tiny_config",
]
