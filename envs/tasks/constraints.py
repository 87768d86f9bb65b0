"""Constraints as terminations (Chane-Sane et al. 2024, "CaT"): a motion limit the policy must keep,
enforced by ending the episode at random, more likely the further past its limit the robot is.

Why not a charge: the bars on the trunk rate and the wheel impacts are peaks, a few steps of an
episode, and a per-second charge on them is a small share of the return whatever its weight;
charged heavily from the start it taught StepClimb to stand still, charged late it undid the climb
(``training/configs/step_climb.yml``). A termination costs the episode's future instead (here the
success bonus), so it weighs what the violation puts at stake, and its probability, not a reward
scale, sets how hard the limit is. The env's ``constraint`` reward term adds a fixed price (so
that ending the episode is no way out of its charges); ``early_end``, a fall's price per second cut
off, does not apply.

Each constraint reads one measure of the step (:data:`MEASURES`) and is a mapping
``{"limit": L, "span": S, "p_max": P}``: the step ends the episode with probability
``P * clip((measure - L) / S, 0, 1)``, scaled by the env's regularisation scale (the cost
curriculum ramps it in with the charges); over several constraints the largest probability counts
(CaT's rule). The draws come from a generator seeded from the episode's seed, so an episode is
reproducible; with no constraints nothing is drawn and the env's other draws are as without them.
Constraints shape training only: evaluation turns them off (``training.evaluate``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

MEASURES = {
    "roll_pitch_rate": "the trunk's roll-pitch angular speed sqrt(wx² + wy²), rad/s (the bar "
                       "peak_roll_pitch_rate's measure)",
    "wheel_force": "the largest wheel normal force over the robot's weight (peak_wheel_force_weights')",
    "motor_load": "the largest leg-motor load over the control step, 1 at the envelope "
                  "(effort_at_limit_frac counts the steps at >= 0.98)",
}
"""Constraint name -> the step's measure it limits."""


@dataclass(frozen=True)
class Constraint:
    """One limit: the episode ends with probability ``p_max * clip((measure - limit) / span, 0, 1)``."""

    limit: float
    """Where the termination probability starts to rise, in the measure's unit."""
    span: float
    """How far past ``limit`` it reaches ``p_max``, in the measure's unit. [> 0]"""
    p_max: float
    """The largest termination probability per control step. [0, 1]"""

    def probability(self, measure: float) -> float:
        excess = (measure - self.limit) / self.span
        return self.p_max * min(max(excess, 0.0), 1.0)


def parse_constraints(option: Mapping[str, Any] | None) -> dict[str, Constraint]:
    """The ``constraints`` kwarg -> name -> :class:`Constraint` (None or empty: none). Raises
    ``ValueError`` naming the bad entry: an unknown name, a missing or unknown field, a non-finite
    value, ``span`` <= 0 or ``p_max`` outside [0, 1]."""
    if option is None:
        return {}
    if not isinstance(option, Mapping):
        raise TypeError(f"constraints must be a mapping of name -> {{limit, span, p_max}}, got {option!r}")
    out = {}
    for name, spec in option.items():
        if name not in MEASURES:
            raise ValueError(f"constraints: unknown constraint {name!r}; known: {sorted(MEASURES)}")
        if not isinstance(spec, Mapping) or set(spec) != {"limit", "span", "p_max"}:
            raise ValueError(f"constraints[{name!r}] must be a mapping with exactly limit, span and p_max, got {spec!r}")
        values = {}
        for field, value in spec.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"constraints[{name!r}][{field!r}] must be a finite number, got {value!r}")
            values[field] = float(value)
        if values["span"] <= 0.0:
            raise ValueError(f"constraints[{name!r}]['span'] must be > 0, got {values['span']}")
        if not 0.0 <= values["p_max"] <= 1.0:
            raise ValueError(f"constraints[{name!r}]['p_max'] must be in [0, 1], got {values['p_max']}")
        out[name] = Constraint(**values)
    return out


def termination_probability(constraints: Mapping[str, Constraint], measures: Mapping[str, float],
                            scale: float = 1.0) -> tuple[float, str]:
    """(probability, name of the constraint that sets it; "" if none is violated) for one step's
    ``measures`` (name -> value): the largest of the constraints' probabilities, times ``scale``."""
    best, which = 0.0, ""
    for name, c in constraints.items():
        p = c.probability(measures[name])
        if p > best:
            best, which = p, name
    return best * scale, which
