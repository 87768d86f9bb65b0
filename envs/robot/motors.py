"""Real motors: the torque–speed envelope and the winding temperature of every motor, per physics substep.

Each of the ten actuators (four ball screws, four RUPU drives, two differential carriers, in
:func:`motor_names` order) is a DC motor behind a gear (:class:`~wheelleg.envs.robot.params.MotorParams`).
At joint speed v (motor speed ω = ratio v) and winding temperature T the driver can push the
current I within

    -I_lim(T) <= I <= I_lim(T)                      (the current limit)
    -V <= R I + Kt ω <= V                            (the bus voltage)

so the joint force ``ratio · efficiency · Kt · I`` lies in ``[lo, hi]`` (:func:`force_bounds`):
the peak force up to the corner speed, then the voltage line down to zero at the no-load speed;
against the motion (braking) only the current limit binds. ``I_lim`` is the peak current up to
``derate_start`` and falls linearly to the rated current at ``max_temperature``.

The winding is one thermal mass: ``τ dT/dt = T_ambient + R_th I² R - T``, integrated exactly
over each substep for the current of that substep. Electrical power from the battery is
``F v / efficiency + I² R`` (shaft power plus copper loss), clipped at 0: regeneration is not
returned to the battery (the drivers dump it in their brake resistors), so the energy figures are
what a battery without regeneration would supply.

:class:`MotorBank` applies the envelope inside every physics substep: before each ``mj_step`` it
writes each actuator's ``[lo, hi]`` at the speed MuJoCo will compute for that substep into
``model.actuator_forcerange``, so MuJoCo clamps the servo forces to it; after it, it accounts the
substep's force and speed (temperature, energy, load). The environment's model is its own, so this
changes no other model in the process, and there is no global MuJoCo callback to share.
"""

from __future__ import annotations

import functools
import math
from collections import namedtuple

import mujoco
import numpy as np

from wheelleg.envs.compiled import entry_point, kernel

PARAM_FIELDS = ("torque_constant", "resistance", "peak_current", "rated_current", "ratio", "efficiency",
                "thermal_resistance", "thermal_time_constant", "max_temperature", "derate_start", "bus_voltage",
                "ambient_temperature")
"""The :class:`MotorParams` quantities a motor's record copies."""
MOTOR_FIELDS = PARAM_FIELDS + ("strength", "actuator", "dof0", "coef0", "dof1", "coef1")
"""Per motor: the :class:`MotorParams` quantities (:data:`PARAM_FIELDS`), a strength factor on its force envelope (1 for
the nominal motor; domain randomisation draws it), its actuator id, and its joint speed as
``coef0 qvel[dof0] + coef1 qvel[dof1]`` (MuJoCo's actuator velocity: gear × tendon or joint)."""
MOTOR_DTYPE = np.dtype([(name, np.float64) for name in MOTOR_FIELDS])

_STATE_COLUMNS = ("temperature", "lo", "hi", "speed", "work", "energy", "load", "substeps")
STATE = namedtuple("MotorStateColumn", _STATE_COLUMNS)(*range(len(_STATE_COLUMNS)))
"""Columns of the (10, len(STATE)) motor state, by name: winding temperature (°C); the force
bounds of the coming substep and the joint speed they were set for; over the current control step
the signed mechanical work (J), the electrical energy (J), the largest load (|F| over the bound in
its direction) and the substeps counted."""
READING = namedtuple("MotorReading", ("temperature", "power_mech", "power_elec", "load"))(0, 1, 2, 3)
"""The rows of :meth:`MotorBank.readings`."""


LEG_MOTORS = 8
"""The leg motors are the first 8 of the 10 (the 4 screws, then the 4 RUPU drives)."""
AT_LIMIT = 0.98
"""A motor load at or above this share of the available force counts as at the limit."""


def motor_names(leg_names) -> tuple[str, ...]:
    """The ten motors: ``<leg>_screw`` for each leg, ``<leg>_drive`` for each leg, ``front_diff``, ``rear_diff``."""
    return (*(f"{n}_screw" for n in leg_names), *(f"{n}_drive" for n in leg_names), "front_diff", "rear_diff")


@kernel
def current_limit(m, temperature):
    """The driver's current limit at a winding temperature (°C), A."""
    if temperature <= m.derate_start:
        return m.peak_current
    s = min((temperature - m.derate_start) / (m.max_temperature - m.derate_start), 1.0)
    return m.peak_current + s * (m.rated_current - m.peak_current)


@kernel
def force_bounds(m, v, temperature):
    """(lo, hi): the joint force (N or N·m) the motor can give at joint speed v and temperature (°C)."""
    i_lim = current_limit(m, temperature)
    emf = m.torque_constant * m.ratio * v
    i_hi = min(i_lim, (m.bus_voltage - emf) / m.resistance)
    i_lo = max(-i_lim, (-m.bus_voltage - emf) / m.resistance)
    k = m.ratio * m.efficiency * m.torque_constant * m.strength
    return k * i_lo, k * i_hi


@kernel
def load_of(force, lo, hi):
    """|force| over the bound on its side (1 = at the envelope; 0 for no force)."""
    if force > 0.0:
        return force / hi if hi > 0.0 else math.inf
    if force < 0.0:
        return force / lo if lo < 0.0 else math.inf
    return 0.0


@kernel
def joint_speed(m, qvel):
    """The motor's joint speed (m/s or rad/s) from ``qvel``: MuJoCo's actuator velocity."""
    return m.coef0 * qvel[int(m.dof0)] + m.coef1 * qvel[int(m.dof1)]


@kernel
def substep(motors, state, qvel, actuator_force, forcerange, dt, account, sensordata, peak_adr, peaks):
    """Around one ``mj_step``: with ``account``, charge the substep just taken (its actuator force
    and the speed its bounds were set for) and raise ``peaks`` (k,) to that substep's
    ``sensordata[peak_adr]`` where larger; then set the bounds of the next substep from ``qvel``.
    ``dt``: the substep, s."""
    if account:
        for k in range(peak_adr.shape[0]):
            peaks[k] = max(peaks[k], sensordata[peak_adr[k]])
    for i in range(motors.shape[0]):
        m = motors[i]
        row = state[i]
        a = int(m.actuator)
        if account:
            f = actuator_force[a]
            v = row[STATE.speed]  # MuJoCo's actuator velocity of that substep
            current = f / (m.ratio * m.efficiency * m.torque_constant * m.strength)
            copper = current * current * m.resistance
            target = m.ambient_temperature + m.thermal_resistance * copper
            row[STATE.temperature] = target + (row[STATE.temperature] - target) * math.exp(-dt / m.thermal_time_constant)
            row[STATE.work] += f * v * dt
            row[STATE.energy] += max(f * v / m.efficiency + copper, 0.0) * dt
            row[STATE.load] = max(row[STATE.load], load_of(f, row[STATE.lo], row[STATE.hi]))
            row[STATE.substeps] += 1.0
        v = joint_speed(m, qvel)
        lo, hi = force_bounds(m, v, row[STATE.temperature])
        row[STATE.lo], row[STATE.hi] = lo, hi
        row[STATE.speed] = v
        forcerange[a, 0], forcerange[a, 1] = lo, hi


@kernel
def _readings(state, dt, out):
    """Fill ``out`` (len(READING), motors) from the motor ``state`` (motors, len(STATE)): see
    :meth:`MotorBank.readings`; ``dt``: the physics substep, s."""
    period = state[0, STATE.substeps] * dt  # the last control period, s: its substeps accounted
    for i in range(state.shape[0]):
        row = state[i]
        out[READING.temperature, i] = row[STATE.temperature]
        out[READING.power_mech, i] = row[STATE.work] / period if period else 0.0
        out[READING.power_elec, i] = row[STATE.energy] / period if period else 0.0
        out[READING.load, i] = row[STATE.load]


@functools.lru_cache(maxsize=None)
def _readings_entry():
    """:func:`_readings` through its entry point (:func:`~wheelleg.envs.compiled.entry_point`):
    the state and ``out`` are C-contiguous float64 (motors, len(STATE)) and (len(READING), motors)
    arrays at every call. numpy's gather and division took 3.5 µs a step, 10 in a real run."""
    return entry_point(_readings, np.zeros((1, len(STATE))), 0.0, np.empty((len(READING), 1)))


def motor_table(robot) -> np.ndarray:
    """(10,) records of :data:`MOTOR_DTYPE` for a RobotModel: parameters, actuator ids and the
    speed coefficients read from the compiled model (joint transmission: gear × qvel; the fixed
    carrier tendon: gear × its coefficients × the wheel joints' qvel)."""
    m, a = robot.model, robot.params.actuators
    kinds = [a.screw_motor] * 4 + [a.drive_motor] * 4 + [a.wheel_motor] * 2
    actuators = [*robot.act_screw, *robot.act_drive, *robot.act_diff]
    table = np.zeros(len(actuators), MOTOR_DTYPE)
    for row, params, act in zip(table, kinds, actuators):
        for name in PARAM_FIELDS:
            row[name] = getattr(params, name)
        row["strength"] = 1.0
        row["actuator"] = act
        gear = m.actuator_gear[act, 0]
        if m.actuator_trntype[act] == mujoco.mjtTrn.mjTRN_JOINT:
            pairs = [(m.jnt_dofadr[m.actuator_trnid[act, 0]], gear)]
        else:  # a fixed tendon over joints
            t = m.actuator_trnid[act, 0]
            adr, num = m.tendon_adr[t], m.tendon_num[t]
            pairs = [(m.jnt_dofadr[m.wrap_objid[k]], gear * m.wrap_prm[k]) for k in range(adr, adr + num)]
        if len(pairs) > 2:
            raise ValueError(f"actuator {act}: a motor's speed may involve at most two joints, got {len(pairs)}")
        pairs = pairs + [(0, 0.0)] * (2 - len(pairs))
        (row["dof0"], row["coef0"]), (row["dof1"], row["coef1"]) = pairs
    return table


class MotorBank:
    """The ten motors of one robot and one MjData: their envelope inside every substep, their
    temperatures, and what each control step cost.

    Call :meth:`reset` after every state reset and :meth:`step` instead of ``mj_step(nstep=n)``.
    After a :meth:`step`, :meth:`power_mech`, :meth:`power_elec` and :meth:`load` describe that
    control period and :attr:`temperature` its end; :attr:`peaks` holds the largest reading of each
    of the sensors ``peak_sensors`` (their ``data.sensordata`` indices) over its substeps: the bank
    runs the substeps, so it is where a reading between two control steps can be seen (an impact
    lasts a few substeps; a reading at the control step's end misses most of them).
    """

    def __init__(self, robot, peak_sensors=()):
        self.robot, self.model = robot, robot.model
        self.names = motor_names(robot.params.LEG_NAMES)
        self.table = motor_table(robot)
        self.state = np.zeros((len(self.table), len(STATE)))
        self.peak_sensors = np.asarray(peak_sensors, dtype=np.int64)
        self.peaks = np.zeros(len(self.peak_sensors))
        """(k,) the largest reading of each of ``peak_sensors`` over the last control period's substeps."""
        self._dt = self.model.opt.timestep
        self._bound = None
        self.reset()

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_bound"] = None  # views of one MjData and a compiled entry point: a copy binds its own
        return state

    def reset(self, temperature=None) -> None:
        """Windings at ``temperature`` (°C, scalar or (10,); default each motor's ambient), the
        period's accounts and peaks cleared."""
        self.state[:] = 0.0
        self.state[:, STATE.temperature] = self.table["ambient_temperature"] if temperature is None else temperature
        self.peaks[:] = 0.0

    @property
    def temperature(self) -> np.ndarray:
        """(10,) winding temperatures, °C."""
        return self.state[:, STATE.temperature].copy()

    def step(self, data: mujoco.MjData, n_substeps: int, continue_period: bool = False) -> None:
        """Advance the physics ``n_substeps`` steps, each with the motors' envelope at that substep's
        speed. ``continue_period``: add to the accounts of the period begun by the previous call (a
        control period split in two, as action latency does) instead of starting a new one."""
        m, st, table = self.model, self.state, self.table
        self._dt = dt = m.opt.timestep
        if not continue_period:
            st[:, STATE.work:] = 0.0
            self.peaks[:] = 0.0
        if self._bound is None or self._bound[0] is not data:  # MjData hands out a new view per access
            args = (table, st, data.qvel, data.actuator_force, m.actuator_forcerange, dt, True, data.sensordata,
                    self.peak_sensors, self.peaks)
            self._bound = (data, entry_point(substep, *args), *args[2:5], args[7])
        _, update, qvel, force, forcerange, sensordata = self._bound  # the same arrays every call: no dispatch needed
        adr, peaks = self.peak_sensors, self.peaks
        for k in range(n_substeps):
            update(table, st, qvel, force, forcerange, dt, k > 0, sensordata, adr, peaks)
            mujoco.mj_step(m, data)
        update(table, st, qvel, force, forcerange, dt, True, sensordata, adr, peaks)

    def power_mech(self) -> np.ndarray:
        """(10,) mean mechanical power over the last control period, W (force × speed, signed)."""
        return self.readings()[READING.power_mech]

    def power_elec(self) -> np.ndarray:
        """(10,) mean electrical power drawn from the battery over the last control period, W (>= 0)."""
        return self.readings()[READING.power_elec]

    def readings(self) -> np.ndarray:
        """(4, 10) fresh array, rows by :data:`READING`: winding temperatures (°C), mean mechanical
        and electrical power over the last control period (W; 0 before the first), and load (see
        :meth:`load`). One gather for what every step's ``info`` reports."""
        out = np.empty((len(READING), self.state.shape[0]))
        _readings_entry()(self.state, self._dt, out)
        return out

    def load(self) -> np.ndarray:
        """(10,) largest |force| over the available force in its direction in the last control period."""
        return self.state[:, STATE.load].copy()

    def bounds(self) -> np.ndarray:
        """(10, 2) the force bounds (lo, hi) set for the next substep, N or N·m."""
        return self.state[:, STATE.lo:STATE.hi + 1].copy()
