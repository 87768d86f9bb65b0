"""Bad flags and config values are refused where they enter, naming the argument: one row each.

CLI rows: (command, argv, substring of the error). Each must exit with status 2 (argparse's usage
error) before any training starts. API rows: (call, substring) raising ``ValueError``.
Placeholders in braces are files made by the ``places`` fixture.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from wheelleg.training import capability, evaluate, export, policy_io, train
from wheelleg.training.validation import validate_config

PICKLE = "in SB3's pickle format: reading it runs any code"
TRAIN_TURN = ["--task", "turn", "--run-dir", "{fresh}", "--no-progress-bar", "--set"]
# the RL recipe's config: its curriculum, cost ramp and CAPS sections are there to get wrong
TRAIN_STEP = ["--task", "step_climb", "--config", "{step_rl_yml}", "--run-dir", "{fresh}", "--no-progress-bar", "--set"]

CLI_ROWS = [
    # train: flags
    ("train", ["--seed", "-1"], "--seed"),
    ("train", ["--seed", "abc"], "--seed"),
    ("train", ["--seed", str(2**31)], "--seed"),
    ("train", ["--task", "fly"], "--task"),
    ("train", ["--config", "{missing}"], "--config"),
    ("train", ["--config", "{list_yml}"], "mapping"),
    ("train", ["--config", "{bad_yml}"], "not valid YAML"),
    ("train", ["--config", "{no_gamma_yml}", "--run-dir", "{fresh}"], "gamma"),
    ("train", ["--task", "turn", "--config", "{step_yml}"], "--task"),
    ("train", ["--set", "no_equals"], "--set"),
    ("train", ["--set", "=5"], "--set"),
    ("train", ["--set", "n_envs.x=1"], "n_envs"),
    ("train", ["--resume", "{missing}"], "--resume"),
    ("train", ["--resume", "{run}", "--task", "turn"], "--task"),
    ("train", ["--resume", "{run}", "--overwrite"], "--overwrite"),
    ("train", ["--resume", "{run}", "--run-dir", "{fresh}"], "--run-dir"),
    ("train", ["--resume", "{run}", "--seed", "3"], "--seed"),
    ("train", ["--resume", "{run}"], "no checkpoint"),
    ("train", ["--resume", "{sb3_run}"], PICKLE),
    ("train", ["--resume", "{run}", "--set", "env_id=WheelLeg/StepClimb-v0"], "env_id"),
    ("train", ["--task", "turn", "--run-dir", "{run}"], "--overwrite"),
    ("train", ["--task", "turn", "--run-dir", "{junk}", "--overwrite"], "not a run folder"),
    # train: config values
    ("train", [*TRAIN_TURN, "n_timesteps=-5"], "n_timesteps"),
    ("train", [*TRAIN_TURN, "n_timesteps=0"], "n_timesteps"),
    ("train", [*TRAIN_TURN, "n_timesteps=lots"], "n_timesteps"),
    ("train", [*TRAIN_TURN, "n_envs=0"], "n_envs"),
    ("train", [*TRAIN_TURN, "n_envs=true"], "n_envs"),
    ("train", [*TRAIN_TURN, "n_envs=2.5"], "n_envs"),
    ("train", [*TRAIN_TURN, "checkpoint_freq=0"], "checkpoint_freq"),
    ("train", [*TRAIN_TURN, "checkpoint_freq=100"], "checkpoint_freq"),
    ("train", [*TRAIN_TURN, "eval_freq=-1"], "eval_freq"),
    ("train", [*TRAIN_TURN, "eval_freq=1"], "eval_freq"),
    ("train", [*TRAIN_TURN, "eval_episodes=0"], "eval_episodes"),
    ("train", [*TRAIN_TURN, "gamma=1.5"], "gamma"),
    ("train", [*TRAIN_TURN, "gamma=null"], "gamma"),
    ("train", [*TRAIN_TURN, "gae_lambda=-0.1"], "gae_lambda"),
    ("train", [*TRAIN_TURN, "learning_rate=0"], "learning_rate"),
    ("train", [*TRAIN_TURN, "learning_rate=.nan"], "learning_rate"),
    ("train", [*TRAIN_TURN, "batch_size=1"], "batch_size"),
    ("train", [*TRAIN_TURN, "batch_size=100000"], "batch_size"),
    ("train", [*TRAIN_TURN, "n_steps=1"], "n_steps"),
    ("train", [*TRAIN_TURN, "n_epochs=0"], "n_epochs"),
    ("train", [*TRAIN_TURN, "clip_range=0"], "clip_range"),
    ("train", [*TRAIN_TURN, "ent_coef=-1"], "ent_coef"),
    ("train", [*TRAIN_TURN, "max_grad_norm=0"], "max_grad_norm"),
    ("train", [*TRAIN_TURN, "policy=CnnPolicy"], "policy"),
    ("train", [*TRAIN_TURN, "policy_kwargs=dict(foo=1)"], "policy_kwargs"),
    ("train", [*TRAIN_TURN, "policy_kwargs=dict(net_arch=[0])"], "net_arch"),
    ("train", [*TRAIN_TURN, "policy_kwargs=__import__('os')"], "policy_kwargs"),
    ("train", [*TRAIN_TURN, "normalize=maybe"], "normalize"),
    ("train", [*TRAIN_TURN, "env_id=WheelLeg/Fly-v0"], "env_id"),
    ("train", [*TRAIN_TURN, "env_kwargs=[1]"], "env_kwargs"),
    ("train", [*TRAIN_TURN, "env_kwargs.bogus=1"], "env_kwargs"),
    ("train", [*TRAIN_TURN, "n_timestep=5"], "n_timestep"),
    ("train", [*TRAIN_TURN, "seed=5"], "seed"),
    ("train", [*TRAIN_TURN, "curriculum={window: 5}"], "curriculum"),
    ("train", [*TRAIN_STEP, "env_kwargs.step_height_range=[0.2, 0.1]"], "env_kwargs"),
    ("train", [*TRAIN_STEP, "curriculum.window=0"], "curriculum.window"),
    ("train", [*TRAIN_STEP, "curriculum.success_threshold=2"], "curriculum.success_threshold"),
    ("train", [*TRAIN_STEP, "caps=[0.3]"], "caps"),
    ("train", [*TRAIN_STEP, "caps.temporal=-1"], "caps.temporal"),
    ("train", [*TRAIN_STEP, "caps.sigma=0"], "caps.sigma"),
    ("train", [*TRAIN_STEP, "caps.lambda=1"], "caps.lambda"),
    ("train", [*TRAIN_STEP, "caps.bound=-1"], "caps.bound"),
    ("train", [*TRAIN_STEP, "caps.bound_at=1.5"], "caps.bound_at"),
    ("train", [*TRAIN_STEP, "caps.symmetry=-0.5"], "caps.symmetry"),
    ("train", [*TRAIN_STEP, "caps.mirror_rollouts=1"], "caps.mirror_rollouts"),
    ("train", [*TRAIN_TURN, "env_schedule=[1]"], "env_schedule"),
    ("train", [*TRAIN_TURN, "env_schedule={-5: {max_yaw_rate: 0.5}}"], "env_schedule key"),
    ("train", [*TRAIN_TURN, "env_schedule={100: {}}"], "env_schedule.100"),
    ("train", [*TRAIN_TURN, "env_schedule={100: {heading_tolerance: 0.1}}"], "env_schedule.100.heading_tolerance"),
    ("train", [*TRAIN_TURN, "env_schedule={100: {regularisation_scale: 0.5}}"], "env_schedule.100.regularisation_scale"),
    ("train", [*TRAIN_STEP, "regularisation_ramp.after={progress: 10}"], "regularisation_ramp.after"),
    ("train", [*TRAIN_STEP, "regularisation_ramp.after={roll_pitch_excess: -1}"], "regularisation_ramp.after.roll_pitch_excess"),
    ("train", [*TRAIN_STEP, "regularisation_ramp.after=[1]"], "regularisation_ramp.after"),
    ("train", [*TRAIN_STEP, "warm_start={policy: nope}"], "warm_start.policy"),
    ("train", [*TRAIN_STEP, "warm_start.steps=0"], "warm_start"),
    # evaluate
    ("evaluate", ["{run}", "--episodes", "0"], "--episodes"),
    ("evaluate", ["{run}", "--episodes", "-3"], "--episodes"),
    ("evaluate", ["{run}", "--episodes", "x"], "--episodes"),
    ("evaluate", ["{run}", "--seed", "-1"], "--seed"),
    ("evaluate", ["{run}", "--env-kwargs", "[1]"], "--env-kwargs"),
    ("evaluate", ["{run}", "--env-kwargs", "{bad"], "--env-kwargs"),
    ("evaluate", ["{run}", "--json", "{missing}/x.json"], "--json"),
    ("evaluate", ["{run}", "--video", "{missing}/x.mp4"], "--video"),
    ("evaluate", ["{run}", "--task", "fly"], "--task"),
    ("evaluate", ["{missing}"], "not a policy folder"),
    ("evaluate", ["{sb3}"], PICKLE),
    # capability
    ("capability", ["{run}", "--bar", "2"], "--bar"),
    ("capability", ["{run}", "--bar", "0"], "--bar"),
    ("capability", ["{run}", "--bar", "-0.5"], "--bar"),
    ("capability", ["{run}", "--episodes", "0"], "--episodes"),
    ("capability", ["{run}", "--seed", "-1"], "--seed"),
    ("capability", ["{run}", "--heights", "-0.1"], "--heights"),
    ("capability", ["{run}", "--heights", "5"], "--heights"),
    ("capability", ["{run}", "--heights"], "--heights"),
    ("capability", ["{run}", "--json", "{missing}/x.json"], "--json"),
    ("capability", ["{sb3}"], "the step capability needs one for WheelLeg/StepClimb-v0"),
    ("capability", ["{sb3_step}"], PICKLE),
    # export
    ("export", ["{run}", "--out", "{missing}/p.pt2"], "--out"),
    ("export", ["{run}", "--out", "{fresh}.txt"], "--out"),
    ("export", ["{missing}"], "not a policy folder"),
    ("export", ["{sb3}"], PICKLE),
    # the converter
    ("policy_io", ["convert", "{run}", "--trust-pickle"], "not an SB3 policy folder"),
    ("policy_io", ["convert", "{sb3}"], PICKLE),
    ("policy_io", [], "command"),
]
MAINS = {"train": train.main, "evaluate": evaluate.main, "capability": capability.main, "export": export.main,
         "policy_io": policy_io.main}


def _turn(**changes):
    return {**train.load_config("turn"), **changes}


API_ROWS = [
    (lambda p: validate_config([1, 2]), "mapping"),
    (lambda p: validate_config("n_envs: 4"), "mapping"),
    (lambda p: validate_config({k: v for k, v in _turn().items() if k != "gamma"}), "gamma"),
    (lambda p: validate_config(_turn(n_timesteps=math.inf)), "n_timesteps"),
    (lambda p: train.train(_turn(), p["fresh"], seed=-1), "seed"),
    (lambda p: train.train(_turn(n_envs=0), p["fresh"], seed=0), "n_envs"),
    (lambda p: train.apply_overrides(_turn(), ["no_equals"]), "--set"),
    (lambda p: evaluate.evaluate_dir("scripted:stance_drive", episodes=0, task="turn"), "episodes"),
    (lambda p: evaluate.evaluate_dir("scripted:stance_drive", seed=-1, task="turn"), "seed"),
    (lambda p: evaluate.evaluate_dir(p["sb3"], episodes=1), PICKLE),
    (lambda p: capability.step_capability("scripted:stance_drive", [0.1], bar=2), "bar"),
    (lambda p: capability.step_capability("scripted:stance_drive", [], bar=0.9), "heights"),
    (lambda p: capability.step_capability("scripted:stance_drive", [0.1], episodes=0), "episodes"),
    (lambda p: export.export_policy(p["sb3"]), PICKLE),
]
ROWS = len(CLI_ROWS) + len(API_ROWS)
"""How many bad inputs the table covers."""


@pytest.fixture(scope="module")
def places(tmp_path_factory) -> dict[str, str]:
    base = tmp_path_factory.mktemp("cli")
    turn = {**train.load_config("turn"), "seed": 0}
    p = {"missing": base / "missing", "fresh": base / "fresh", "list_yml": base / "list.yml",
         "bad_yml": base / "bad.yml", "no_gamma_yml": base / "no_gamma.yml", "step_yml": base / "step.yml",
         "run": base / "run", "sb3_run": base / "sb3_run", "junk": base / "junk", "sb3": base / "sb3",
         "sb3_step": base / "sb3_step", "step_rl_yml": Path(train.__file__).parent / "configs" / "step_climb_rl.yml"}
    p["list_yml"].write_text("- 1\n- 2\n")
    p["bad_yml"].write_text("n_envs: [\n")
    p["no_gamma_yml"].write_text(yaml.safe_dump({k: v for k, v in turn.items() if k not in ("gamma", "seed")}))
    p["step_yml"].write_text(yaml.safe_dump(train.load_config("step_climb")))
    for folder in ("run", "sb3_run", "junk", "sb3", "sb3_step"):
        p[folder].mkdir()
    for folder in ("run", "sb3_run", "sb3"):
        (p[folder] / "config.yml").write_text(yaml.safe_dump(turn))
    (p["sb3_step"] / "config.yml").write_text(p["step_yml"].read_text())
    (p["sb3_step"] / "model.zip").write_bytes(b"never read")
    (p["sb3_run"] / "checkpoints").mkdir()
    (p["sb3_run"] / "checkpoints" / "rl_model_64_steps.zip").write_bytes(b"never read")
    (p["sb3"] / "model.zip").write_bytes(b"never read")
    (p["junk"] / "notes.txt").write_text("not a run")
    return {k: str(v) for k, v in p.items()}


def _fill(arg: str, places: dict[str, str]) -> str:
    for key, path in places.items():
        arg = arg.replace("{" + key + "}", path)
    return arg


@pytest.fixture(autouse=True)
def no_training(monkeypatch):
    """A row that got past validation would start a training: fail it instead."""

    def refuse(*args, **kwargs):
        raise AssertionError("the bad value was not caught before the environments were made")

    monkeypatch.setattr(train, "make_vec_env", refuse)


def test_the_table_is_large():
    assert ROWS >= 40


@pytest.mark.parametrize("command, argv, needle", CLI_ROWS, ids=[f"{c} {' '.join(a)}" for c, a, _ in CLI_ROWS])
def test_bad_flag_or_config_value_is_refused(command, argv, needle, places, capsys):
    with pytest.raises(SystemExit) as exit_:
        MAINS[command]([_fill(a, places) for a in argv])
    err = capsys.readouterr().err
    assert exit_.value.code == 2, err
    assert needle in err.split("error:", 1)[-1], err  # in the message, not in the usage line above it


@pytest.mark.parametrize("call, needle", API_ROWS, ids=[str(i) for i in range(len(API_ROWS))])
def test_bad_python_argument_raises_value_error(call, needle, places):
    with pytest.raises(ValueError, match=needle.replace("-", r"\-")) as exc:
        call(places)
    assert needle in str(exc.value)
