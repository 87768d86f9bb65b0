"""CAPS for the RLlib trainer: PPO's torch Learner with the losses of :mod:`wheelleg.training.caps`.

Imported by :mod:`wheelleg.training.rllib` only when a config's ``caps`` section is set (it needs
Ray). The losses are those of :func:`wheelleg.training.caps.caps_terms`, the SB3 trainer's, added
to each minibatch's PPO loss. Their state pairs (s_t, s_{t+1}) are the minibatch's own rows with
the next observation of each step (``NEXT_OBS``, from
:data:`learner_connector`), in the units the policy sees (after the ``MeanStdFilter``). The rows
RLlib adds to bootstrap a cut episode (``LOSS_MASK`` false) are left out. The class lives at module
level because RLlib pickles the learner class into its checkpoints.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.connectors.learner.add_next_observations_from_episodes_to_train_batch import (
    AddNextObservationsFromEpisodesToTrainBatch,
)
from ray.rllib.core.columns import Columns

from wheelleg.training.caps import DEFAULTS, caps_terms


def learner_connector(observation_space=None, action_space=None):
    """The learner connector piece that puts each step's next observation in the train batch."""
    return AddNextObservationsFromEpisodesToTrainBatch()


class CapsPPOTorchLearner(PPOTorchLearner):
    """PPO's loss plus ``caps_scale`` · (λ_T L_T + λ_S L_S + λ_B L_B). Set :attr:`caps` (the
    config's section), :attr:`caps_scale` and :attr:`caps_bound_on` (the cost curriculum's, per
    iteration) on the learner; logs ``caps_temporal``, ``caps_spatial`` and ``caps_bound``."""

    caps: dict[str, Any] = {}
    caps_scale: float = 1.0
    caps_bound_on: bool = True

    def weights(self) -> dict[str, float]:
        w = {**DEFAULTS, **{k: v for k, v in self.caps.items() if k in DEFAULTS}}
        if not self.caps_bound_on:
            w["bound"] = 0.0
        return w

    def compute_loss_for_module(self, *, module_id, config, batch, fwd_out):
        loss = super().compute_loss_for_module(module_id=module_id, config=config, batch=batch, fwd_out=fwd_out)
        w = self.weights()
        if not self.caps or not self.caps_scale or not (w["temporal"] or w["spatial"] or w["bound"]):
            return loss
        module = self.module[module_id].unwrapped()
        n = fwd_out[Columns.ACTION_DIST_INPUTS].shape[-1] // 2  # (means, log stds)

        def mean_action(obs):
            return module.forward_train({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS][..., :n]

        s, s_next = batch[Columns.OBS], batch[Columns.NEXT_OBS]
        if Columns.LOSS_MASK in batch:
            keep = batch[Columns.LOSS_MASK]
            s, s_next = s[keep], s_next[keep]
        terms = caps_terms(mean_action, s, s_next, w["temporal"], w["spatial"], w["sigma"], w["bound"], w["bound_at"],
                           self.caps_scale)
        self.metrics.log_dict({"caps_temporal": terms.temporal, "caps_spatial": terms.spatial,
                               "caps_bound": terms.bound}, key=module_id, window=1)
        return loss + terms.total
