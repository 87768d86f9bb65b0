"""Policy folders load without running code: the safe format, SB3's pickle format only when trusted,
the converter between them (same evaluation to the last digit), and refusals that say why."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from wheelleg.training import evaluate, export, policy_io, train

TINY = {"n_timesteps": 128, "n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "eval_freq": 0,
        "eval_episodes": 1, "checkpoint_freq": 128, "warm_start": None}


class Payload:
    """Unpickling this creates ``path``: the stand-in for any code a pickle can run."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return open, (self.path, "w")


@pytest.fixture(scope="module")
def safe_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("safe") / "run"
    train.train({**train.load_config("turn"), **TINY}, run, seed=1, progress_bar=False)
    return run


@pytest.fixture(scope="module")
def sb3_folder(tmp_path_factory) -> Path:
    """A policy folder as wheelleg wrote it before the safe format: SB3's model.zip + vecnormalize.pkl."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    folder = tmp_path_factory.mktemp("sb3") / "policy"
    folder.mkdir()
    config = {**train.load_config("turn"), **TINY, "seed": 1, **train.env_signature("WheelLeg/Turn-v0", {})}
    venv = VecNormalize(train.make_vec_env(config["env_id"], {}, 1, seed=1))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=1, device="cpu",
                policy_kwargs=train._policy_kwargs(config["policy_kwargs"]))
    model.learn(128)
    model.save(folder / "model.zip")
    venv.save(str(folder / "vecnormalize.pkl"))
    venv.close()
    (folder / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    return folder


def _evil_pickles(folder: Path, marker_dir: Path) -> tuple[Path, Path]:
    """A ``vecnormalize.pkl`` and a ``model.zip`` (its ``data`` entry serialised as SB3 does) whose
    unpickling creates a file; the two files they would create."""
    pkl_marker, zip_marker = marker_dir / "pkl_ran", marker_dir / "zip_ran"
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(Payload(pkl_marker)))
    data = {"policy_class": {":type:": "<class 'type'>",
                             ":serialized:": base64.b64encode(pickle.dumps(Payload(zip_marker))).decode()}}
    with zipfile.ZipFile(folder / "model.zip", "w") as zf:
        zf.writestr("data", json.dumps(data))
    return pkl_marker, zip_marker


def test_a_pickle_folder_is_refused_and_its_code_never_runs(safe_run, tmp_path, capsys):
    evil = tmp_path / "evil"
    evil.mkdir()
    shutil.copy(safe_run / "config.yml", evil)
    markers = _evil_pickles(evil, tmp_path)
    (evil / "checkpoints").mkdir()  # and as the checkpoint --resume would read (SB3's names)
    shutil.copy(evil / "model.zip", evil / "checkpoints" / "rl_model_64_steps.zip")
    shutil.copy(evil / "vecnormalize.pkl", evil / "checkpoints" / "rl_model_vecnormalize_64_steps.pkl")
    with pytest.raises(SystemExit) as exit_:
        evaluate.main([str(evil), "--episodes", "1"])
    assert exit_.value.code == 2 and "--trust-pickle" in capsys.readouterr().err
    for call in (lambda: export.export_policy(evil, tmp_path / "p.pt2"),
                 lambda: policy_io.convert(evil),
                 lambda: evaluate.evaluate_dir(evil / "checkpoints" / "rl_model_64_steps.zip", episodes=1),
                 lambda: train.train({**train.load_config("turn"), **TINY}, evil, seed=1, resume=True)):
        with pytest.raises(policy_io.PickleNotTrusted, match="--trust-pickle"):
            call()
    assert not any(m.exists() for m in markers)
    # the payloads are live: reading them the SB3 way does run them (this is what --trust-pickle allows)
    from stable_baselines3.common.save_util import load_from_zip_file

    load_from_zip_file(evil / "model.zip")
    pickle.loads((evil / "vecnormalize.pkl").read_bytes())
    assert all(m.exists() for m in markers)


def test_the_safe_format_ignores_pickles_beside_it(safe_run, tmp_path):
    folder = tmp_path / "mixed"
    shutil.copytree(safe_run, folder)
    markers = _evil_pickles(folder, tmp_path)
    summary = evaluate.evaluate_dir(folder, episodes=1, seed=3)
    assert summary["episodes"] == 1 and not any(m.exists() for m in markers)


def test_a_tensor_or_npz_file_carrying_code_is_refused(safe_run, tmp_path):
    for name, write in (("policy.pt", lambda p, m: torch.save({"w": Payload(m)}, p)),
                        ("normalization.npz", lambda p, m: np.savez(p, obs_mean=np.array([Payload(m)], dtype=object)))):
        folder = tmp_path / name
        shutil.copytree(safe_run, folder)
        marker = tmp_path / f"{name}_ran"
        write(folder / name, marker)
        with pytest.raises(policy_io.PolicyFormatError, match=name.replace(".", r"\.")):
            evaluate.evaluate_dir(folder, episodes=1, seed=3)
        assert not marker.exists()


def test_a_folder_without_its_normalisation_is_refused(safe_run, tmp_path):
    folder = tmp_path / "no_stats"
    shutil.copytree(safe_run, folder)
    (folder / "normalization.npz").unlink()
    for call in (lambda: evaluate.evaluate_dir(folder, episodes=1, seed=3),
                 lambda: export.export_policy(folder, tmp_path / "p.pt2")):
        with pytest.raises(policy_io.PolicyFormatError, match="normalisation"):
            call()
    # unless its config says the policy was trained on raw observations
    config = yaml.safe_load((folder / "config.yml").read_text())
    config["normalize"] = config["policy_architecture"]["normalize"] = False
    (folder / "config.yml").write_text(yaml.safe_dump(config))
    assert evaluate.evaluate_dir(folder, episodes=1, seed=3)["episodes"] == 1


def test_converted_sb3_folder_evaluates_identically(sb3_folder, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        evaluate.main([str(sb3_folder), "--episodes", "1"])
    assert exit_.value.code == 2 and "--trust-pickle" in capsys.readouterr().err
    reference = evaluate.evaluate_dir(sb3_folder, episodes=3, seed=21, trust_pickle=True)
    converted = tmp_path / "converted"
    shutil.copytree(sb3_folder, converted)
    with pytest.raises(SystemExit) as exit_:
        policy_io.main(["convert", str(converted)])
    assert exit_.value.code == 2 and "--trust-pickle" in capsys.readouterr().err
    policy_io.main(["convert", str(converted), "--trust-pickle", "--remove-pickle"])
    assert not (converted / "model.zip").exists() and not (converted / "vecnormalize.pkl").exists()
    arch = yaml.safe_load((converted / "config.yml").read_text())["policy_architecture"]
    assert arch["net_arch"] == {"pi": [128, 128], "vf": [128, 128]} and arch["normalize"] is True
    summary = evaluate.evaluate_dir(converted, episodes=3, seed=21)
    reference.pop("policy_dir"), summary.pop("policy_dir")
    assert summary == reference  # every number, per episode too
