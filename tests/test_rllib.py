"""RLlib training (training/rllib.py) on a simulated two-node Ray cluster: one env runner on each
node, checkpoints, resume with the step count continuing; and the errors of the command line.

Skipped without Ray (``pip install "wheelleg[ray]"``). The cluster is two Ray nodes on this machine
with one CPU each (``ray.cluster_utils.Cluster``), shut down even when a test fails.
"""

from __future__ import annotations

import csv
import signal
import socket
import sys
from pathlib import Path

import pytest
import yaml

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from wheelleg.training import rllib  # noqa: E402 - after the skip: it needs nothing of Ray to import
from wheelleg.training.train import load_config  # noqa: E402

RL_CONFIG = str(Path(rllib.__file__).parent / "configs" / "step_climb_rl.yml")
"""StepClimb from a random policy: its height curriculum, cost ramp and CAPS (the shipped config
holds a clone of a scripted climb, which RLlib's trainer does not load)."""
ITERATION = 32
"""Environment steps per iteration of the tiny runs: n_steps * n_envs."""
TINY = ["n_envs=2", "n_steps=16", "batch_size=16", "n_epochs=1", f"n_timesteps={2 * ITERATION}",
        f"checkpoint_freq={ITERATION}",
        # 8-step episodes (gymnasium.make's own kwarg), so that some end in each iteration's 32 steps
        "env_kwargs.max_episode_steps=8"]
LIMIT_S = 300
"""The whole module's bound: a hung Ray call fails the test instead of the CI run."""


@pytest.fixture(scope="module", autouse=True)
def bounded():
    def expire(signum, frame):
        raise TimeoutError(f"tests/test_rllib.py ran past {LIMIT_S} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(LIMIT_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope="module")
def cluster():
    """Two Ray nodes (a head and one more) of one CPU each on this machine."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        yield cluster
    finally:
        ray.shutdown()  # the command's own connection, if a failure left it open
        cluster.shutdown()


def _steps(run) -> list[int]:
    with (run / "progress.csv").open() as fh:
        return [int(float(row["time/total_timesteps"])) for row in csv.DictReader(fh)]


def test_two_nodes_train_checkpoint_and_resume(cluster, tmp_path):
    run = tmp_path / "run"
    out = rllib.main(["--task", "step_climb", "--config", RL_CONFIG, "--address", cluster.address,
                      "--env-runners", "2",
                      "--envs-per-runner", "1", "--run-dir", str(run), "--set", *TINY])
    # one env runner on each node: the env (registered with ray.tune) was built on both
    assert len(out["env_runner_nodes"]) == 2
    assert set(out["env_runner_nodes"]) == {node.node_id for node in cluster.list_all_nodes()}
    assert out["iterations"] == 2 and out["env_steps"] == 2 * ITERATION
    checkpoints = rllib.checkpoints_newest_first(run / "checkpoints")
    assert [c.name for c in checkpoints] == [f"rllib_{2 * ITERATION}_steps", f"rllib_{ITERATION}_steps"]
    assert all(rllib.incomplete_reason(c) is None for c in checkpoints)
    assert _steps(run) == [ITERATION, 2 * ITERATION]
    with (run / "progress.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    # 8-step episodes ended: their unnormalised return and outcome were reported
    assert any(r.get("rollout/ep_rew_mean") for r in rows) and any(r.get("rollout/success_rate") for r in rows)
    # the config's CAPS losses ran in the learner (training/rllib_caps.py), at the cost ramp's factor
    assert all(float(r["train/caps_temporal"]) > 0.0 < float(r["train/caps_spatial"]) for r in rows)
    assert list(run.glob("events.out.tfevents.*"))
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["rllib"]["env_runners"] == 2 and config["rllib"]["address"] == cluster.address
    assert config["rllib"]["ppo"]["train_batch_size_per_learner"] == ITERATION
    assert config["env_kwargs"]["randomize"] is True  # the task's env_kwargs reached the run

    # the resumed run takes the address and runners from config.yml; its step count goes on
    resumed = rllib.main(["--resume", str(run), "--set", f"n_timesteps={3 * ITERATION}"])
    assert resumed["iterations"] == 3 and resumed["env_steps"] == 3 * ITERATION
    assert set(resumed["env_runner_nodes"]) == set(out["env_runner_nodes"])
    assert _steps(run) == [ITERATION, 2 * ITERATION, 3 * ITERATION]
    assert rllib.checkpoints_newest_first(run / "checkpoints")[0].name == f"rllib_{3 * ITERATION}_steps"
    check_policy_folder(run)


def check_policy_folder(run):
    """The run folder is a policy folder: evaluate reads it, and its exported ``policy.pt2`` gives
    RLlib's own deterministic actions (its MeanStdFilter, then its module's mean, clipped)."""
    import numpy as np
    import torch
    from ray.rllib.connectors.env_to_module.env_to_module_pipeline import EnvToModulePipeline
    from ray.rllib.core.rl_module.rl_module import RLModule

    from wheelleg.training import evaluate, export

    newest = rllib.checkpoints_newest_first(run / "checkpoints")[0]
    assert evaluate.policy_files(newest).weights == newest / "policy.pt"  # a checkpoint is one too
    summary = evaluate.evaluate_dir(run, episodes=1, seed=0)
    assert summary["episodes"] == 1 and 0.0 <= summary["success_rate"] <= 1.0
    program = torch.export.load(export.export_policy(run)).module()

    module = RLModule.from_checkpoint(newest / "learner_group" / "learner" / "rl_module" / "default_policy")
    pipeline = EnvToModulePipeline.from_checkpoint(newest / "env_runner" / "env_to_module_connector")
    (obs_filter,) = [c for c in pipeline.connectors if type(c).__name__ == "MeanStdFilter"]
    config = yaml.safe_load((run / "config.yml").read_text())
    obs_dim, act_dim = config["observation_shape"][0], config["action_shape"][0]
    obs = np.random.default_rng(1).normal(scale=2.0, size=(64, obs_dim)).astype(np.float32)
    normalized = obs_filter._filters[None](obs, update=False)
    with torch.no_grad():
        mean = module.forward_inference({"obs": torch.as_tensor(normalized)})["action_dist_inputs"][:, :act_dim]
        deployed = program(torch.as_tensor(obs)).numpy()
    np.testing.assert_allclose(deployed, np.clip(mean.numpy(), -1.0, 1.0), atol=1e-5)


def test_more_env_runners_than_cpus_exits_2(cluster, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        rllib.main(["--task", "turn", "--address", cluster.address, "--env-runners", "3",
                    "--run-dir", str(tmp_path / "run"), "--set", *TINY])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--env-runners 3" in err and "2 CPUs" in err
    assert not (tmp_path / "run").exists()  # refused before the run folder was made


def test_unreachable_address_exits_2(tmp_path, capsys):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(SystemExit) as exc:
        rllib.main(["--task", "turn", "--address", f"127.0.0.1:{port}", "--run-dir", str(tmp_path / "run")])
    assert exc.value.code == 2
    assert f"--address 127.0.0.1:{port}: no Ray cluster answers there" in capsys.readouterr().err


def test_without_ray_it_says_how_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(SystemExit) as exc:
        rllib.main(["--task", "turn", "--run-dir", str(tmp_path / "run")])
    assert exc.value.code == 1
    assert 'pip install "wheelleg[ray]"' in capsys.readouterr().err


def test_the_sb3_hyperparameters_map_to_rllib():
    config = load_config(path=RL_CONFIG)
    ppo = rllib.ppo_hyperparameters(config)
    assert ppo["train_batch_size_per_learner"] == config["n_steps"] * config["n_envs"] == 2048
    assert (ppo["minibatch_size"], ppo["num_epochs"], ppo["lambda_"], ppo["lr"], ppo["clip_param"]) == (
        256, 5, 0.95, 3.0e-4, 0.2)
    assert (ppo["entropy_coeff"], ppo["vf_loss_coeff"], ppo["grad_clip"]) == (0.0, 0.5, 0.5)
    assert ppo["use_kl_loss"] is False and ppo["vf_clip_param"] == float("inf")  # as SB3's PPO
    model, log_std_init = rllib.model_config(config)
    assert model["fcnet_hiddens"] == [128, 128] and model["free_log_std"] and not model["vf_share_layers"]
    assert log_std_init == -1.0
    with pytest.raises(rllib.ConfigError, match="same layers for pi and vf"):
        rllib.model_config({"policy_kwargs": "dict(net_arch=dict(pi=[64], vf=[32]))"})


def test_the_episode_window_spans_iterations():
    window = rllib.EpisodeWindow(size=4)
    assert window.add(None, 0) is None  # no episode has ended yet
    assert window.add(1.0, 2) == 1.0
    assert window.add(None, 0) == 1.0  # an iteration without episodes keeps the last ones
    assert window.add(0.0, 3) == 0.25  # the 3 newest and 1 of the 2 before
    assert window.add(0.5, 4) == 0.5 and len(window.parts) == 1


def test_the_step_height_curriculum_reaches_the_envs_and_resumes(cluster, tmp_path, monkeypatch):
    """Every episode reported a success and a window of one episode: each iteration promotes. The
    sampling runs in this process (no env runners), so the envs' own setter can be watched."""
    from wheelleg.envs.tasks.step_climb import StepClimbEnv

    sent = []
    original = StepClimbEnv.set_step_height_range

    def watch(self, step_height_range):
        sent.append((id(self), tuple(step_height_range)))
        original(self, step_height_range)

    def always_success(*, metrics_logger, **_):
        metrics_logger.log_value(rllib.SUCCESS_KEY, 1.0, reduce="mean", window=rllib.SUCCESS_WINDOW)

    monkeypatch.setattr(StepClimbEnv, "set_step_height_range", watch)
    monkeypatch.setattr(rllib, "on_episode_end", always_success)
    run = tmp_path / "run"
    flags = ["--task", "step_climb", "--config", RL_CONFIG, "--address", cluster.address, "--env-runners", "0",
             "--envs-per-runner", "1",
             "--run-dir", str(run),
             "--set", *TINY, "curriculum.window=1", "curriculum.increment=0.01"]
    rllib.main(flags)
    with (run / "progress.csv").open() as fh:
        heights = [float(r["curriculum/step_height_max_m"]) for r in csv.DictReader(fh)]
    assert heights == [0.11, 0.12]  # from the config's (0.05, 0.10)
    assert [r for _, r in sent][-2:] == [(0.05, 0.11), (0.05, 0.12)]
    newest = rllib.checkpoints_newest_first(run / "checkpoints")[0]
    assert __import__("json").loads((newest / rllib.STATE).read_text())["curriculum"] == {
        "step_height_range": [0.05, 0.12]}

    sent.clear()
    rllib.main(["--resume", str(run), "--set", f"n_timesteps={3 * ITERATION}"])
    # the sampling env gets the saved range back before sampling, then the next promotion (other
    # envs, built to read the spaces, keep the config's)
    (env,) = {e for e, r in sent if r == (0.05, 0.12)}
    assert [r for e, r in sent if e == env] == [(0.05, 0.10), (0.05, 0.12), (0.05, 0.13)]
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["training"]["final_step_height_range"] == [0.05, 0.13]


def test_caps_pairs_each_step_with_its_next_observation(cluster):
    """The CAPS learner's state pairs: in the train batch, each step's NEXT_OBS is the next row's
    observation of the same episode; the row RLlib adds to bootstrap an episode (the last of each)
    is masked out of the loss, which is where the pairs would cross into the next episode."""
    import logging

    import numpy as np

    config = load_config(path=RL_CONFIG)
    config.update(n_envs=1, n_steps=40, batch_size=40)
    config["env_kwargs"]["max_episode_steps"] = 15
    ray.init(address=cluster.address, logging_level=logging.WARNING)
    try:
        rllib.register_envs()
        algo = rllib.algorithm_config(config, 0, 0, 1).build_algo()
        try:
            episodes = algo.env_runner.sample(num_timesteps=40)
            lengths = [len(e) for e in episodes]  # before the pipeline adds each its bootstrap row
            learner = algo.learner_group._learner
            assert type(learner).__name__ == "CapsPPOTorchLearner"  # the config's caps section is set
            batch = learner._learner_connector(rl_module=learner.module, batch={}, episodes=episodes,
                                               shared_data={})["default_policy"]
        finally:
            algo.stop()
    finally:
        ray.shutdown()
    obs, nxt, mask = (batch[k].numpy() for k in ("obs", "new_obs", "loss_mask"))
    rows = np.cumsum([n + 1 for n in lengths])  # each episode's steps and its bootstrap row
    assert len(obs) == rows[-1] and not mask[rows - 1].any() and mask.sum() == sum(lengths)
    for i in np.flatnonzero(mask):
        np.testing.assert_array_equal(nxt[i], obs[i + 1])
    assert not np.array_equal(nxt[rows[0] - 1], obs[rows[0]])  # across episodes: no pair, and masked
