"""The curricula both trainers (SB3's and RLlib's) apply, each once: StepClimb's step-height rule,
the cost ramp, and what an env-side curriculum (Traverse's ``terrain_level``) logs and restores.

The config's ``curriculum`` section (``success_threshold``, ``window`` episodes, ``increment`` m,
``max_height`` m) raises the upper bound of ``env_kwargs.step_height_range`` by ``increment``
whenever the success rate of the last ``window`` episodes, all played since the last promotion, is
at least ``success_threshold``, up to ``max_height``. The trainer owns the episode outcomes (SB3's
``ep_success_buffer``, RLlib's per-iteration means) and the envs (``set_step_height_range``); this
class owns the decision and the range, which the checkpoints save.
"""

from __future__ import annotations

from typing import Any


class StepHeightCurriculum:
    """The range and the promotion rule. ``spec`` None (or no start range): never promotes."""

    def __init__(self, spec: dict[str, Any] | None, start_range):
        self.spec = spec or None
        self.range = [float(v) for v in start_range] if start_range and self.spec else None

    @property
    def active(self) -> bool:
        return self.range is not None

    @property
    def window(self) -> int:
        """Episodes the rule judges at once (0 when inactive)."""
        return int(self.spec["window"]) if self.active else 0

    def state(self) -> dict[str, Any]:
        return {"step_height_range": self.range}

    def restore(self, state: dict[str, Any] | None) -> None:
        """Take the range of a checkpoint's :meth:`state` (ignored when absent or inactive)."""
        saved = (state or {}).get("step_height_range")
        if self.active and saved:
            self.range = [float(v) for v in saved]

    def promote(self, success_rate: float | None, episodes: int) -> bool:
        """Raise the upper bound if ``episodes`` (ended since the last promotion, at most the window
        counted) reached the window with ``success_rate`` at the threshold; whether it did. The
        caller then sends :attr:`range` to its envs and forgets the judged outcomes, so that the
        next promotion is judged at the new height only."""
        if not self.active or success_rate is None or episodes < self.window:
            return False
        s = self.spec
        if success_rate < s["success_threshold"] or self.range[1] >= s["max_height"]:
            return False
        self.range[1] = round(min(self.range[1] + s["increment"], s["max_height"]), 4)
        return True


def cost_ramp(spec: dict[str, Any] | None, steps: int) -> tuple[float, tuple[str, ...]] | None:
    """The cost curriculum (the config's ``regularisation_ramp``) at ``steps`` environment steps:
    (the factor on the regularisation terms, the terms still held at 0), or None without one.

    The factor rises linearly from ``start`` to 1 at ``steps``; a term named in ``after`` (term ->
    environment steps) is held at 0 until then, a charge for once the skill is learned. A function
    of the step count alone, so a resumed run picks it up where it was."""
    if not spec:
        return None
    scale = spec["start"] + (1.0 - spec["start"]) * min(steps / spec["steps"], 1.0)
    return scale, tuple(sorted(term for term, at in (spec.get("after") or {}).items() if steps < at))


def level_means(state: dict[str, list]) -> dict[str, float]:
    """What a trainer logs of an env-side curriculum: ``{"curriculum/<name>_mean": mean}`` over the
    envs of ``state`` (``{name: [value of env 0, 1, ...]}``) whose value is known (not None)."""
    means = {}
    for name, values in state.items():
        known = [float(v) for v in values if v is not None]
        if known:
            means[f"curriculum/{name}_mean"] = sum(known) / len(known)
    return means


def saved_value(values: list, k: int):
    """The saved value env ``k`` of a resumed run takes: entry k, modulo the list's length when the
    run has more envs than the one that saved it (None: leave that env as it is)."""
    return values[k % len(values)] if values else None


def _stages(schedule: dict | None) -> list[tuple[int, dict]]:
    """An ``env_schedule``'s (environment steps, env kwargs) in order (keys read as ints: a
    policy folder's config.yml is read unvalidated)."""
    return sorted(((int(at), settings) for at, settings in (schedule or {}).items()), key=lambda stage: stage[0])


def schedule_due(schedule: dict[int, dict] | None, steps: int, applied: set[int]) -> list[tuple[int, dict]]:
    """The config's ``env_schedule`` stages (environment steps -> env kwargs) due at ``steps`` and
    not yet in ``applied``, in order. A function of the step count, so a resumed run, whose envs
    start from ``env_kwargs`` again, applies every stage it has passed."""
    return [(at, settings) for at, settings in _stages(schedule) if at <= steps and at not in applied]


def final_env_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` with every ``env_schedule`` stage over it (``reward_weights`` merged by term):
    the environment a trained policy ended its training on, which ``evaluate`` measures."""
    kwargs = dict(config.get("env_kwargs") or {})
    for _, settings in _stages(config.get("env_schedule")):
        for key, value in settings.items():
            if key == "reward_weights":
                kwargs[key] = {**(kwargs.get(key) or {}), **value}
            else:
                kwargs[key] = value
    return kwargs
