"""``NumpyActorPolicy``: a shipped SB3 actor exported to plain arrays (``.npz``), no torch.

``dsbp export-npz MODEL.zip`` (``agents.rl.export_npz``) writes ``MODEL.npz`` beside the zip.
The file holds, as plain arrays (``np.load(..., allow_pickle=False)`` reads it):

* ``header``: a 0-d string array, the JSON header (``NPZ_FORMAT``, version, source model and
  its SHA-256, SB3 algorithm, ``hidden`` layer sizes, ``activation`` (``tanh`` or ``relu``),
  ``output`` (``clip``: PPO's Gaussian mean clipped to the action bounds; ``tanh``: SAC's
  squashed mean rescaled to the bounds), observation and action shapes, the ``env_config``
  settings the model was trained with (every observation, action and timing key, checked
  against the env) and ``trained_on`` (its training scenarios and samples, informative);
* ``w0, b0, ..., w{k-1}, b{k-1}``: the hidden layers (``w``: ``(out, in)``, as torch stores
  them), ``w_out, b_out``: the action-mean layer;
* ``action_low, action_high``: the model's action bounds (``[-1, 1]``: normalized actions).

The forward pass is ``SB3's predict(obs, deterministic=True)``: the observation as float32
(SB3's ``preprocess_obs`` of a Box space does nothing else), the MLP in float64, then the
clipping (PPO) or the tanh squash and rescaling (SAC) that SB3 applies.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agents.policies.actions import agent_indices, normalized_to_env
from agents.policies.protocol import Actions, BasePolicy, Observations, live_agents
from agents.policies.sb3_policy import (
    MissingModelError,
    check_model_env,
    recorded_settings,
)
from dsbp_env.envs.parallel import DSBPParallelEnv

NPZ_FORMAT = "dsbp-sb3-actor"
NPZ_VERSION = 1
ACTIVATIONS: dict[str, Callable[[NDArray[np.float64]], NDArray[np.float64]]] = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
}
OUTPUTS: tuple[str, ...] = ("clip", "tanh")


@dataclass(frozen=True)
class NumpyActor:
    """The deterministic actor of an exported model: ``act(obs) -> actions`` in NumPy.

    Attributes:
        header: the JSON header (see the module docstring).
        weights: ``(w, b)`` of every hidden layer then of the action-mean layer, float64.
        action_low, action_high: the action bounds of the model's action space.
    """

    header: dict[str, Any]
    weights: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]
    action_low: NDArray[np.float64]
    action_high: NDArray[np.float64]

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """The observation shape the model expects."""
        return tuple(self.header["observation_shape"])

    @property
    def action_shape(self) -> tuple[int, ...]:
        """The action shape the model outputs."""
        return tuple(self.header["action_shape"])

    def act(self, observations: NDArray[Any]) -> NDArray[np.float32]:
        """``(n, *obs_shape)`` observations -> ``(n, *action_shape)`` float32 actions."""
        x = np.asarray(observations, dtype=np.float32).astype(np.float64)
        if x.shape[1:] != self.observation_shape:
            raise ValueError(
                f"observations must have shape (n, {self.observation_shape}), got {x.shape}"
            )
        activation = ACTIVATIONS[self.header["activation"]]
        for w, b in self.weights[:-1]:
            x = activation(x @ w.T + b)
        w, b = self.weights[-1]
        mean = x @ w.T + b
        if self.header["output"] == "tanh":  # SAC: squashed mean, then scaled to the bounds
            action = self.action_low + 0.5 * (np.tanh(mean) + 1.0) * (
                self.action_high - self.action_low
            )
        else:  # PPO / BC: the Gaussian mean, clipped to the bounds
            action = np.clip(mean, self.action_low, self.action_high)
        return action.astype(np.float32)


def npz_file(path: str | os.PathLike[str]) -> Path:
    """The ``.npz`` of ``path`` (``NAME.zip`` -> ``NAME.npz``); a missing file raises
    ``MissingModelError`` naming it and the command that writes it."""
    file = Path(path)
    if file.suffix != ".npz":
        file = file.with_suffix(".npz")
    if file.exists() and not file.is_file():
        raise ValueError(f"exported model path {file} is not a regular file (a directory?)")
    if not file.is_file():
        raise MissingModelError(
            f"exported model file not found: {file} (write it with `dsbp export-npz "
            f"{file.with_suffix('.zip')}`, which needs the rl extra)"
        )
    return file


def load_actor(path: str | os.PathLike[str]) -> NumpyActor:
    """Read an exported actor; a file that is not one raises a ValueError naming it."""
    file = npz_file(path)
    try:
        with np.load(file, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{file} is not a readable .npz file: {exc}") from None
    header = _header(file, arrays)
    n = len(header["hidden"])
    try:
        layers = [(arrays[f"w{i}"], arrays[f"b{i}"]) for i in range(n)]
        layers.append((arrays["w_out"], arrays["b_out"]))
        low, high = arrays["action_low"], arrays["action_high"]
    except KeyError as exc:
        raise ValueError(f"{file} lacks the array {exc.args[0]!r} of an exported actor") from None
    weights = tuple((w.astype(np.float64), b.astype(np.float64)) for w, b in layers)
    _check_shapes(file, header, weights, low, high)
    return NumpyActor(header, weights, low.astype(np.float64), high.astype(np.float64))


def _header(file: Path, arrays: dict[str, NDArray[Any]]) -> dict[str, Any]:
    if "header" not in arrays:
        raise ValueError(f"{file} has no 'header' array: not an exported dsbp actor")
    try:
        header = json.loads(str(arrays["header"]))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{file}: the header is not valid JSON: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != NPZ_FORMAT:
        raise ValueError(f"{file} is not an exported dsbp actor (format {NPZ_FORMAT!r})")
    if header.get("format_version") != NPZ_VERSION:
        raise ValueError(
            f"{file}: format_version {header.get('format_version')!r} is not "
            f"supported (this version reads {NPZ_VERSION}); re-export the model"
        )
    if header.get("activation") not in ACTIVATIONS or header.get("output") not in OUTPUTS:
        raise ValueError(
            f"{file}: activation {header.get('activation')!r} / output "
            f"{header.get('output')!r} not supported ({sorted(ACTIVATIONS)} / "
            f"{list(OUTPUTS)})"
        )
    return header


def _check_shapes(file: Path, header: dict[str, Any], weights: Any, low: Any, high: Any) -> None:
    width = int(np.prod(header["observation_shape"]))
    for i, (w, b) in enumerate(weights):
        if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
            raise ValueError(
                f"{file}: layer {i} has weights {w.shape} and bias {b.shape}, "
                f"expected ({b.shape[0] if b.ndim else '?'}, {width})"
            )
        width = w.shape[0]
    shape = tuple(header["action_shape"])
    if (width,) != shape or low.shape != shape or high.shape != shape:
        raise ValueError(
            f"{file}: the output layer ({width}) or the action bounds "
            f"({low.shape}, {high.shape}) do not match action_shape {shape}"
        )


class NumpyActorPolicy(BasePolicy):
    """Drive every live car with an exported SB3 actor (``.npz``), without torch.

    The deterministic actions equal ``SB3Policy``'s (the mean action) to 1e-5. The settings
    check is ``SB3Policy``'s: the header's ``env_config`` must record every observation, action
    and timing setting, ``env_overrides()`` returns them and ``reset`` refuses an env with
    other values.

    Args:
        path: the ``.npz`` (``NAME.zip`` is read as ``NAME.npz``).
        algo: ``"PPO"`` or ``"SAC"`` to insist on that algorithm (default: any).
        name: label in tables (default: the file's stem).
    """

    def __init__(
        self, path: str | os.PathLike[str], algo: str | None = None, name: str | None = None
    ) -> None:
        self.path = npz_file(path)
        self.actor = load_actor(self.path)
        self.config = self.actor.header
        self.algo = str(self.config.get("sb3_algo", "")).upper()
        if algo is not None and algo.upper() != self.algo:
            raise ValueError(
                f"{self.path} was exported from an SB3 {self.algo} model, not {algo.upper()}"
            )
        self._trained_env = recorded_settings(self.path, self.config)
        self.name = name or self.path.stem
        self._checked: int | None = None

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """The observation shape the model expects."""
        return self.actor.observation_shape

    def env_overrides(self) -> dict[str, Any]:
        """The observation, action and timing settings (``EnvConfig`` keys) of the training."""
        return dict(self._trained_env)

    def fingerprint(self) -> dict[str, Any]:
        """What decides this policy's actions: the .npz file and the settings."""
        digest = hashlib.sha256(self.path.read_bytes()).hexdigest()
        return {
            "type": "NumpyActorPolicy",
            "algo": self.algo,
            "deterministic": True,
            "model_sha256": digest,
            "env": self.env_overrides(),
        }

    def check_env(self, env: DSBPParallelEnv) -> None:
        """Raise a ValueError if ``env``'s spaces or settings differ from the model's."""
        check_model_env(
            self.path, self.observation_shape, self.actor.action_shape, self.env_overrides(), env
        )

    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Check the env (once per env object); the actions are deterministic."""
        del seed
        if self._checked != id(env):
            self.check_env(env)
            self._checked = id(env)

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """One batched forward pass over the live cars, converted to the env's actions."""
        agents = live_agents(observations, env)
        if not agents:
            return {}
        batch = np.stack([np.asarray(observations[a], dtype=np.float32) for a in agents])
        actions = self.actor.act(batch)
        idx = agent_indices(env, agents)
        return dict(zip(agents, normalized_to_env(env, idx, actions), strict=True))
