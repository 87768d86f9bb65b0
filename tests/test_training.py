"""Training and evaluation commands: a short run writes a complete run folder that evaluate loads;
kill -9 and Ctrl-C lose nothing."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from wheelleg.envs.tasks.registry import TASKS
from wheelleg.training import evaluate, run_folder, train
from wheelleg.training.policy_io import PolicyFormatError, load_tensors

RL_CONFIG = Path(train.__file__).parent / "configs" / "step_climb_rl.yml"
"""StepClimb from a random policy (the shipped config holds a clone of a scripted climb instead):
the trainer's height curriculum, cost ramp and CAPS all at work."""
SHORT = ["n_timesteps=2048", "n_envs=2", "n_steps=512", "batch_size=256", "eval_freq=1024", "eval_episodes=1",
         "checkpoint_freq=1024"]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("runs") / "step_climb_short"
    train.main(["--task", "step_climb", "--config", str(RL_CONFIG), "--seed", "3", "--run-dir", str(run),
                "--no-progress-bar", "--set", *SHORT,
                "env_kwargs.step_height_range=[0.05, 0.06]"])
    return run


def test_short_run_writes_a_complete_folder(short_run):
    for name in ("policy.pt", "normalization.npz", "config.yml", "progress.csv", "learning_curve.png", "eval.json"):
        assert (short_run / name).is_file(), name
    assert not list(short_run.rglob("*.zip")) and not list(short_run.rglob("*.pkl"))  # nothing needs pickle
    checkpoints = run_folder.checkpoints_newest_first(short_run / "checkpoints")
    assert [c.name for c in checkpoints] == ["rl_model_2048_steps", "rl_model_1024_steps"]  # every 1024 of 2048
    for c in checkpoints:  # each with the normalisation and the curriculum state that --resume reads
        steps = int(c.name.split("_")[-2])
        assert run_folder.incomplete_reason(c) is None
        assert {"policy.pt", "optimizer.pt", "normalization.npz", "state.json"} <= set(
            json.loads((c / "complete.json").read_text())["files"])
        state = json.loads((c / "state.json").read_text())
        assert state["num_timesteps"] == steps and state["curriculum"]["step_height_range"][0] == 0.05
    assert train.newest_checkpoint(short_run / "checkpoints").name == "rl_model_2048_steps"
    config = yaml.safe_load((short_run / "config.yml").read_text())
    assert config["env_id"] == "WheelLeg/StepClimb-v0" and config["seed"] == 3
    assert config["n_timesteps"] == 2048 and config["env_kwargs"]["step_height_range"] == [0.05, 0.06]
    assert config["training"]["env_steps"] >= 2048
    assert config["policy_architecture"]["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}
    assert config["policy_architecture"]["normalize"] is True
    summary = json.loads((short_run / "eval.json").read_text())
    assert summary["episodes"] == config["eval_episodes"] and 0.0 <= summary["success_rate"] <= 1.0


def test_the_cost_curriculum_and_caps_are_logged_per_rollout(short_run):
    import csv

    config = yaml.safe_load((short_run / "config.yml").read_text())
    ramp = config["regularisation_ramp"]
    assert config["caps"] and ramp["start"] < 1.0  # RL_CONFIG trains with both
    rows = [r for r in csv.DictReader((short_run / "progress.csv").open()) if r.get("train/regularisation_scale")]
    rollout = 2 * 512  # n_envs × n_steps of SHORT
    assert len(rows) >= 2
    for row in rows:
        started_at = int(row["time/total_timesteps"]) - rollout  # the scale is set as the rollout starts
        expected = ramp["start"] + (1 - ramp["start"]) * min(started_at / ramp["steps"], 1.0)
        assert float(row["train/regularisation_scale"]) == pytest.approx(expected, rel=1e-6)
    trained = [r for r in rows if r.get("train/caps_temporal")]  # the first row precedes the first update
    assert trained and all(float(r["train/caps_temporal"]) > 0.0 < float(r["train/caps_spatial"]) for r in trained)


def test_evaluate_loads_the_run_and_writes_json(short_run, tmp_path):
    out = tmp_path / "eval.json"
    evaluate.main([str(short_run), "--episodes", "2", "--seed", "5", "--json", str(out),
                   "--env-kwargs", '{"step_height_range": [0.08, 0.08]}'])
    summary = json.loads(out.read_text())
    for key in ("success_rate", "episodes", "mean_return", "step_height_m", "step_height_wheel_radii"):
        assert key in summary
    assert summary["episodes"] == 2
    assert summary["step_height_m"] == pytest.approx(0.08)
    assert summary["step_height_wheel_radii"] == pytest.approx(0.8)
    # the same seed gives the same evaluation
    again = evaluate.evaluate_dir(short_run, episodes=2, seed=5, env_kwargs={"step_height_range": [0.08, 0.08]})
    assert again["mean_return"] == pytest.approx(summary["mean_return"], rel=0, abs=0)


def test_a_foreign_checkpoint_is_refused(short_run, tmp_path, capsys):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(short_run, run)
    config = yaml.safe_load((run / "config.yml").read_text())
    config["seed"] = 4  # as if a seed-4 run had been written into the folder of the seed-3 one
    (run / "config.yml").write_text(yaml.safe_dump(config))
    with pytest.raises(SystemExit) as exit_:
        train.main(["--resume", str(run), "--no-progress-bar"])
    assert exit_.value.code == 2 and "seed = 3" in capsys.readouterr().err
    config["seed"] = 3
    (run / "config.yml").write_text(yaml.safe_dump(config))
    marker = run / "checkpoints" / "rl_model_2048_steps" / "complete.json"
    marker.write_text(marker.read_text().replace("StepClimb", "Turn"))
    with pytest.raises(SystemExit) as exit_:
        train.main(["--resume", str(run), "--no-progress-bar"])
    assert exit_.value.code == 2 and "env_id = 'WheelLeg/Turn-v0'" in capsys.readouterr().err


def test_resume_continues_from_the_checkpoint(short_run, capsys):
    # a curriculum state the run never reached (it starts at 0.06 m): the resumed run must start from it
    state_json = train.newest_checkpoint(short_run / "checkpoints") / "state.json"
    state = json.loads(state_json.read_text())
    state["curriculum"]["step_height_range"] = [0.05, 0.07]
    state_json.write_text(json.dumps(state))
    # an edited file no longer matches its hash: refresh the marker as a complete checkpoint would have it
    marker = json.loads((state_json.parent / "complete.json").read_text())
    marker["files"]["state.json"] = __import__("hashlib").sha256(state_json.read_bytes()).hexdigest()
    (state_json.parent / "complete.json").write_text(json.dumps(marker))
    rows_before = (short_run / "progress.csv").read_text().splitlines()
    train.main(["--resume", str(short_run), "--no-progress-bar", "--set", "n_timesteps=3072"])
    assert "resuming from" in capsys.readouterr().out
    rows_after = (short_run / "progress.csv").read_text().splitlines()
    # the log goes on: the first session's rows are kept, the new ones follow
    assert rows_after[1:len(rows_before)] == rows_before[1:] and len(rows_after) > len(rows_before)
    config = yaml.safe_load((short_run / "config.yml").read_text())
    assert config["training"]["env_steps"] >= 3072
    assert config["training"]["final_step_height_range"][1] >= 0.07
    # the curriculum's window is SB3's success buffer, and the loaded model keeps its length
    assert config["training"]["success_window_episodes"] == config["curriculum"]["window"] == 100


def test_ctrl_c_saves_a_checkpoint_that_evaluate_and_resume_read(tmp_path, monkeypatch):
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    class Interrupt(BaseCallback):
        def _on_step(self):
            if self.num_timesteps >= 192:
                raise KeyboardInterrupt
            return True

    learn = PPO.learn
    monkeypatch.setattr(PPO, "learn", lambda self, *a, callback, **kw: learn(self, *a, callback=[*callback, Interrupt()], **kw))
    run = tmp_path / "interrupted"
    tiny = ["warm_start=null", "n_timesteps=256", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=1", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=100000"]
    with pytest.raises(SystemExit) as exit_:
        train.main(["--task", "turn", "--seed", "2", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny])
    assert exit_.value.code == 130 and not (run / "policy.pt").exists()
    checkpoint = train.newest_checkpoint(run / "checkpoints")
    assert checkpoint.name == "rl_model_192_steps" and (checkpoint / "normalization.npz").is_file()
    assert json.loads((checkpoint / "state.json").read_text())["num_timesteps"] == 192
    # an interrupted run folder is evaluated at its newest checkpoint, which is also a policy itself
    at_run, at_checkpoint = (evaluate.evaluate_dir(p, episodes=1, seed=0) for p in (run, checkpoint))
    assert at_run["mean_return"] == at_checkpoint["mean_return"] and at_run["episodes"] == 1
    monkeypatch.setattr(PPO, "learn", learn)
    train.main(["--resume", str(run), "--no-progress-bar"])
    assert yaml.safe_load((run / "config.yml").read_text())["training"]["env_steps"] >= 256


def test_task_choices_are_the_registry():
    task = next(a for a in train.make_parser()._actions if a.dest == "task")
    assert list(task.choices) == sorted(TASKS)
    for name, spec in TASKS.items():  # each task's shipped config is the one its spec names
        assert train.load_config(name)["env_id"] == spec.env_id


def test_a_policy_for_another_environment_is_refused(short_run, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for name in ("policy.pt", "normalization.npz"):
        (bad / name).write_bytes((short_run / name).read_bytes())
    config = yaml.safe_load((short_run / "config.yml").read_text())
    config["observation_shape"] = [99]
    (bad / "config.yml").write_text(yaml.safe_dump(config))
    with pytest.raises(evaluate.PolicyMismatch, match="observation_shape"):
        evaluate.load_policy(bad)
    # a policy saved by another version of the environment
    config = yaml.safe_load((short_run / "config.yml").read_text())
    config["wheelleg_version"] = "0.0.1"
    (bad / "config.yml").write_text(yaml.safe_dump(config))
    with pytest.raises(evaluate.PolicyMismatch, match="wheelleg_version"):
        evaluate.load_policy(bad)
    with pytest.raises(PolicyFormatError, match="not a policy folder"):
        evaluate.load_policy(tmp_path)


def test_config_overrides():
    config = train.apply_overrides(train.load_config("turn"), ["n_envs=3", "env_kwargs.success_radius=0.2"])
    assert config["n_envs"] == 3 and config["env_kwargs"]["success_radius"] == 0.2
    with pytest.raises(ValueError, match="--set"):
        train.apply_overrides(config, ["no_equals_sign"])
    assert train._policy_kwargs("dict(log_std_init=-1.0, net_arch=dict(pi=[8], vf=[8]))")["log_std_init"] == -1.0


def test_repeated_set_flags_all_apply():
    # with nargs alone a second --set replaced the first, and a run started without its first override
    args = train.make_parser().parse_args(["--set", "n_envs=3", "--set", "env_kwargs.end_on_success=false",
                                           "env_kwargs.reward_weights.hold=2.0"])
    config = train.apply_overrides(train.load_config("step_climb"), args.set)
    assert config["n_envs"] == 3 and config["env_kwargs"]["end_on_success"] is False
    assert config["env_kwargs"]["reward_weights"]["hold"] == 2.0
    assert config["env_kwargs"]["reward_weights"]["success"] == 10.0  # the rest of the mapping kept


def test_export_matches_predict(short_run, tmp_path):
    import gymnasium as gym
    import numpy as np
    import torch

    from wheelleg.training.export import export_policy

    path = export_policy(short_run, tmp_path / "policy.pt2")
    deployed = torch.export.load(str(path)).module()
    model, norm, config, kwargs = evaluate.load_policy(short_run)
    norm.close()
    env = gym.make(config["env_id"], **kwargs)
    obs = [env.reset(seed=0)[0]]
    for i in range(20):
        o, _, terminated, truncated, _ = env.step(env.action_space.sample())
        obs.append(env.reset(seed=i + 1)[0] if terminated or truncated else o)
    obs = np.array(obs)
    expected, _ = model.predict(norm.normalize_obs(obs), deterministic=True)
    got = deployed(torch.as_tensor(obs, dtype=torch.float32)).detach().numpy()
    np.testing.assert_allclose(got, expected, atol=1e-5)
    one = deployed(torch.as_tensor(obs[:1], dtype=torch.float32)).detach().numpy()  # a batch of one works too
    np.testing.assert_allclose(one, expected[:1], atol=1e-5)


def test_rl_zoo_trains_the_registered_env(tmp_path):
    import subprocess
    import sys

    pytest.importorskip("rl_zoo3")
    # the command as written (no --conf-file): wheelleg hands RL Zoo its own hyperparameters
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "WheelLeg/StepClimb-v0",
           "--gym-packages", "wheelleg", "-n", "512",
           "--hyperparams", "n_envs:1", "n_steps:256", "batch_size:64", "--eval-freq", "-1",
           "--vec-env", "dummy", "--log-folder", str(tmp_path)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300).stdout
    assert "Loading hyperparameters from: wheelleg.training.rl_zoo" in out
    assert "step_height_range" in out  # from training/configs/step_climb.yml, not RL Zoo's default
    assert list(tmp_path.glob("ppo/WheelLeg-StepClimb-v0_*/WheelLeg-StepClimb-v0.zip"))


def test_caps_before_its_start_is_plain_ppo_bit_for_bit(tmp_path):
    tiny = ["warm_start=null", "n_timesteps=256", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=2", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=128", "regularisation_ramp=null"]
    runs = {}
    for name, caps in (("plain", "caps=null"), ("later", "caps={temporal: 0.5, spatial: 0.5, sigma: 0.1, after: 100000}"),
                       ("now", "caps={temporal: 0.5, spatial: 0.5, sigma: 0.1, after: 0}")):
        run = tmp_path / name
        train.main(["--task", "turn", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny, caps])
        runs[name] = load_tensors(run / "policy.pt")
    for key, value in runs["plain"].items():
        assert (runs["later"][key] == value).all(), key  # not one draw more than PPO's
    assert any((runs["now"][k] != v).any() for k, v in runs["plain"].items())  # and on, it changes the update


def test_the_bound_loss_starts_at_bound_after(tmp_path):
    import csv

    tiny = ["warm_start=null", "n_timesteps=768", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=1", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=128", "regularisation_ramp=null",
            "caps={temporal: 0.0, spatial: 0.0, sigma: 0.1, bound: 1.0, bound_at: 0.01, bound_after: 384}"]
    run = tmp_path / "bound"
    train.main(["--task", "turn", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny])
    rows = [r for r in csv.DictReader((run / "progress.csv").open()) if r.get("train/caps_bound")]
    # a row at T holds the update after the rollout that started at T - 256 (SB3 logs an
    # iteration's rollout before its update, and the update's losses at the next iteration)
    logged = {int(r["time/total_timesteps"]) - 256: float(r["train/caps_bound"]) for r in rows}
    assert sorted(logged) == [0, 128, 256, 384, 512]
    assert logged[0] == logged[128] == logged[256] == 0.0  # off before 384 (at 0.01 nearly every mean exceeds it)
    assert logged[384] > 0.0 and logged[512] > 0.0, logged


def test_the_env_schedule_sends_its_stage_on_time_and_again_on_resume(tmp_path, capsys):
    tiny = ["warm_start=null", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=1", "eval_freq=0", "eval_episodes=1",
            "checkpoint_freq=128", "env_schedule={256: {max_yaw_rate: 0.3, reward_weights: {drift: -1.0}}}",
            "caps={temporal: 0.0, spatial: 0.0, sigma: 0.1, symmetry: 0.5, symmetry_after: 128}"]
    run = tmp_path / "staged"
    train.main(["--task", "turn", "--run-dir", str(run), "--no-progress-bar", "--set", "n_timesteps=384", *tiny])
    stage = dict(_progress_column(run, "train/env_stage"))
    # a row at T was logged by the rollout that started at T - 128
    assert stage[128] == 0.0 and stage[256] == 0.0 and stage[384] == 1.0, stage
    # off (plain PPO, nothing logged) for the rollout from 0, on from the one from 128 steps, whose
    # update SB3 logs in the row at 384
    symmetry = dict(_progress_column(run, "train/caps_symmetry"))
    assert sorted(symmetry) == [384] and symmetry[384] > 0.0, symmetry
    _, _, _, kwargs = evaluate.load_policy(run)  # evaluated on the environment the training ended on
    assert kwargs["max_yaw_rate"] == 0.3 and kwargs["reward_weights"]["drift"] == -1.0
    capsys.readouterr()
    train.main(["--resume", str(run), "--no-progress-bar", "--set", "n_timesteps=512"])
    assert "env_schedule: from 256 steps" in capsys.readouterr().out  # the resumed envs get it again
    assert dict(_progress_column(run, "train/env_stage"))[512] == 1.0


def test_same_seed_same_run(tmp_path):
    import torch
    tiny = ["warm_start=null", "n_timesteps=256", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=2", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=100000"]
    params = []
    for name in ("a", "b"):
        train.main(["--task", "turn", "--seed", "11", "--run-dir", str(tmp_path / name), "--no-progress-bar",
                    "--set", *tiny])
        params.append(load_tensors(tmp_path / name / "policy.pt"))
    for key in params[0]:
        assert torch.equal(params[0][key], params[1][key]), key


def test_capability_table(short_run, tmp_path):
    from wheelleg.training import capability

    out = tmp_path / "cap.json"
    capability.main([str(short_run), "--episodes", "2", "--heights", "0.05", "0.06", "--json", str(out)])
    result = json.loads(out.read_text())
    assert [r["step_height_m"] for r in result["heights"]] == [0.05, 0.06]
    rates = [r["success_rate"] for r in result["heights"]]
    # the highest step is the last height of the unbroken run of passes
    expected = 0.0
    for h, r in zip((0.05, 0.06), rates):
        if r < 0.9:
            break
        expected = h
    assert result["highest_step_m"] == expected


def _progress_column(run: Path, key: str) -> list[tuple[int, float]]:
    import csv

    return [(int(r["time/total_timesteps"]), float(r[key])) for r in csv.DictReader((run / "progress.csv").open())
            if r.get(key) not in (None, "")]


def test_traverse_logs_saves_and_restores_the_terrain_level(tmp_path, capsys):
    # two envs (worker processes), each at level 2 and kept there: the curriculum's rule moves nothing
    run = tmp_path / "traverse"
    tiny = ["n_timesteps=256", "n_envs=2", "n_steps=64", "batch_size=64", "n_epochs=1", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=128", "env_kwargs.start_level=2", "env_kwargs.curriculum=false",
            "env_kwargs.randomize=false", "warm_start=null"]
    train.main(["--task", "traverse", "--seed", "1", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny])
    logged = _progress_column(run, "curriculum/terrain_level_mean")
    assert [steps for steps, _ in logged] == [128, 256] and all(level == 2.0 for _, level in logged)
    checkpoints = run_folder.checkpoints_newest_first(run / "checkpoints")
    assert [c.name for c in checkpoints] == ["rl_model_256_steps", "rl_model_128_steps"]
    for c in checkpoints:
        assert json.loads((c / "state.json").read_text())["curriculum_state"] == {"terrain_level": [2, 2]}
    # levels the run never had, one per env: the resumed run must put each worker at its own
    state_json = checkpoints[0] / "state.json"
    state = json.loads(state_json.read_text())
    state["curriculum_state"]["terrain_level"] = [3, 7]
    state_json.write_text(json.dumps(state))
    marker = json.loads((checkpoints[0] / "complete.json").read_text())
    marker["files"]["state.json"] = __import__("hashlib").sha256(state_json.read_bytes()).hexdigest()
    (checkpoints[0] / "complete.json").write_text(json.dumps(marker))
    capsys.readouterr()
    train.main(["--resume", str(run), "--no-progress-bar", "--set", "n_timesteps=384"])
    assert "resuming from" in capsys.readouterr().out
    logged = _progress_column(run, "curriculum/terrain_level_mean")
    assert logged[-1] == (384, 5.0), logged  # the mean of 3 and 7
    newest = run_folder.checkpoints_newest_first(run / "checkpoints")[0]
    assert newest.name == "rl_model_384_steps"
    assert json.loads((newest / "state.json").read_text())["curriculum_state"] == {"terrain_level": [3, 7]}
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["training"]["final_curriculum_state"] == {"terrain_level": [3, 7]}


# ------------------------------------------------------------------------------ kill -9 and Ctrl-C
RUNAWAY = ["n_timesteps=1000000", "n_steps=64", "batch_size=64", "n_epochs=1", "eval_freq=0", "eval_episodes=1",
           "warm_start=null"]
"""A run that would go on for long: the tests stop it."""


def _start(args: list[str], out: Path, nohup: bool = False) -> subprocess.Popen:
    """The trainer in a session of its own: the signals go to the process group, workers included,
    as a terminal's would. ``nohup``: started with SIGINT ignored, as ``nohup ... &`` in a script is."""
    cmd = [sys.executable, "-m", "wheelleg.training.train", "--no-progress-bar", *args]
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if nohup else None
    return subprocess.Popen(cmd, stdout=(out.with_suffix(".out")).open("w"), stderr=(out.with_suffix(".err")).open("w"),
                            start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=ignore)


def _newest_complete_steps(run: Path) -> int:
    try:
        return int(run_folder.newest_complete(run / "checkpoints", say=lambda _: None)[1]["num_timesteps"])
    except run_folder.CheckpointError:
        return 0


def _wait_for_checkpoint_after(run: Path, steps: int, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    deadline = time.monotonic() + timeout
    while _newest_complete_steps(run) <= steps:
        assert proc.poll() is None, f"training ended early (rc {proc.returncode})"
        assert time.monotonic() < deadline, "no new checkpoint"
        time.sleep(0.05)


def test_kill_9_resume_takes_the_newest_complete_checkpoint(tmp_path, capfd):
    run, rng = tmp_path / "killed", random.Random(os.getpid())
    before = 0
    for i in range(3):  # killed at a random moment after a checkpoint, often in the middle of the next one
        args = ["--resume", str(run)] if i else ["--task", "turn", "--seed", "4", "--run-dir", str(run), "--set",
                                                 *RUNAWAY, "n_envs=1", "checkpoint_freq=64"]
        proc = _start(args, tmp_path / f"session{i}")
        _wait_for_checkpoint_after(run, before, proc)
        time.sleep(rng.uniform(0.0, 0.4))
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        if i:  # each resumed session started from the newest complete checkpoint the kill before left
            out = (tmp_path / f"session{i}.out").read_text()
            assert f"resuming from {run / 'checkpoints' / f'rl_model_{before}_steps'} at {before} steps" in out, out
        before = _newest_complete_steps(run)
    # a newest checkpoint cut short (its policy.pt truncated) is skipped for the one before it
    newest, previous = [c for c in run_folder.checkpoints_newest_first(run / "checkpoints")
                        if run_folder.incomplete_reason(c) is None][:2]
    weights = newest / "policy.pt"
    weights.write_bytes(weights.read_bytes()[: weights.stat().st_size // 2])
    steps = int(previous.name.split("_")[-2])
    capfd.readouterr()
    train.main(["--resume", str(run), "--no-progress-bar", "--set", f"n_timesteps={steps + 64}"])
    out, err = capfd.readouterr()
    assert f"skipping checkpoint {newest.name}: policy.pt does not match its sha256" in err
    assert f"resuming from {previous} at {steps} steps" in out
    assert yaml.safe_load((run / "config.yml").read_text())["training"]["env_steps"] == steps + 64


@pytest.mark.parametrize("task", ["turn", "traverse"])
def test_ctrl_c_to_the_process_group_saves_and_exits_130(tmp_path, task):
    """Also with an env-side curriculum (Traverse): its checkpoint once read the workers' reply to
    the interrupted step as the level (an array) and failed to write its state."""
    run = tmp_path / "interrupted"
    proc = _start(["--task", task, "--seed", "6", "--run-dir", str(run), "--set", *RUNAWAY, "n_envs=2",
                   "checkpoint_freq=128"], tmp_path / "session")
    _wait_for_checkpoint_after(run, 0, proc)
    time.sleep(random.uniform(0.0, 0.4))
    os.killpg(proc.pid, signal.SIGINT)
    try:
        rc = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("training hung after Ctrl-C")
    err = (tmp_path / "session.err").read_text()
    assert rc == 130 and "Traceback" not in err, err
    assert "interrupted: checkpoint saved" in (tmp_path / "session.out").read_text()
    checkpoint = train.newest_checkpoint(run / "checkpoints")
    policy, venv, *_ = evaluate.load_policy(checkpoint)
    venv.close()
    assert list(policy.observation_space.shape) == yaml.safe_load((run / "config.yml").read_text())["observation_shape"]
    if task == "traverse":
        import json

        levels = json.loads((checkpoint / "state.json").read_text())["curriculum_state"].get("terrain_level", [])
        assert all(isinstance(v, int) for v in levels)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_background_run_stopped_by_kill_saves_and_exits_130(tmp_path, signum):
    """A run started as ``nohup ... &`` (SIGINT ignored) and stopped by ``kill`` (SIGTERM) or
    ``kill -INT`` on its main process, as a scheduler or a user would: it saves and says how to resume."""
    run = tmp_path / "background"
    proc = _start(["--task", "step_climb", "--seed", "7", "--run-dir", str(run), "--set", *RUNAWAY, "n_envs=2",
                   "checkpoint_freq=128"], tmp_path / "session", nohup=True)
    _wait_for_checkpoint_after(run, 0, proc)
    before = _newest_complete_steps(run)
    time.sleep(0.3)
    os.kill(proc.pid, signum)
    try:
        rc = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail(f"training went on after {signum.name}")
    err = (tmp_path / "session.err").read_text()
    assert rc == 130 and "Traceback" not in err, err
    assert f"continue with --resume {run}" in (tmp_path / "session.out").read_text()
    assert _newest_complete_steps(run) > before  # the signal's own checkpoint, not only the periodic one


def test_constraint_ends_are_logged_and_the_evaluation_runs_without_them(tmp_path):
    """A constraint violated in full at every step ends every training episode at its first step;
    the log says so, and the run's final evaluation (built without constraints) runs whole episodes."""
    import csv
    import json

    tiny = ["warm_start=null", "n_timesteps=256", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=1", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=128", "regularisation_ramp=null",
            "env_kwargs.constraints={wheel_force: {limit: -1.0, span: 1.0, p_max: 1.0}}"]
    run = tmp_path / "cat"
    train.main(["--task", "turn", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny])
    rows = [r for r in csv.DictReader((run / "progress.csv").open()) if r.get("rollout/constraint_end_rate")]
    assert rows and all(float(r["rollout/constraint_end_rate"]) == 1.0 for r in rows)
    assert all(float(r["rollout/fall_rate"]) == 0.0 for r in rows)
    assert all(float(r["rollout/ep_len_mean"]) == 1.0 for r in rows)
    evaluation = json.loads((run / "eval.json").read_text())
    assert evaluation["env_kwargs"]["constraints"] is None
    assert all(ep["steps"] > 1 for ep in evaluation["per_episode"])


def test_constraints_from_the_env_schedule_reach_the_training_envs_only(tmp_path):
    """A stage at 256 steps adds a constraint violated at every step: from then on every training
    episode ends at its first step, while the training's evaluation (built and kept without
    constraints) runs whole episodes."""
    import csv

    tiny = ["warm_start=null", "n_timesteps=512", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=1",
            "eval_freq=384", "eval_episodes=1", "checkpoint_freq=128", "regularisation_ramp=null",
            "env_schedule={256: {constraints: {wheel_force: {limit: -1.0, span: 1.0, p_max: 1.0}}}}"]
    run = tmp_path / "staged_cat"
    train.main(["--task", "turn", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny])
    rows = list(csv.DictReader((run / "progress.csv").open()))
    ends = {int(r["time/total_timesteps"]): float(r["rollout/constraint_end_rate"]) for r in rows
            if r.get("rollout/constraint_end_rate")}
    assert ends and ends[max(ends)] > 0.9, ends  # the last window: almost all one-step constraint ends
    evaluation = [float(r["eval/mean_ep_length"]) for r in rows if r.get("eval/mean_ep_length")]
    assert evaluation and all(length > 1 for length in evaluation), evaluation


def test_a_stop_signal_during_a_checkpoint_write_waits_for_its_end():
    """The signal that arrives while a checkpoint is written is raised after the write, whole: raised
    inside it (np.savez's zip), it once came out as a ValueError, exit status 1 and no checkpoint."""
    done = []
    with run_folder.stop_signals():
        with pytest.raises(KeyboardInterrupt, match="SIGTERM"):
            with run_folder.deferred_stop():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # the handler has run by now, and raised nothing here
                done.append("written")
        assert done == ["written"]
        with pytest.raises(KeyboardInterrupt):  # outside the block a signal raises at once
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
