"""Training and evaluation commands: a short run writes a complete run folder that evaluate loads."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from wheelleg.envs.tasks.registry import TASKS
from wheelleg.training import evaluate, train

SHORT = ["n_timesteps=2048", "n_envs=2", "n_steps=512", "batch_size=256", "eval_freq=1024", "eval_episodes=1",
         "checkpoint_freq=1024"]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("runs") / "step_climb_short"
    train.main(["--task", "step_climb", "--seed", "3", "--run-dir", str(run), "--no-progress-bar", "--set", *SHORT,
                "env_kwargs.step_height_range=[0.05, 0.06]"])
    return run


def test_short_run_writes_a_complete_folder(short_run):
    for name in ("model.zip", "vecnormalize.pkl", "config.yml", "progress.csv", "learning_curve.png", "eval.json"):
        assert (short_run / name).is_file(), name
    checkpoints = list((short_run / "checkpoints").glob("rl_model_*_steps.zip"))
    assert len(checkpoints) == 2  # checkpoint_freq=1024 of 2048 steps
    for c in checkpoints:  # each with the normalisation and the curriculum state that --resume reads
        steps = c.name.split("_")[-2]
        assert (c.parent / f"rl_model_vecnormalize_{steps}_steps.pkl").is_file()
        state = json.loads((c.parent / f"rl_model_state_{steps}_steps.json").read_text())
        assert state["num_timesteps"] == int(steps) and state["curriculum"]["step_height_range"][0] == 0.05
    assert train.newest_checkpoint(short_run / "checkpoints")[0].name == "rl_model_2048_steps.zip"
    config = yaml.safe_load((short_run / "config.yml").read_text())
    assert config["env_id"] == "WheelLeg/StepClimb-v0" and config["seed"] == 3
    assert config["n_timesteps"] == 2048 and config["env_kwargs"]["step_height_range"] == [0.05, 0.06]
    assert config["training"]["env_steps"] >= 2048
    summary = json.loads((short_run / "eval.json").read_text())
    assert summary["episodes"] == config["eval_episodes"] and 0.0 <= summary["success_rate"] <= 1.0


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


def test_resume_continues_from_the_checkpoint(short_run):
    # a curriculum state the run never reached (it starts at 0.06 m): the resumed run must start from it
    *_, state_json = train.newest_checkpoint(short_run / "checkpoints")
    state = json.loads(state_json.read_text())
    state["curriculum"]["step_height_range"] = [0.05, 0.07]
    state_json.write_text(json.dumps(state))
    train.main(["--resume", str(short_run), "--no-progress-bar", "--set", "n_timesteps=3072"])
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
    tiny = ["n_timesteps=256", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=1", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=100000"]
    with pytest.raises(SystemExit) as exit_:
        train.main(["--task", "turn", "--seed", "2", "--run-dir", str(run), "--no-progress-bar", "--set", *tiny])
    assert exit_.value.code == 130 and not (run / "model.zip").exists()
    model_zip, norm_pkl, state_json = train.newest_checkpoint(run / "checkpoints")
    assert model_zip.name == "rl_model_192_steps.zip" and norm_pkl.is_file()
    assert json.loads(state_json.read_text())["num_timesteps"] == 192
    # an interrupted run folder is evaluated at its newest checkpoint, which is also a policy itself
    at_run, at_zip = (evaluate.evaluate_dir(p, episodes=1, seed=0) for p in (run, model_zip))
    assert at_run["mean_return"] == at_zip["mean_return"] and at_run["episodes"] == 1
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
    for name in ("model.zip", "vecnormalize.pkl"):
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
    with pytest.raises(SystemExit, match="not a policy folder"):
        evaluate.load_policy(tmp_path)


def test_config_overrides():
    config = train.apply_overrides(train.load_config("turn"), ["n_envs=3", "env_kwargs.success_radius=0.2"])
    assert config["n_envs"] == 3 and config["env_kwargs"]["success_radius"] == 0.2
    with pytest.raises(SystemExit):
        train.apply_overrides(config, ["no_equals_sign"])
    assert train._policy_kwargs("dict(log_std_init=-1.0, net_arch=dict(pi=[8], vf=[8]))")["log_std_init"] == -1.0


def test_export_matches_predict(short_run, tmp_path):
    import gymnasium as gym
    import numpy as np
    import torch

    from wheelleg.training.export import export_policy

    path = export_policy(short_run, tmp_path / "policy.pt2")
    deployed = torch.export.load(str(path)).module()
    model, norm, config, kwargs = evaluate.load_policy(short_run)
    env = gym.make(config["env_id"], **kwargs)
    obs = [env.reset(seed=0)[0]]
    for _ in range(20):
        obs.append(env.step(env.action_space.sample())[0])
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


def test_same_seed_same_run(tmp_path):
    import torch
    from stable_baselines3 import PPO

    tiny = ["n_timesteps=256", "n_envs=1", "n_steps=128", "batch_size=64", "n_epochs=2", "eval_freq=0",
            "eval_episodes=1", "checkpoint_freq=100000"]
    params = []
    for name in ("a", "b"):
        train.main(["--task", "turn", "--seed", "11", "--run-dir", str(tmp_path / name), "--no-progress-bar",
                    "--set", *tiny])
        params.append(PPO.load(tmp_path / name / "model.zip", device="cpu").policy.state_dict())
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
