"""An exported ONNX policy (``octarm export RUN --format onnx``) with the baselines' interface.

Needs onnxruntime and numpy only (no torch, no stable-baselines3): what a real-time loop
(the hardware wrapper) loads. The file's metadata says what env it fits; a residual agent's
baseline is built from the env and its action added with
:func:`~octarm_gym.agents.residual.combine_residual`, exactly as in training.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.agents.agent_policy import AgentPolicy
from octarm_gym.agents.interface import check_interface
from octarm_gym.agents.residual import ResidualController, ResidualSpec
from octarm_gym.envs.interfaces import TaskEnv

__all__ = ["OnnxPolicy", "onnx_metadata"]


def onnx_metadata(path: str | Path) -> dict[str, Any]:
    """The ``octarm`` metadata of an exported file (ValueError if it has none)."""
    sess = _session(path)
    return _meta(sess, path)


def _session(path: str | Path, threads: int = 1) -> Any:
    try:
        import onnxruntime as ort
    except ImportError:
        raise ValueError("loading an ONNX policy needs onnxruntime: pip install "
                         "'octarm-gym[onnx]'") from None
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    try:
        return ort.InferenceSession(str(path), sess_options=opts,
                                    providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own types for a bad file
        raise ValueError(f"{path}: not a loadable ONNX model ({exc})") from None


def _meta(sess: Any, path: str | Path) -> dict[str, Any]:
    raw = sess.get_modelmeta().custom_metadata_map.get("octarm")
    if raw is None:
        raise ValueError(f"{path}: no 'octarm' metadata (not exported by octarm export)")
    return json.loads(raw)


class OnnxPolicy(AgentPolicy):
    """``predict(observation, state=None, episode_start=None, deterministic=True)`` and
    ``reset()`` over an exported ONNX file.

    Args:
        path: the ``.onnx`` file.
        env: the env the policy acts in (checked against the file's interface; a residual
            agent builds its baseline from it). None skips the check and is refused for
            residual agents.
        threads: onnxruntime intra-op threads.
    """

    name = "onnx"

    def __init__(self, path: str | Path, env: TaskEnv | None = None, threads: int = 1) -> None:
        self.path = Path(path)
        self.session = _session(self.path, threads)
        self.metadata = _meta(self.session, self.path)
        interface = self.metadata["interface"]
        self.obs_dim = int(interface["obs_dim"])
        self.action_dim = int(interface["action_dim"])
        res = self.metadata.get("residual")
        self.residual: ResidualController | None = None
        if env is not None:
            check_interface(interface, env, f"the policy {self.path}")
        if res is not None:
            if env is None:
                raise ValueError(f"{self.path} is a residual agent (to {res['residual_to']}): "
                                 f"pass the env its baseline is built from")
            self.residual = ResidualController(ResidualSpec(**res), env)
        self._input = self.session.get_inputs()[0].name

    def act(self, batch: np.ndarray, deterministic: bool) -> np.ndarray:
        return self.session.run(None, {self._input: np.ascontiguousarray(batch)})[0]
