"""How far a policy is from its own left-right mirror image: the mean ‖μ(s) − M_a μ(M_s s)‖ (action
units) over the states of one of its episodes, with its learned standard deviations.

    python docs/mirror_asymmetry.py runs/sc17/checkpoints/rl_model_700000_steps \
        runs/sc16/checkpoints/rl_model_700000_steps --steps 300 --seed 5

μ is the Gaussian's mean in the policy's (standardised) observation units, the mirror that of the
task (``env.unwrapped.mirror``, through the policy's normalisation statistics: what the symmetry
loss and the mirrored rollouts of ``training/caps.py`` use). The states are those of the policy's
own deterministic episode from ``--seed`` on its training env kwargs (``--steps`` of them, fewer if
it ends), so every policy is measured where it goes. 0 for a policy that is its own mirror image.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch as th

import wheelleg  # noqa: F401 - registers the ids
from wheelleg.training.caps import TorchMirror, symmetry_loss
from wheelleg.training.evaluate import load_policy
from wheelleg.training.validation import int_flag, seed_flag


def asymmetry(policy_dir: str, steps: int, seed: int) -> tuple[float, np.ndarray]:
    """(mean distance to the mirror image, the policy's std per action entry)."""
    policy, venv, _, _ = load_policy(policy_dir, {})
    mirror = venv.get_attr("mirror")[0]
    if mirror is None:
        raise SystemExit(f"{policy_dir}: its task defines no mirror")
    venv.seed(seed)
    obs, states = venv.reset(), []
    for _ in range(steps):
        states.append(obs[0].copy())
        obs, _, done, _ = venv.step(policy.predict(obs, deterministic=True)[0])
        if done[0]:
            break
    stats = None
    if getattr(venv, "norm_obs", False):
        stats = (venv.obs_rms.mean, venv.obs_rms.var, venv.epsilon, venv.clip_obs)
    tm = TorchMirror(mirror, stats)
    with th.no_grad():
        gap = float(symmetry_loss(lambda s: policy.get_distribution(s).distribution.mean,
                                  th.as_tensor(np.array(states), dtype=th.float32), tm))
    venv.close()
    return gap, np.exp(policy.log_std.detach().numpy())


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+", help="policy folders or checkpoints")
    parser.add_argument("--steps", type=int_flag(1), default=300)
    parser.add_argument("--seed", type=seed_flag, default=5)
    args = parser.parse_args(argv)
    for p in args.policies:
        gap, std = asymmetry(p, args.steps, args.seed)
        print(f"{p}: asymmetry {gap:.3f}; std per entry " + " ".join(f"{x:.3f}" for x in std))


if __name__ == "__main__":
    main()
