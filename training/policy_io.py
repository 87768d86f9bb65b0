"""Policy folders that load without running code, and the converter from SB3's pickle format.

    python -m wheelleg.training.policy_io convert FOLDER --trust-pickle [--remove-pickle]

A policy folder in the safe format holds

* ``policy.pt``: the ``state_dict`` of SB3's ``ActorCriticPolicy`` (``torch.save`` of tensors only,
  read with ``torch.load(weights_only=True)``, which refuses any other object);
* ``normalization.npz``: the ``VecNormalize`` statistics as plain arrays (``obs_mean``, ``obs_var``,
  ``obs_count``, ``ret_mean``, ``ret_var``, ``ret_count``, ``clip_obs``, ``clip_reward``, ``epsilon``,
  ``gamma``, ``norm_obs``, ``norm_reward``; read with ``allow_pickle=False``), absent only for a policy
  trained without normalisation;
* ``config.yml``: the training config with ``policy_architecture`` (see :func:`architecture`), from
  which the policy is rebuilt on the spaces of the environment before the weights are loaded.

SB3's own files (``model.zip``, whose entries are pickles, and ``vecnormalize.pkl``) execute
whatever code they were written to run when read, so they are read only with ``trust_pickle=True``
(``--trust-pickle``): meant for folders one made oneself, or to convert them once.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

WEIGHTS = "policy.pt"
NORMALIZATION = "normalization.npz"
SB3_MODEL = "model.zip"
SB3_NORMALIZATION = "vecnormalize.pkl"
FORMAT = "wheelleg-policy-1"
"""``policy_architecture.format`` of this layout."""
_NORM_FLOATS = ("clip_obs", "clip_reward", "epsilon", "gamma")
_NORM_BOOLS = ("norm_obs", "norm_reward")


class PickleNotTrusted(ValueError):
    """A file would be unpickled (running any code it carries) without ``trust_pickle``."""


class PolicyFormatError(ValueError):
    """A policy folder or checkpoint is incomplete, or a file in it is not what its name says."""


def pickle_refused(path: Path, what: str) -> PickleNotTrusted:
    """The error for reading ``path`` (SB3 pickle format) without trust."""
    remedy = (f"or convert the folder once with `python -m wheelleg.training.policy_io convert {path.parent} "
              f"--trust-pickle`" if path.name == SB3_MODEL else "checkpoints written by this version need no pickle")
    return PickleNotTrusted(f"{path} is {what} in SB3's pickle format: reading it runs any code it was written "
                            f"to run. Pass --trust-pickle (trust_pickle=True) only for files you made yourself; "
                            f"{remedy}")


# ------------------------------------------------------------------------------ atomic files
def fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: Path, data: bytes) -> str:
    """Write ``data`` to a temporary name beside ``path``, fsync, rename over ``path``; its sha256.

    A reader sees the old file or the whole new one, never a part, even after kill -9 or power loss.
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)
    return hashlib.sha256(data).hexdigest()


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ------------------------------------------------------------------------------ tensors and statistics
def tensor_bytes(state: dict) -> bytes:
    import torch

    buf = io.BytesIO()
    torch.save(state, buf)
    return buf.getvalue()


def load_tensors(path: Path) -> dict:
    """A ``torch.save``'d dict of tensors (and plain numbers), refusing any other pickled object."""
    import pickle

    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError) as exc:
        raise PolicyFormatError(f"{path} is not a plain tensor file (refused without running it): {exc}") from None


def normalization_stats(norm) -> dict[str, np.ndarray]:
    """The statistics of a ``VecNormalize`` as plain arrays."""
    stats = {"obs_mean": norm.obs_rms.mean, "obs_var": norm.obs_rms.var, "obs_count": norm.obs_rms.count,
             "ret_mean": norm.ret_rms.mean, "ret_var": norm.ret_rms.var, "ret_count": norm.ret_rms.count}
    stats.update({k: getattr(norm, k) for k in (*_NORM_FLOATS, *_NORM_BOOLS)})
    return {k: np.asarray(v, dtype=bool if k in _NORM_BOOLS else np.float64) for k, v in stats.items()}


def stats_bytes(stats: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **stats)
    return buf.getvalue()


def load_stats(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            stats = {k: data[k] for k in data.files}
    except (ValueError, OSError, EOFError) as exc:
        raise PolicyFormatError(f"{path} is not a normalisation .npz of plain arrays: {exc}") from None
    missing = {"obs_mean", "obs_var", "obs_count", *_NORM_FLOATS, *_NORM_BOOLS} - set(stats)
    if missing:
        raise PolicyFormatError(f"{path} lacks {sorted(missing)}")
    return stats


def normalized(venv, stats: dict[str, np.ndarray], training: bool = False):
    """``venv`` in a ``VecNormalize`` holding ``stats``; for evaluation (``training=False``) frozen
    and with raw rewards, as SB3's ``VecNormalize.load`` + ``training=False, norm_reward=False``."""
    from stable_baselines3.common.vec_env import VecNormalize

    norm = VecNormalize(venv, training=training, norm_obs=bool(stats["norm_obs"]),
                        norm_reward=bool(stats["norm_reward"]) and training,
                        **{k: float(stats[k]) for k in _NORM_FLOATS})
    norm.obs_rms.mean, norm.obs_rms.var = stats["obs_mean"].copy(), stats["obs_var"].copy()
    norm.obs_rms.count = float(stats["obs_count"])
    if "ret_mean" in stats:
        norm.ret_rms.mean, norm.ret_rms.var = stats["ret_mean"].copy(), stats["ret_var"].copy()
        norm.ret_rms.count = float(stats["ret_count"])
    return norm


# ------------------------------------------------------------------------------ architecture
def architecture(policy, normalize: bool) -> dict[str, Any]:
    """What rebuilds ``policy`` (an SB3 ``ActorCriticPolicy``) without pickle: config.yml's
    ``policy_architecture``."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    p = policy._get_constructor_parameters()
    if p["use_sde"] or p["squash_output"] or p["features_extractor_class"] is not FlattenExtractor:
        raise PolicyFormatError("only MlpPolicy without gSDE, squashing or a custom feature extractor is supported")
    arch = p["net_arch"]
    return {"format": FORMAT, "policy_class": "ActorCriticPolicy",
            "net_arch": dict(arch) if isinstance(arch, dict) else list(arch),
            "activation_fn": p["activation_fn"].__name__, "log_std_init": float(p["log_std_init"]),
            "share_features_extractor": bool(policy.share_features_extractor),
            "observation_shape": list(policy.observation_space.shape), "action_shape": list(policy.action_space.shape),
            "normalize": bool(normalize)}


def build_policy(arch: dict[str, Any], observation_space, action_space):
    """An SB3 ``ActorCriticPolicy`` of ``arch`` (:func:`architecture`) on the given spaces, in eval mode."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    if arch.get("format") != FORMAT:
        raise PolicyFormatError(f"policy_architecture.format is {arch.get('format')!r}, expected {FORMAT!r}")
    for key, space in (("observation_shape", observation_space), ("action_shape", action_space)):
        if list(arch[key]) != list(space.shape):
            raise PolicyFormatError(f"the policy has {key} {arch[key]}, the environment {list(space.shape)}")
    activation = getattr(torch.nn, arch["activation_fn"], None)
    if not (isinstance(activation, type) and issubclass(activation, torch.nn.Module)):
        raise PolicyFormatError(f"activation_fn {arch['activation_fn']!r} is not a torch.nn module")
    policy = ActorCriticPolicy(observation_space, action_space, lambda _: 0.0, net_arch=arch["net_arch"],
                               activation_fn=activation, log_std_init=arch["log_std_init"], ortho_init=False,
                               share_features_extractor=arch["share_features_extractor"])
    policy.set_training_mode(False)
    return policy


def load_weights(policy, path: Path) -> None:
    try:
        policy.load_state_dict(load_tensors(path))
    except RuntimeError as exc:  # missing/unexpected keys or other shapes
        raise PolicyFormatError(f"{path} does not fit the architecture in config.yml: {exc}") from None


# ------------------------------------------------------------------------------ policy folders
@dataclass(frozen=True)
class PolicyFiles:
    """The files of one policy: ``weights`` (``policy.pt``, or SB3's ``.zip`` when ``pickle``),
    ``normalization`` (``.npz``, or SB3's ``.pkl``), ``config`` (``config.yml``)."""

    weights: Path
    normalization: Path
    config: Path
    pickle: bool = False


def safe_files(folder: Path, config: Path | None = None) -> PolicyFiles:
    return PolicyFiles(folder / WEIGHTS, folder / NORMALIZATION, config or folder / "config.yml")


def write_policy(folder: Path, policy, stats: dict[str, np.ndarray] | None) -> dict[str, str]:
    """``policy.pt`` and (with ``stats``, see :func:`normalization_stats`) ``normalization.npz`` in
    ``folder``, each atomically; their sha256 by name. The weights go last: a folder with
    ``policy.pt`` is whole."""
    hashes = {}
    if stats is not None:
        hashes[NORMALIZATION] = atomic_write(folder / NORMALIZATION, stats_bytes(stats))
    else:
        (folder / NORMALIZATION).unlink(missing_ok=True)
    hashes[WEIGHTS] = atomic_write(folder / WEIGHTS, tensor_bytes(policy.state_dict()))
    return hashes


def read_policy(files: PolicyFiles, config: dict[str, Any], observation_space, action_space,
                trust_pickle: bool = False):
    """(policy, normalisation statistics or None) of ``files``, checked against the spaces.

    A policy whose config says it was trained with normalisation (``normalize``, default true)
    but whose statistics are missing is refused: on raw observations it would fail silently.
    """
    if files.pickle and not trust_pickle:
        raise pickle_refused(files.weights, "a model")
    normalize = (config.get("policy_architecture") or {}).get("normalize", config.get("normalize", True))
    if not files.normalization.exists() and normalize:
        raise PolicyFormatError(f"{files.normalization} is missing, but {files.config.name} says the policy was "
                                f"trained with observation normalisation (normalize: true); without the "
                                f"statistics it would run on raw observations")
    if not files.pickle:
        policy = build_policy(config.get("policy_architecture") or {}, observation_space, action_space)
        load_weights(policy, files.weights)
        return policy, load_stats(files.normalization) if normalize else None
    policy, stats = _read_sb3(files)
    for name, space, env_space in (("observation", policy.observation_space, observation_space),
                                   ("action", policy.action_space, action_space)):
        if space.shape != env_space.shape:
            raise PolicyFormatError(f"the policy in {files.weights} has {name} shape {space.shape}, "
                                    f"the environment {env_space.shape}")
    return policy, stats


def _read_sb3(files: PolicyFiles):
    """SB3's ``PPO.load`` and ``vecnormalize.pkl``: only behind ``trust_pickle``."""
    import pickle

    from stable_baselines3 import PPO

    policy = PPO.load(files.weights, device="cpu").policy
    policy.set_training_mode(False)
    if not files.normalization.exists():
        return policy, None
    with files.normalization.open("rb") as fh:
        return policy, normalization_stats(pickle.load(fh))


def sb3_files(folder: Path) -> PolicyFiles:
    return PolicyFiles(folder / SB3_MODEL, folder / SB3_NORMALIZATION, folder / "config.yml", pickle=True)


# ------------------------------------------------------------------------------ converter
def convert(folder: str | os.PathLike, trust_pickle: bool = False, remove_pickle: bool = False,
            samples: int = 256) -> dict[str, Any]:
    """Write the safe format beside SB3's ``model.zip``/``vecnormalize.pkl`` in ``folder`` and check
    that both give the same actions on ``samples`` observations; with ``remove_pickle`` delete the
    SB3 files afterwards. Returns what it did."""
    import torch

    folder = Path(folder)
    files = sb3_files(folder)
    for path in (files.weights, files.config):
        if not path.exists():
            raise PolicyFormatError(f"{folder} is not an SB3 policy folder: {path.name} is missing")
    if not trust_pickle:
        raise pickle_refused(files.weights, "a model")
    config = yaml.safe_load(files.config.read_text())
    policy, stats = _read_sb3(files)
    arch = architecture(policy, stats is not None)
    write_policy(folder, policy, stats)
    config["policy_architecture"] = arch
    config["normalize"] = stats is not None
    atomic_write(files.config, yaml.safe_dump(config, sort_keys=False).encode())
    rebuilt, rebuilt_stats = read_policy(safe_files(folder), config, policy.observation_space, policy.action_space)
    obs = np.random.default_rng(0).normal(size=(samples, *policy.observation_space.shape)).astype(np.float32)
    with torch.no_grad():
        same = np.array_equal(policy.predict(obs, deterministic=True)[0], rebuilt.predict(obs, deterministic=True)[0])
    same = same and (stats is None or all(np.array_equal(stats[k], rebuilt_stats[k]) for k in stats))
    if not same:
        raise PolicyFormatError(f"the converted policy in {folder} does not reproduce the SB3 one; SB3 files kept")
    if remove_pickle:
        for path in (files.weights, files.normalization):
            path.unlink(missing_ok=True)
    return {"folder": str(folder), "architecture": arch, "verified_observations": samples,
            "removed_pickle": remove_pickle}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Policy folders: convert SB3's pickle format to the safe one.")
    sub = parser.add_subparsers(dest="command", required=True)
    conv = sub.add_parser("convert", help="write policy.pt + normalization.npz beside model.zip + vecnormalize.pkl")
    conv.add_argument("folder")
    conv.add_argument("--trust-pickle", action="store_true",
                      help="required: reading model.zip/vecnormalize.pkl runs code they carry")
    conv.add_argument("--remove-pickle", action="store_true", help="delete the SB3 files once verified")
    args = parser.parse_args(argv)
    try:
        print(json.dumps(convert(args.folder, args.trust_pickle, args.remove_pickle), indent=2))
    except (PickleNotTrusted, PolicyFormatError) as exc:
        parser.error(str(exc))


if __name__ == "__main__":
    main(sys.argv[1:])
