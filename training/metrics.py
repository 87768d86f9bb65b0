"""Motion-quality metrics of an episode: is it a motion a real robot could make, and at what cost?

One pure function per metric, on the episode's per-step arrays (rows = control steps), and
:class:`MotionMetrics`, which gathers an episode step by step from the actions and ``info`` dicts
and returns every metric (:data:`METRIC_KEYS`) in one dict. ``training.evaluate`` reports them per
episode and as the mean over episodes; ``training.capability`` per step height.

The ``info`` keys read (each step's, the environment's motor model): ``motor_load`` (10,)
(|force| over the force available at the motor's speed and temperature, the largest over the
step's substeps), ``motor_power_mech`` (10,) W and ``motor_power_elec`` (10,) W (means over the
step), ``motor_temperature`` (10,) °C, ``wheel_normal_force`` (4,) N (the largest over the step's substeps), ``trunk_angular_velocity``
(3,) rad/s (trunk frame), ``x_position`` m; motors in the order 4 lift screws (fl, fr, rl, rr),
4 RUPU drives (fl..rr), front and rear differential. A metric whose ``info`` key is missing from
any step of the episode (an environment without the motor model) is ``None``, never a guess.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from wheelleg.envs.robot.motors import AT_LIMIT, LEG_MOTORS

SATURATED = 0.99
"""An action entry with |a| at or above this counts as saturated."""
HF_CUTOFF_HZ = 5.0
"""Frequencies strictly above this are "high" in :func:`action_hf_share`."""
CONSTANT_RMS = 1e-9
"""An action whose RMS deviation from its mean is below this is constant in :func:`action_hf_share`."""
MIN_TRANSPORT_DISTANCE_M = 0.01
"""Below this forward distance the cost of transport is ``None`` (it would divide by ~0)."""

METRIC_KEYS = ("effort_at_limit_frac", "action_saturation_frac", "action_change_mean", "action_hf_share",
               "peak_wheel_force_weights", "peak_roll_pitch_rate", "mech_work_j", "elec_energy_j",
               "cost_of_transport", "max_motor_temperature_c")
"""Every key of :meth:`MotionMetrics.result`, in the order the tables print them."""

INFO_KEYS = ("motor_load", "motor_power_mech", "motor_power_elec", "motor_temperature", "wheel_normal_force",
             "trunk_angular_velocity")
"""The per-step ``info`` arrays that :class:`MotionMetrics` gathers."""


def effort_at_limit_frac(motor_load: np.ndarray) -> float:
    """Share (0..1) of control steps in which any leg motor (the first :data:`LEG_MOTORS` columns of
    ``motor_load``, (T, 10), dimensionless) is at >= :data:`AT_LIMIT` of its available force."""
    load = np.asarray(motor_load, dtype=float)[:, :LEG_MOTORS]
    return float(np.mean(np.any(load >= AT_LIMIT, axis=1)))


def action_saturation_frac(actions: np.ndarray) -> float:
    """Share (0..1) of the action entries, (T, 10) over all steps, with |a| >= :data:`SATURATED`,
    the action taken after clipping to [-1, 1] (as the environment does)."""
    a = np.clip(np.asarray(actions, dtype=float), -1.0, 1.0)
    return float(np.mean(np.abs(a) >= SATURATED))


def action_change_mean(actions: np.ndarray) -> float | None:
    """Mean |a_t - a_{t-1}| over the entries and the steps t >= 1 of the episode (action units per
    control step, after clipping); ``None`` for an episode of fewer than 2 steps."""
    a = np.clip(np.asarray(actions, dtype=float), -1.0, 1.0)
    if len(a) < 2:
        return None
    return float(np.mean(np.abs(np.diff(a, axis=0))))


def action_hf_share(actions: np.ndarray, dt: float, cutoff_hz: float = HF_CUTOFF_HZ) -> float:
    """Share (0..1) of the action's power above ``cutoff_hz`` (5 Hz).

    Per action entry, the discrete Fourier transform of ``a - mean(a)`` over the episode (the
    clipped actions (T, 10), sampled every ``dt`` s, i.e. at the control rate 1/dt = 50 Hz; no
    window); the power of a bin is |X_k|², over the whole two-sided spectrum (Parseval: the total is
    T · Σ (a - mean)²). The share is Σ over entries of the power at frequencies strictly above
    ``cutoff_hz`` over Σ over entries of the total power, 0 if the total is 0 (a constant action:
    an RMS of ``a - mean`` below :data:`CONSTANT_RMS`, so that round-off is no spectrum).
    The bin at exactly ``cutoff_hz`` (present when T·dt·cutoff_hz is an integer) counts as low.
    A sine on a whole number of periods gives 1 above the cutoff and 0 below it; off the bins,
    leakage spreads it a little.
    """
    a = np.clip(np.asarray(actions, dtype=float), -1.0, 1.0)
    a = a - a.mean(axis=0)
    if np.sum(a * a) <= CONSTANT_RMS ** 2 * a.size:  # a constant action, up to round-off
        return 0.0
    power = np.abs(np.fft.fft(a, axis=0)) ** 2
    freq = np.abs(np.fft.fftfreq(len(a), d=dt))
    return float(power[freq > cutoff_hz * (1 + 1e-9)].sum() / power.sum())


def peak_wheel_force_weights(wheel_normal_force: np.ndarray, robot_weight_n: float) -> float:
    """The largest wheel-ground normal force of the episode (any wheel, (T, 4) N) over the robot's
    weight (N): dimensionless, 0.25 for a robot standing evenly on four wheels."""
    return float(np.max(wheel_normal_force) / robot_weight_n)


def peak_roll_pitch_rate(trunk_angular_velocity: np.ndarray) -> float:
    """The largest trunk roll/pitch angular speed of the episode, rad/s: the max over steps of
    sqrt(wx² + wy²) of the trunk-frame angular velocity (T, 3) (the yaw rate wz is left out)."""
    w = np.asarray(trunk_angular_velocity, dtype=float)
    return float(np.max(np.hypot(w[:, 0], w[:, 1])))


def mech_work_j(motor_power_mech: np.ndarray, dt: float) -> float:
    """Positive mechanical work of all motors, J: Σ_t Σ_motors max(P_mech, 0) · dt, with P_mech (T, 10)
    W the step means of force × velocity (braking, P < 0, is not subtracted)."""
    return float(np.sum(np.maximum(np.asarray(motor_power_mech, dtype=float), 0.0)) * dt)


def elec_energy_j(motor_power_elec: np.ndarray, dt: float) -> float:
    """Electrical energy drawn from the battery, J: Σ_t Σ_motors P_elec · dt, P_elec (T, 10) W >= 0
    (the environment returns no regenerated power to the battery)."""
    return float(np.sum(np.asarray(motor_power_elec, dtype=float)) * dt)


def cost_of_transport(elec_energy: float | None, robot_weight_n: float, distance_m: float) -> float | None:
    """Dimensionless cost of transport: ``elec_energy`` (J) / (weight (N) × forward distance (m)), the
    distance being the trunk's x displacement from the reset to the episode's end. ``None`` if the
    distance is <= :data:`MIN_TRANSPORT_DISTANCE_M` (standing still or backing off) or the energy is
    unknown."""
    if elec_energy is None or distance_m <= MIN_TRANSPORT_DISTANCE_M:
        return None
    return float(elec_energy / (robot_weight_n * distance_m))


def max_motor_temperature_c(motor_temperature: np.ndarray) -> float:
    """The highest motor winding temperature of the episode, °C: max over steps and the 10 motors."""
    return float(np.max(motor_temperature))


class MotionMetrics:
    """Gathers one episode, step by step, and returns its motion metrics (:data:`METRIC_KEYS`).

    Args:
        dt: control period, s (``env.unwrapped.dt``).
        robot_weight_n: the robot's weight, N (``env.unwrapped.robot_weight_n``).
        transport: report ``cost_of_transport`` (the task's ``TaskSpec.transport_metric``); else it
            is ``None``.

    :meth:`add` takes each step's action (what the policy sent; clipped to [-1, 1] here as the
    environment clips it) and ``info``. The cost of transport's distance runs from
    ``info["reset_x_position"]`` (the trunk x at the reset, which ``training.evaluate`` adds to each
    step's ``info``; without it, the first step's ``x_position``) to the last step's ``x_position``.
    """

    def __init__(self, dt: float, robot_weight_n: float, transport: bool = False):
        self.dt, self.robot_weight_n, self.transport = float(dt), float(robot_weight_n), transport
        self.actions: list[np.ndarray] = []
        self.values: dict[str, list[np.ndarray]] = {k: [] for k in INFO_KEYS}
        self.x_start: float | None = None
        self.x_end: float | None = None

    def add(self, action, info: Mapping[str, Any]) -> None:
        """One control step: the action sent (10,) and the ``info`` the step returned."""
        self.actions.append(np.asarray(action, dtype=float).reshape(-1))
        for key in INFO_KEYS:
            if key in info:
                self.values[key].append(np.asarray(info[key], dtype=float).reshape(-1))
        if "x_position" in info:
            if self.x_start is None:
                self.x_start = float(info.get("reset_x_position", info["x_position"]))
            self.x_end = float(info["x_position"])

    def __len__(self) -> int:
        return len(self.actions)

    def _array(self, key: str) -> np.ndarray | None:
        """The (T, n) array of an info key, ``None`` unless every step had it."""
        rows = self.values[key]
        return np.array(rows) if rows and len(rows) == len(self.actions) else None

    def result(self) -> dict[str, float | None]:
        """The metrics of the steps added so far (the keys of :data:`METRIC_KEYS`); ``None`` where the
        needed ``info`` key was missing (see the module docstring) or the metric is undefined."""
        a = np.array(self.actions)
        load, mech, elec, temp, wheel, omega = (self._array(k) for k in INFO_KEYS)
        energy = None if elec is None else elec_energy_j(elec, self.dt)
        distance = None if self.x_start is None else self.x_end - self.x_start

        def maybe(fn, arr, *args):
            return None if arr is None else fn(arr, *args)

        return {
            "effort_at_limit_frac": maybe(effort_at_limit_frac, load),
            "action_saturation_frac": action_saturation_frac(a) if len(a) else None,
            "action_change_mean": action_change_mean(a),
            "action_hf_share": action_hf_share(a, self.dt) if len(a) else None,
            "peak_wheel_force_weights": maybe(peak_wheel_force_weights, wheel, self.robot_weight_n),
            "peak_roll_pitch_rate": maybe(peak_roll_pitch_rate, omega),
            "mech_work_j": maybe(mech_work_j, mech, self.dt),
            "elec_energy_j": energy,
            "cost_of_transport": (cost_of_transport(energy, self.robot_weight_n, distance)
                                  if self.transport and distance is not None else None),
            "max_motor_temperature_c": maybe(max_motor_temperature_c, temp),
        }


def mean_ignoring_none(values) -> float | None:
    """The mean of the values that are not ``None``; ``None`` if there are none."""
    kept = [float(v) for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def reports_transport(spec) -> bool:
    """Whether a task (a ``TaskSpec``) reports the cost of transport (StepClimb does)."""
    return bool(getattr(spec, "transport_metric", spec.name == "step_climb"))


def env_constants(env) -> tuple[float, float]:
    """(control period s, robot weight N) of a Gymnasium env: ``env.unwrapped.dt`` and
    ``env.unwrapped.robot_weight_n`` (until the environment has it: total mass × |g| of its model)."""
    base = env.unwrapped
    weight = getattr(base, "robot_weight_n", None)
    if weight is None:
        import mujoco

        weight = mujoco.mj_getTotalmass(base.model) * float(np.linalg.norm(base.model.opt.gravity))
    return float(base.dt), float(weight)
