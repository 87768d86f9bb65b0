"""Domain randomisation: a robot and a world drawn per episode, from the episode's seed.

``WheelLegEnv(randomize=True)`` (or a dict of :class:`Randomization` fields to change) draws, at
every reset and from the env's own ``np_random`` (so a seeded episode stays reproducible):

=========================  ====================================================================
what                       how
=========================  ====================================================================
tyre/ground friction       U(0.4, 1.25), the tyres and the ground alike (MuJoCo takes the larger)
trunk payload              U(-1, +3) kg, a point mass at a centre-of-mass offset of ±0.03 m per axis
link masses                every leg body's mass and inertia × U(0.9, 1.1), per body
motor strength             every motor's force envelope × U(0.9, 1.1), per motor
action latency             U(0, 20) ms, at physics-substep resolution: each command arrives that
                           many substeps late (up to one control period), its set-point ramps
                           and wheel speeds act that much later (the last ones run on till then)
trunk pushes               a horizontal velocity kick of up to 0.5 m/s every U(4, 8) s
observation noise          Gaussian, per channel (:data:`OBSERVATION_NOISE`, in the units of the
                           observation), times ``noise_scale``
=========================  ====================================================================

The nominal model is restored before each draw, so draws do not accumulate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

OBSERVATION_NOISE: Mapping[str, float] = MappingProxyType({
    "gravity": 0.05, "angular_velocity": 0.2, "linear_velocity": 0.1, "attitude": 0.01, "attitude_rate": 1.5,
    "wheel_speed": 1.5, "effort": 0.05, "previous_action": 0.0, "terrain": 0.02,
    # the tasks' parts: commands are exact, a height scan is noisy as the wheels' terrain is
    "command": 0.0, "height_scan": 0.02,
})
"""Standard deviation of the observation noise per named block of the observation (the base
observation's :data:`~wheelleg.envs.robot.sensing.OBSERVATION_LAYOUT`, then the tasks' parts), in its units
(legged_gym's scales: gyro 0.2 rad/s, gravity 0.05, joint angles 0.01 rad, joint rates 1.5 rad/s,
linear velocity 0.1 m/s, heights 0.02 m; wheel speeds as joint rates, efforts 5 % of the peak;
the previous action is the policy's own and carries none)."""


def _range(name: str, value, low_bound: float = -math.inf) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise TypeError(f"randomize {name!r} must be a (low, high) pair of numbers, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi or lo < low_bound:
        raise ValueError(f"randomize {name!r} must be a finite (low, high) with {low_bound} <= low <= high, "
                         f"got {value!r}")
    return lo, hi


def noise_std(layout: Mapping[str, slice], size: int) -> np.ndarray:
    """The standard deviation (size,) of the observation noise per entry at ``noise_scale`` 1:
    :data:`OBSERVATION_NOISE` for each named block of ``layout`` (an env's ``observation_layout``)."""
    sigma = np.zeros(size)
    for name, sl in layout.items():
        sigma[sl] = OBSERVATION_NOISE[name]
    return sigma


@dataclass(frozen=True)
class Randomization:
    """What is drawn per episode (see the module docstring); every range is (low, high)."""

    friction: tuple[float, float] = (0.4, 1.25)
    """Sliding friction of tyres and ground."""
    payload_kg: tuple[float, float] = (-1.0, 3.0)
    """Mass added to the trunk, kg (negative: a lighter trunk)."""
    payload_offset_m: float = 0.03
    """Largest centre-of-mass offset of the payload along each trunk axis, m."""
    link_mass_scale: tuple[float, float] = (0.9, 1.1)
    """Factor on each leg body's mass and inertia."""
    motor_strength: tuple[float, float] = (0.9, 1.1)
    """Factor on each motor's force envelope."""
    latency_s: tuple[float, float] = (0.0, 0.02)
    """Action latency, s (rounded down to whole physics substeps, at most one control period)."""
    push_speed_m_s: float = 0.5
    """Largest horizontal speed of a push, m/s."""
    push_interval_s: tuple[float, float] = (4.0, 8.0)
    """Time between pushes, s."""
    noise_scale: float = 1.0
    """Factor on :data:`OBSERVATION_NOISE` (0: no noise)."""

    def __post_init__(self):
        for name, low in (("friction", 1e-3), ("payload_kg", -math.inf), ("link_mass_scale", 1e-3),
                          ("motor_strength", 1e-3), ("latency_s", 0.0), ("push_interval_s", 1e-3)):
            object.__setattr__(self, name, _range(name, getattr(self, name), low))
        for name in ("payload_offset_m", "push_speed_m_s", "noise_scale"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
                raise ValueError(f"randomize {name!r} must be a finite number >= 0, got {v!r}")

    @classmethod
    def from_option(cls, option: bool | Mapping[str, Any] | "Randomization" | None) -> "Randomization | None":
        """``None``/``False``: off; ``True``: the defaults; a dict: the defaults with these fields changed."""
        if option is None or option is False:
            return None
        if option is True:
            return cls()
        if isinstance(option, cls):
            return option
        if not isinstance(option, Mapping):
            raise TypeError(f"randomize must be a bool or a dict of {[f.name for f in fields(cls)]}, got {option!r}")
        unknown = sorted(set(option) - {f.name for f in fields(cls)})
        if unknown:
            raise ValueError(f"unknown randomize key(s) {unknown}; known: {[f.name for f in fields(cls)]}")
        return cls(**option)


@dataclass
class Draw:
    """One episode's draw."""

    friction: float
    payload_kg: float
    payload_offset: np.ndarray
    link_scale: np.ndarray
    motor_strength: np.ndarray
    latency_substeps: int
    next_push_s: float
    push_log: list = field(default_factory=list)


class Randomizer:
    """Draws and applies :class:`Randomization` on one robot (a RobotModel, its LegCommander)."""

    def __init__(self, config: Randomization, robot, commander, frame_skip: int):
        self.config, self.robot, self.commander, self.frame_skip = config, robot, commander, frame_skip
        m = robot.model
        self._leg_bodies = np.array([b for b in range(m.nbody) if m.body_rootid[b] == robot.trunk_body
                                     and b != robot.trunk_body])
        self._nominal = {name: getattr(m, name).copy() for name in ("body_mass", "body_inertia", "body_ipos",
                                                                       "geom_friction")}
        self._strength0 = commander.motors.table["strength"].copy()
        self.draw: Draw | None = None

    def restore(self) -> None:
        m = self.robot.model
        for name, value in self._nominal.items():
            getattr(m, name)[:] = value
        self.commander.motors.table["strength"] = self._strength0

    def sample(self, rng: np.random.Generator) -> Draw:
        """Draw an episode from ``rng``, apply it to the model and the motors, and return it."""
        c, m, trunk = self.config, self.robot.model, self.robot.trunk_body
        self.restore()
        u = lambda r, size=None: rng.uniform(r[0], r[1], size)  # noqa: E731
        d = Draw(friction=float(u(c.friction)), payload_kg=float(u(c.payload_kg)),
                 payload_offset=rng.uniform(-c.payload_offset_m, c.payload_offset_m, 3),
                 link_scale=u(c.link_mass_scale, len(self._leg_bodies)),
                 motor_strength=u(c.motor_strength, len(self._strength0)),
                 latency_substeps=min(int(u(c.latency_s) / m.opt.timestep), self.frame_skip),
                 next_push_s=float(u(c.push_interval_s)))
        m.geom_friction[:, 0] = d.friction
        # the payload as a point mass at the offset: the trunk's mass, centre of mass and inertia
        m0, com0 = self._nominal["body_mass"][trunk], self._nominal["body_ipos"][trunk]
        mass = max(m0 + d.payload_kg, 0.2 * m0)
        dm = mass - m0
        com = (m0 * com0 + dm * (com0 + d.payload_offset)) / mass
        r0, r1 = com0 - com, com0 + d.payload_offset - com
        shift = lambda r: np.array([r[1] ** 2 + r[2] ** 2, r[0] ** 2 + r[2] ** 2, r[0] ** 2 + r[1] ** 2])  # noqa: E731
        m.body_mass[trunk] = mass
        m.body_ipos[trunk] = com
        m.body_inertia[trunk] = np.maximum(self._nominal["body_inertia"][trunk] + m0 * shift(r0) + dm * shift(r1),
                                           1e-6)
        m.body_mass[self._leg_bodies] *= d.link_scale
        m.body_inertia[self._leg_bodies] *= d.link_scale[:, None]
        self.commander.motors.table["strength"] = self._strength0 * d.motor_strength
        self.draw = d
        return d

    def push(self, data, rng: np.random.Generator) -> bool:
        """Kick the trunk if its push is due (``data.time``); True if it was kicked."""
        d, c = self.draw, self.config
        if d is None or data.time < d.next_push_s or c.push_speed_m_s <= 0:
            return False
        angle = rng.uniform(0, 2 * math.pi)
        speed = rng.uniform(0, c.push_speed_m_s)
        data.qvel[0] += speed * math.cos(angle)
        data.qvel[1] += speed * math.sin(angle)
        d.push_log.append((float(data.time), speed, angle))
        d.next_push_s = float(data.time + rng.uniform(*c.push_interval_s))
        return True

    def noise(self, layout: Mapping[str, slice], size: int, rng: np.random.Generator) -> np.ndarray:
        """Observation noise for each named block of ``layout`` (the env's ``observation_layout``),
        by :data:`OBSERVATION_NOISE`: one standard normal draw per entry, scaled (a call per block
        cost 65 µs a step, as much as the leg command)."""
        key = (size, tuple((name, sl.start, sl.stop) for name, sl in layout.items()))
        if getattr(self, "_sigma_key", None) != key:
            self._sigma_key, self._sigma = key, noise_std(layout, size) * self.config.noise_scale
        return rng.standard_normal(size) * self._sigma
