"""Sampling throughput of RLlib's PPO env runners next to SB3's ``SubprocVecEnv``, on ``WheelLeg/StepClimb-v0``.

Run from the repository root, in an environment with Ray (``pip install "wheelleg[ray]"``)::

    python tests/benchmarks/bench_rllib.py [--steps 8000] [--repeats 3] [--warmup 500]

A script, not a test. It prints environment steps per second of sampling alone (the policy's
actions included, no learning updates) for:

* RLlib PPO on the new API stack, built by :func:`wheelleg.training.rllib.algorithm_config` as
  the RLlib trainer builds it (a local Ray instance, two remote env runners of one CPU and one
  environment each), sampled through ``EnvRunner.sample(num_timesteps=...)`` on one runner
  (the other idle) and on both at once; the episodes come back to the driver, as in training;
* SB3: a ``SubprocVecEnv`` (forkserver) of 1 and of 2 worker processes, stepped in this
  process with the actions of an SB3 ``PPO("MlpPolicy")`` policy, computed as its
  ``collect_rollouts`` does (``policy(obs)``: action, value and log-probability, clipped).

Both use the ``env_kwargs`` and ``policy_kwargs`` (net_arch 128x128) of
``training/configs/step_climb.yml``, stochastic actions, and one torch thread per process. The
RLlib runners also apply what the config's ``normalize: true`` adds there (``MeanStdFilter``,
``NormalizeReward``); the SB3 side has no ``VecNormalize``. Method: each configuration is warmed
up (``--warmup`` steps per worker), then sampled for ``--steps`` environment steps in all (split
over its workers), best of ``--repeats``, the configurations interleaved in every repeat so that
load changes hit every row alike. The steps counted are those returned (the episodes' lengths),
not those asked for. The figures only mean something on an otherwise idle machine with a free
core per worker (2), ideally one more for the sampling process.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from wheelleg.training import rllib, run_folder, train as sb3_train  # noqa: E402
from wheelleg.training.validation import policy_kwargs  # noqa: E402

WORKERS = (1, 2)
SEED = 0


def rllib_sampler(algo, n: int):
    """Steps of one timed ``sample`` call on the first ``n`` remote env runners, in parallel."""
    ids = list(range(1, n + 1))  # remote runner ids start at 1 (0 is the local runner)

    def sample(steps: int) -> int:
        per_runner = algo.env_runner_group.foreach_env_runner(
            lambda runner: runner.sample(num_timesteps=steps // n), local_env_runner=False,
            remote_worker_ids=ids)
        return sum(len(episode) for episodes in per_runner for episode in episodes)

    return sample


def sb3_sampler(venv, model):
    """Steps of ``venv`` driven by ``model``'s policy as SB3's ``collect_rollouts`` drives it."""
    from stable_baselines3.common.utils import obs_as_tensor

    low, high = venv.action_space.low, venv.action_space.high
    obs = [venv.reset()]

    def sample(steps: int) -> int:
        for _ in range(steps // venv.num_envs):
            with torch.no_grad():
                actions, _, _ = model.policy(obs_as_tensor(obs[0], model.device))
            obs[0], _, _, _ = venv.step(np.clip(actions.numpy(), low, high))
        return steps // venv.num_envs * venv.num_envs

    return sample


def make_subproc_env(env_id: str, env_kwargs: dict, n: int):
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if n > 1:
        return sb3_train.make_vec_env(env_id, env_kwargs, n, SEED)
    # make_vec_env gives a DummyVecEnv (in this process) for one env; here its worker is a process
    return SubprocVecEnv([run_folder.ignoring_sigint(sb3_train.make_env_fn(env_id, env_kwargs, 0, SEED))],
                         start_method="forkserver")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="env steps per timed sample, over all workers")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=500, help="env steps per worker before timing")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    import ray
    import stable_baselines3
    from stable_baselines3 import PPO

    config = sb3_train.load_config("step_climb")
    env_id, env_kwargs = config["env_id"], dict(config["env_kwargs"])
    print(f"python {platform.python_version()}  ray {ray.__version__}  stable-baselines3 "
          f"{stable_baselines3.__version__}  torch {torch.__version__}  mujoco {mujoco.__version__}  "
          f"gymnasium {gym.__version__}  CPUs {os.cpu_count()}")
    print(f"{env_id}, net_arch {policy_kwargs(config['policy_kwargs'])['net_arch']}; {args.steps} env steps "
          f"per timed sample, best of {args.repeats}, after {args.warmup} warm-up steps per worker\n")

    venvs, algo = [], None
    try:
        samplers = {}
        for n in WORKERS:
            venvs.append(make_subproc_env(env_id, env_kwargs, n))
            model = PPO("MlpPolicy", venvs[-1], policy_kwargs=policy_kwargs(config["policy_kwargs"]),
                        device="cpu", seed=SEED)
            samplers["SB3 SubprocVecEnv", n] = sb3_sampler(venvs[-1], model)
        cpus = rllib.connect("local")
        rllib.check_env_runners(max(WORKERS), cpus, "local")
        rllib.register_envs()
        # one algorithm with the most runners: the 1-runner row samples on one of them, since a
        # second algorithm's runners would not find free CPUs on a small machine
        algo = rllib.algorithm_config(config, SEED, env_runners=max(WORKERS), envs_per_runner=1).build_algo()
        for n in WORKERS:
            samplers["RLlib PPO EnvRunner", n] = rllib_sampler(algo, n)

        for (_, n), sample in samplers.items():
            sample(args.warmup * n)
        best = dict.fromkeys(samplers, 0.0)
        for _ in range(args.repeats):
            for key, sample in samplers.items():  # interleaved, so load changes hit every row alike
                t0 = time.perf_counter()
                steps = sample(args.steps)
                best[key] = max(best[key], steps / (time.perf_counter() - t0))
    finally:
        if algo is not None:
            algo.stop()
        ray.shutdown()
        for venv in venvs:
            run_folder.close_env(venv)

    print(f"{'sampler':<22} {'workers':>7} {'env steps/s':>12} {'per worker':>11} {'vs SB3':>7}")
    for sampler in ("RLlib PPO EnvRunner", "SB3 SubprocVecEnv"):
        for n in WORKERS:
            sps = best[sampler, n]
            print(f"{sampler:<22} {n:7d} {sps:12.0f} {sps / n:11.0f} {sps / best['SB3 SubprocVecEnv', n]:7.2f}")


if __name__ == "__main__":
    main()
