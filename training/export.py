"""Export a saved policy for deployment: one ``torch.export`` program, normalisation included.

    python -m wheelleg.training.export POLICY_DIR [--out POLICY_DIR/policy.pt2]

The program maps a raw observation batch (float32, shape (N, obs_dim)) to the deterministic
action batch (N, 10) in [-1, 1]: VecNormalize's observation statistics and clipping, the PPO
actor's MLP, the mean action, and the clip to the action space, exactly what
``policy.predict(normalize_obs(obs), deterministic=True)`` returns. The policy is read as
:mod:`wheelleg.training.evaluate` reads it (no pickle unless ``--trust-pickle``; a folder whose
normalisation statistics are missing is refused, not exported without them). Load it with
``torch.export.load(path).module()``; it needs torch only, not wheelleg or Stable-Baselines3.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch


class DeployedPolicy(torch.nn.Module):
    """Observation normalisation + SB3 PPO actor (mean action) + clip to [low, high]."""

    def __init__(self, policy, norm):
        super().__init__()
        self.features = policy.features_extractor
        self.mlp = policy.mlp_extractor.policy_net
        self.action_net = policy.action_net
        dim = policy.observation_space.shape[0]
        mean = np.zeros(dim) if norm is None else norm.obs_rms.mean
        var = np.ones(dim) if norm is None else norm.obs_rms.var
        eps = 1e-8 if norm is None else norm.epsilon
        clip = np.inf if norm is None else norm.clip_obs
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("inv_std", torch.as_tensor(1.0 / np.sqrt(var + eps), dtype=torch.float32))
        self.clip_obs = float(clip)
        self.register_buffer("low", torch.as_tensor(policy.action_space.low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(policy.action_space.high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = torch.clamp((obs - self.mean) * self.inv_std, -self.clip_obs, self.clip_obs)
        action = self.action_net(self.mlp(self.features(x)))
        return torch.maximum(torch.minimum(action, self.high), self.low)


def export_policy(policy_dir, out=None, trust_pickle: bool = False) -> Path:
    """Write the ``.pt2`` of ``policy_dir`` (loaded as by evaluate: a folder that should have
    normalisation statistics and lacks them is refused, SB3 pickle files need ``trust_pickle``)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from wheelleg.training.evaluate import load_policy

    policy, venv, config, _ = load_policy(policy_dir, trust_pickle=trust_pickle)
    venv.close()
    norm = venv if isinstance(venv, VecNormalize) else None
    module = DeployedPolicy(policy, norm).eval()
    # an example batch of 2: torch specialises the sizes 0 and 1
    example = torch.zeros((2, policy.observation_space.shape[0]), dtype=torch.float32)
    batch = torch.export.Dim("batch", min=1, max=4096)
    program = torch.export.export(module, (example,), dynamic_shapes={"obs": {0: batch}})
    out = Path(out or Path(policy_dir) / "policy.pt2")
    torch.export.save(program, out)
    return out


def main(argv=None) -> None:
    from wheelleg.training.run_folder import USER_ERRORS
    from wheelleg.training.validation import output_file

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir")
    parser.add_argument("--out", type=output_file, help="output .pt2 file (default POLICY_DIR/policy.pt2)")
    parser.add_argument("--trust-pickle", action="store_true",
                        help="allow SB3 model.zip/vecnormalize.pkl (unpickling runs code they carry)")
    args = parser.parse_args(argv)
    if args.out and not args.out.endswith(".pt2"):
        parser.error(f"argument --out: must end in .pt2, got {args.out!r}")
    try:
        print(f"wrote {export_policy(args.policy_dir, args.out, args.trust_pickle)}")
    except USER_ERRORS as exc:
        parser.error(str(exc))


if __name__ == "__main__":
    main(sys.argv[1:])
