"""Reward-term plumbing shared by the tasks: weights by term name, per-second terms, removed kwargs.

A task's reward is ``sum(weight[name] * value)`` over its terms, a term being a method
``_reward_<name>(self) -> float`` that returns the raw quantity (a penalty returns a positive
cost: the sign is the weight's). A term marked :func:`per_second` is a rate and is paid
``weight * value * dt`` per control step, so its weight does not depend on the control period.
The default weights are the class attribute ``default_reward_weights``; the constructor kwarg
``reward_weights`` overrides some of them by name (:func:`merge_weights`).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from wheelleg.envs.robot.params import check_real, check_type

REMOVED_KWARGS = {
    # 0.2 kwarg: (term, sign of the 0.3 weight for the same reward)
    "progress_weight": ("progress", 1.0),
    "climb_weight": ("climb", 1.0),
    "success_reward": ("success", 1.0),
    "fall_penalty": ("fall", -1.0),
    "effort_weight": ("effort", -1.0),
    "action_rate_weight": ("action_rate", -1.0),
    "turn_weight": ("turn", 1.0),
    "drift_weight": ("drift", -1.0),
}
"""The per-term kwargs of wheelleg 0.2, removed in 0.3 (use ``reward_weights``)."""


def per_second(term: Callable[[Any], float]) -> Callable[[Any], float]:
    """Mark a ``_reward_<name>`` method as a rate: the step pays ``weight * value * dt``."""
    term.per_second = True
    return term


def merge_weights(defaults: Mapping[str, float], given: Mapping[str, float] | None) -> dict[str, float]:
    """``defaults`` with the entries of ``given`` over them (in the order of ``defaults``).

    Raises ``ValueError`` on a name that is not a term of ``defaults`` or on a non-finite weight,
    ``TypeError`` if ``given`` is not a mapping or a weight not a number."""
    weights = dict(defaults)
    for name, weight in check_type("reward_weights", {} if given is None else given, Mapping).items():
        if name not in weights:
            raise ValueError(f"reward_weights: unknown reward term {name!r}; known terms: {sorted(weights)}")
        weights[name] = check_real(f"reward_weights[{name!r}]", weight)
    return weights


def reject_removed_kwargs(cls_name: str, kwargs: Mapping[str, Any]) -> None:
    """Raise ``TypeError`` on any of ``kwargs``: a removed 0.2 reward kwarg says what replaces it."""
    for key, value in kwargs.items():
        if key in REMOVED_KWARGS:
            term, sign = REMOVED_KWARGS[key]
            hint = f"{sign * float(value)!r}" if isinstance(value, (int, float)) else "..."
            raise TypeError(f"{cls_name}: {key}= was removed in wheelleg 0.3, use reward_weights={{{term!r}: {hint}}} "
                            "(one dict of signed weights: penalties have negative weights)")
        raise TypeError(f"{cls_name}.__init__() got an unexpected keyword argument {key!r}")


def term_table(cls: type, weights: Mapping[str, float]) -> tuple[tuple[str, float, Callable, bool], ...]:
    """(info key, weight, unbound ``_reward_<name>``, per second) of every term with a nonzero weight.

    Checks that the weights and the ``_reward_*`` methods of ``cls`` name the same terms."""
    methods = {n[len("_reward_"):] for n in dir(cls) if n.startswith("_reward_") and callable(getattr(cls, n))}
    if methods != set(weights):
        raise TypeError(f"{cls.__name__}: reward terms {sorted(methods)} and default weights {sorted(weights)} differ")
    table = []
    for name, weight in weights.items():
        if weight != 0.0:
            term = getattr(cls, f"_reward_{name}")
            table.append((f"reward_{name}", weight, term, getattr(term, "per_second", False)))
    return tuple(table)
