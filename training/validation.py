"""Checks of what enters the training commands: CLI flags (argparse types) and training configs.

A bad value is refused where it enters, with a message naming the argument or key, the value and
the allowed range, instead of surfacing later as an ``IndexError`` inside SB3 or an untrained
model. Flags fail through argparse (exit code 2); :func:`validate_config` raises ``ValueError``.
"""

from __future__ import annotations

import argparse
import ast
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable

class ConfigError(ValueError):
    """A config value or flag outside what the trainer accepts."""


SEED_MAX = 2**31 - 1
"""Seeds are offset (evaluation seeds, env ranks) and must stay below numpy's 2**32."""


def _is_int(value) -> bool:
    # bool is an int subclass, but ``n_envs: true`` is a mistake, not 1
    return isinstance(value, int) and not isinstance(value, bool)


def _range_text(lo, hi, lo_open=False, hi_open=False) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi}")
    return " and ".join(parts)


def check_int(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int in [lo, hi]; integral floats (YAML ``2.0e+6``) count as ints."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not _is_int(value) or (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(f"{name} must be an integer {_range_text(lo, hi)}, got {value!r}")
    return value


def check_float(name: str, value, lo: float | None = None, hi: float | None = None,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """``value`` as a finite float in the range (open or closed at each end)."""
    ok = (_is_int(value) or isinstance(value, float)) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        raise ConfigError(f"{name} must be a number {_range_text(lo, hi, lo_open, hi_open)}, got {value!r}")
    return float(value)


# ------------------------------------------------------------------------------ argparse types
def _flag_type(check: Callable[[str, Any], Any], parse: Callable[[str], Any]):
    def convert(text: str):
        try:
            value = parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        try:
            return check("value", value)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


def int_flag(lo: int | None = None, hi: int | None = None):
    """argparse ``type=`` of an integer flag in [lo, hi]."""
    return _flag_type(lambda n, v: check_int(n, v, lo, hi), int)


def float_flag(lo=None, hi=None, lo_open=False, hi_open=False):
    """argparse ``type=`` of a float flag in a range."""
    return _flag_type(lambda n, v: check_float(n, v, lo, hi, lo_open, hi_open), float)


seed_flag = int_flag(0, SEED_MAX)


def output_file(text: str) -> str:
    """argparse ``type=`` of a file written at the end: its folder must exist now, not after an
    hour of evaluation."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, expected a file path")
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"folder {path.parent} does not exist")
    return text


def json_object_flag(text: str) -> dict:
    """argparse ``type=`` of a JSON object (``--env-kwargs``)."""
    import json

    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {type(value).__name__} {text!r}")
    return value


# ------------------------------------------------------------------------------ training config
POLICY_KWARGS = ("net_arch", "log_std_init", "ortho_init", "share_features_extractor")
"""The ``policy_kwargs`` a run may set: those a safe policy folder records (see policy_io)."""


def _check_bool(name, value):
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value


def policy_kwargs(value) -> dict:
    """``policy_kwargs`` as a dict: a mapping, or RL Zoo's ``"dict(net_arch=...)"`` string."""
    if value in (None, "", {}):
        return {}
    if isinstance(value, str):
        try:
            # evaluated with nothing but dict in scope: literals and dict(...) calls only
            value = eval(compile(ast.parse(value, mode="eval"), "<policy_kwargs>", "eval"),
                         {"__builtins__": {}}, {"dict": dict})
        except Exception as exc:  # noqa: BLE001 - any failure of the expression is a bad value
            raise ConfigError(f"policy_kwargs {value!r} is not a dict(...) expression: {exc}") from None
    if not isinstance(value, Mapping):
        raise ConfigError(f"policy_kwargs must be a mapping, got {value!r}")
    unknown = set(value) - set(POLICY_KWARGS)
    if unknown:
        raise ConfigError(f"policy_kwargs: unknown keys {sorted(unknown)}; allowed: {list(POLICY_KWARGS)}")
    arch = value.get("net_arch")
    layers = [arch] if not isinstance(arch, Mapping) else [arch.get("pi"), arch.get("vf")]
    if arch is not None and (isinstance(arch, Mapping) and set(arch) != {"pi", "vf"} or not all(
            isinstance(x, list) and all(_is_int(n) and n >= 1 for n in x) for x in layers)):
        raise ConfigError(f"policy_kwargs.net_arch must be a list of layer sizes >= 1 or "
                         f"dict(pi=[...], vf=[...]), got {arch!r}")
    if "log_std_init" in value:
        check_float("policy_kwargs.log_std_init", value["log_std_init"], -20, 5)
    for key in ("ortho_init", "share_features_extractor"):
        if key in value:
            _check_bool(f"policy_kwargs.{key}", value[key])
    return dict(value)


def _env_id(name, value):
    from wheelleg.envs.tasks.registry import by_env_id

    if not isinstance(value, str):
        raise ConfigError(f"{name} must be a string, got {value!r}")
    try:
        by_env_id(value)
    except ValueError as exc:
        raise ConfigError(f"{name}: {exc}") from None
    return value


def _choice(*allowed):
    def check(name, value):
        if value not in allowed:
            raise ConfigError(f"{name} must be one of {list(allowed)}, got {value!r}")
        return value

    return check


def _mapping_or_none(name, value):
    if value is not None and not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping or null, got {value!r}")
    return value


def _curriculum(name, value):
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping or null, got {value!r}")
    keys = {"success_threshold": lambda n, v: check_float(n, v, 0, 1, lo_open=True),
            "window": lambda n, v: check_int(n, v, 1, 100_000),
            "increment": lambda n, v: check_float(n, v, 0, lo_open=True),
            "max_height": lambda n, v: check_float(n, v, 0, 1, lo_open=True)}
    return {**value, **_checked(value, keys, set(keys), name + ".")}


def _caps(name, value):
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping (temporal, spatial, sigma, after, bound, bound_at, bound_after, "
                          f"symmetry, symmetry_after, mirror_rollouts) or null, got {value!r}")
    keys = {"temporal": lambda n, v: check_float(n, v, 0), "spatial": lambda n, v: check_float(n, v, 0),
            "sigma": lambda n, v: check_float(n, v, 0, lo_open=True), "after": lambda n, v: check_int(n, v, 0),
            "bound": lambda n, v: check_float(n, v, 0), "bound_at": lambda n, v: check_float(n, v, 0, 1, lo_open=True),
            "bound_after": lambda n, v: check_int(n, v, 0), "symmetry": lambda n, v: check_float(n, v, 0),
            "symmetry_after": lambda n, v: check_int(n, v, 0), "mirror_rollouts": _check_bool}
    return _checked(value, keys, set(), name + ".")


def _ramp(name, value):
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping (start, steps, after) or null, got {value!r}")
    keys = {"start": lambda n, v: check_float(n, v, 0, 1), "steps": lambda n, v: check_int(n, v, 1),
            "after": _held_terms}
    return _checked(value, keys, {"start", "steps"}, name + ".")


def _held_terms(name, value):
    """``{term: environment steps}``: regularisation terms held at 0 until then."""
    from wheelleg.envs.tasks.base import WheelLegEnv

    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping of regularisation term -> environment steps, got {value!r}")
    unknown = sorted(set(value) - WheelLegEnv.regularisation_terms, key=str)
    if unknown:
        raise ConfigError(f"{name}: {unknown} are not regularisation terms; known: "
                          f"{sorted(WheelLegEnv.regularisation_terms)}")
    return {term: check_int(f"{name}.{term}", steps, 0) for term, steps in value.items()}


def _checked(config: Mapping, checks: dict, required: set, prefix: str = "") -> dict:
    missing = sorted(required - set(config))
    if missing:
        raise ConfigError(f"config: missing required keys {[prefix + k for k in missing]}")
    unknown = sorted(set(config) - set(checks))
    if unknown:
        raise ConfigError(f"config: unknown keys {[prefix + k for k in unknown]}; known: {sorted(checks)}")
    return {k: checks[k](prefix + k, v) for k, v in config.items()}


def _warm_start(name, value):
    from wheelleg.training.warm_start import check_section

    return check_section(name, value)


def _env_schedule(name, value):
    """``{environment steps: {env kwarg: value}}``; which kwargs can change is checked against the
    task's setters in :func:`validate_config`."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping of environment steps to env kwargs, or null, got {value!r}")
    out = {}
    for steps, settings in value.items():
        # a JSON round trip (the checkpoints' config) writes the keys as strings
        at = check_int(f"{name} key {steps!r}", int(steps) if isinstance(steps, str) and steps.isdigit() else steps, 0)
        if not isinstance(settings, Mapping) or not settings:
            raise ConfigError(f"{name}.{steps} must be a mapping of env kwargs to values, got {settings!r}")
        out[at] = dict(settings)
    return dict(sorted(out.items()))


def _check_schedule_names(env_id: str, schedule: dict[int, dict]) -> None:
    from importlib import import_module

    from wheelleg.envs.tasks.registry import by_env_id

    module, cls = by_env_id(env_id).entry_point.split(":")
    env_class = getattr(import_module(module), cls)
    # Gymnasium's wrapper plumbing, and the cost ramp's own setter (it sets the scale every rollout)
    not_scheduled = {"wrapper_attr", "regularisation_scale"}
    known = sorted(n[4:] for n in dir(env_class) if n.startswith("set_") and n[4:] not in not_scheduled)
    for steps, settings in schedule.items():
        for key in settings:
            if key not in known:
                raise ConfigError(f"env_schedule.{steps}.{key}: {env_id} cannot change {key!r} during a training "
                                  f"(no set_{key}, or another part of the config sets it); it can change: {known}")


def _recorded(name, value):
    return value  # written by train itself (spaces, version, training summary): not an input


_CHECKS: dict[str, Callable[[str, Any], Any]] = {
    "env_id": _env_id,
    "n_envs": lambda n, v: check_int(n, v, 1, 256),
    "n_timesteps": lambda n, v: check_int(n, v, 1, 10**11),
    "policy": _choice("MlpPolicy"),
    "n_steps": lambda n, v: check_int(n, v, 2, 1_000_000),
    "batch_size": lambda n, v: check_int(n, v, 2),
    "n_epochs": lambda n, v: check_int(n, v, 1, 1000),
    "gamma": lambda n, v: check_float(n, v, 0, 1),
    "gae_lambda": lambda n, v: check_float(n, v, 0, 1),
    "learning_rate": lambda n, v: check_float(n, v, 0, 1, lo_open=True),
    "clip_range": lambda n, v: check_float(n, v, 0, lo_open=True),
    "ent_coef": lambda n, v: check_float(n, v, 0),
    "vf_coef": lambda n, v: check_float(n, v, 0),
    "max_grad_norm": lambda n, v: check_float(n, v, 0, lo_open=True),
    # SB3's early stop of an update's epochs once the approximate KL passes 1.5 times it (None: off)
    "target_kl": lambda n, v: None if v is None else check_float(n, v, 0, lo_open=True),
    "policy_kwargs": lambda n, v: policy_kwargs(v) and v,
    "normalize": _choice(True, False),
    "env_kwargs": _mapping_or_none,
    "curriculum": _curriculum,
    "caps": _caps,
    "regularisation_ramp": _ramp,
    "warm_start": _warm_start,
    "env_schedule": _env_schedule,
    "eval_freq": lambda n, v: check_int(n, v, 0),
    "eval_episodes": lambda n, v: check_int(n, v, 1, 100_000),
    "checkpoint_freq": lambda n, v: check_int(n, v, 1),
    "seed": lambda n, v: check_int(n, v, 0, SEED_MAX),
    **{k: _recorded for k in ("wheelleg_version", "observation_shape", "action_shape", "training",
                              "policy_architecture")},
}
REQUIRED = {"env_id", "n_envs", "n_timesteps", "policy", "n_steps", "batch_size", "gamma", "eval_freq",
            "eval_episodes", "checkpoint_freq"}
"""The keys of a training config without a default (the others default as in SB3 / wheelleg)."""


def validate_config(config) -> dict[str, Any]:
    """The checked training config (ints normalised); ``ValueError`` naming the first bad key."""
    if not isinstance(config, Mapping):
        raise ConfigError(f"config must be a mapping of keys to values, got {type(config).__name__}")
    out = _checked(config, _CHECKS, REQUIRED)
    rollout = out["n_steps"] * out["n_envs"]
    if out["batch_size"] > rollout:
        raise ConfigError(f"batch_size must be <= n_steps * n_envs = {rollout}, got {out['batch_size']}")
    if out["checkpoint_freq"] < rollout:
        raise ConfigError(f"checkpoint_freq must be an integer >= n_steps * n_envs = {rollout} (at most one "
                         f"checkpoint per rollout), got {out['checkpoint_freq']}")
    if 0 < out["eval_freq"] < out["n_envs"]:
        raise ConfigError(f"eval_freq must be 0 (no evaluation) or >= n_envs = {out['n_envs']}, got {out['eval_freq']}")
    if out.get("env_schedule"):
        _check_schedule_names(out["env_id"], out["env_schedule"])
    if out.get("curriculum") and "step_height_range" not in (out.get("env_kwargs") or {}):
        raise ConfigError("curriculum needs env_kwargs.step_height_range (the range it raises); "
                         "set curriculum=null for this task")
    return out
