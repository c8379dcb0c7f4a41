"""Export the deterministic actor of an SB3 model zip to a plain-array ``.npz`` (extra ``rl``).

``export_npz("agents/models/ppo_2car.zip")`` writes ``agents/models/ppo_2car.npz``, which
``agents.policies.numpy_policy.NumpyActorPolicy`` drives without torch (format in that
module's docstring). The file is byte-for-byte reproducible: the arrays are written in a
fixed order into a zip whose entries carry a fixed timestamp, and the header holds no time.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agents.policies.numpy_policy import NPZ_FORMAT, NPZ_VERSION
from agents.policies.sb3_policy import SB3Policy, model_file
from agents.rl.artifacts import config_path
from dsbp_env._util.atomic_io import atomic_path

_ACTIVATION_NAMES = {"Tanh": "tanh", "ReLU": "relu"}
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def export_npz(model: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Write the actor of the SB3 zip ``model`` to ``out`` (default: ``NAME.npz`` beside it).

    The model's config JSON (``NAME.json``) must record the settings it was trained with
    (``SB3Policy``'s check); they go into the header. Returns the path written (atomically).
    """
    path = model_file(model)
    if not config_path(path).is_file():
        raise ValueError(
            f"{path} has no config JSON ({config_path(path).name}) recording the "
            "env settings it was trained with; the export needs them"
        )
    policy = SB3Policy(path)
    arrays, header = actor_arrays(policy)
    target = Path(out) if out is not None else path.with_suffix(".npz")
    if target.suffix != ".npz":
        raise ValueError(f"the .npz path must end in .npz, got {str(target)!r}")
    header["source"] = {"file": path.name, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    write_npz(target, {"header": np.array(json.dumps(header, sort_keys=True)), **arrays})
    return target


def actor_arrays(policy: SB3Policy) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """(arrays, header) of the deterministic actor of ``policy``'s PPO or SAC model."""
    sb3 = policy.model.policy
    obs_space = policy.model.observation_space
    if type(obs_space).__name__ != "Box" or len(obs_space.shape or ()) != 1:
        raise ValueError(
            f"{policy.path}: only flat Box observations export (SB3 preprocesses "
            f"them by a float cast only), got {obs_space}"
        )
    if policy.algo == "SAC":
        actor = sb3.actor
        if actor.use_sde:
            raise ValueError(f"{policy.path}: SAC with gSDE is not supported by the export")
        layers, out_layer, output = actor.latent_pi, actor.mu, "tanh"
    else:
        if not _flatten_only(sb3):
            raise ValueError(f"{policy.path}: only MLP policies on flat observations export")
        layers, out_layer, output = sb3.mlp_extractor.policy_net, sb3.action_net, "clip"
    linears, activations = _split(policy.path, layers)
    arrays: dict[str, NDArray[Any]] = {}
    for i, lin in enumerate(linears):
        arrays[f"w{i}"], arrays[f"b{i}"] = _numpy(lin.weight), _numpy(lin.bias)
    arrays["w_out"], arrays["b_out"] = _numpy(out_layer.weight), _numpy(out_layer.bias)
    space = policy.model.action_space
    arrays["action_low"] = np.asarray(space.low, dtype=np.float32)
    arrays["action_high"] = np.asarray(space.high, dtype=np.float32)
    header = {
        "format": NPZ_FORMAT,
        "format_version": NPZ_VERSION,
        "sb3_algo": policy.algo,
        "policy_class": type(sb3).__name__,
        "hidden": [int(lin.out_features) for lin in linears],
        "activation": activations,
        "output": output,
        "observation_shape": list(policy.observation_shape),
        "preprocessing": "float32 cast (flat Box observations; normalized by the env itself)",
        "action_shape": list(space.shape),
        "action_type": "normalized",
        "env_config": policy.env_overrides(),  # every observation, action, timing setting
        "trained_on": _trained_on(policy.config),
        "versions": dict(policy.config.get("versions", {})),
    }
    return arrays, header


def _trained_on(config: dict[str, Any]) -> dict[str, Any]:
    """The training scenarios and budget recorded in the model's config JSON (informative)."""
    env = config.get("env_config", {})
    return {
        "scenario": config.get("scenario"),
        "timesteps": config.get("timesteps"),
        **{k: env[k] for k in ("n_vehicles", "n_obstacles", "max_steps") if k in env},
    }


def _flatten_only(sb3: Any) -> bool:
    from stable_baselines3.common.torch_layers import FlattenExtractor

    return isinstance(sb3.pi_features_extractor, FlattenExtractor) and not sb3.use_sde


def _split(path: Path, layers: Any) -> tuple[list[Any], str]:
    """The Linear layers and the one activation name of an SB3 MLP ``Sequential``."""
    import torch

    linears = [m for m in layers if isinstance(m, torch.nn.Linear)]
    names = {
        _ACTIVATION_NAMES.get(type(m).__name__, type(m).__name__)
        for m in layers
        if not isinstance(m, torch.nn.Linear)
    }
    if (
        len(names) != 1
        or not names <= set(_ACTIVATION_NAMES.values())
        or len(layers) != 2 * len(linears)
    ):
        raise ValueError(
            f"{path}: the actor must alternate Linear layers and one activation of "
            f"{sorted(_ACTIVATION_NAMES)}, got {[type(m).__name__ for m in layers]}"
        )
    return linears, names.pop()


def _numpy(tensor: Any) -> NDArray[np.float32]:
    return tensor.detach().cpu().numpy().astype(np.float32)


def write_npz(path: str | os.PathLike[str], arrays: dict[str, NDArray[Any]]) -> Path:
    """``np.savez_compressed`` with a fixed entry order and timestamp (reproducible bytes)."""
    path = Path(path)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buffer.getvalue())
    return path
