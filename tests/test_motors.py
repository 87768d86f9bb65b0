"""The motor model: the torque–speed envelope inside every physics substep, and the winding temperature.

The references are written here from the motors' datasheet quantities (``reference_pipeline.envelope``:
current limit and bus voltage), not taken from envs/robot/motors.py.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from reference_pipeline import envelope
from wheelleg.envs.control.commander import LegCommander
from wheelleg.envs.robot.model import RobotModel
from wheelleg.envs.robot.params import RobotParams


def stand(params=None):
    """The robot on a stand (fixed trunk), legs at the stance, with its motors."""
    rm = RobotModel.build(params, fixed_trunk=True)
    d = mujoco.MjData(rm.model)
    rm.set_stance(d, rm.params.stance_alpha)
    cmd = LegCommander(rm, rm.params.sim.control_period)
    cmd.reset(d)
    return rm, d, cmd


def run_saturated(kind: str, substeps: int, temperature=None):
    """Drive one motor of each kind as hard as its servo can ask, substep by substep; return per
    substep (force, joint speed, temperature at the substep's start) of the first motor of the kind."""
    rm, d, cmd = stand()
    m = rm.model
    a = rm.params.actuators
    cmd.motors.reset(temperature)
    if kind == "screw":
        i, motor = rm.act_screw[0], a.screw_motor
        d.act[rm.setpoint_screw[0]] = rm.params.geometry.l1_min - 1.0  # far below the stroke: retract
    elif kind == "drive":
        i, motor = rm.act_drive[0], a.drive_motor
        d.act[rm.setpoint_drive[0]] = 10.0
    else:
        i, motor = rm.act_diff[0], a.wheel_motor
        m.actuator_ctrlrange[i] = [-1e3, 1e3]  # ask for more than the motor's no-load speed
        d.ctrl[i] = 1e3
    k = list(cmd.motors.table["actuator"]).index(i)
    rows = []
    for _ in range(substeps):
        t0 = cmd.motors.temperature[k]
        cmd.motors.step(d, 1)
        rows.append((d.actuator_force[i], d.actuator_velocity[i], t0))
    return np.array(rows), motor


@pytest.mark.parametrize("kind, substeps, reach", [("screw", 150, 0.8), ("drive", 150, 0.5), ("wheel", 400, 0.8)])
def test_force_follows_the_envelope_across_the_speed_range(kind, substeps, reach):
    """A motor driven as hard as its servo can ask, from standstill up to ``reach`` of its no-load
    speed (the RUPU drive's hinge range ends before its corner speed)."""
    rows, motor = run_saturated(kind, substeps)
    force, speed, temperature = rows.T
    lo, hi = envelope(motor, speed, temperature)
    # no substep exceeds the envelope at that substep's speed
    tol = 1e-9 * motor.peak_force
    assert np.all(force <= hi + tol) and np.all(force >= lo - tol)
    # saturated, the force is the envelope, over speeds from standstill to most of the no-load speed
    bound = np.where(force >= 0, hi, lo)
    at_limit = np.abs(force - bound) <= 0.02 * motor.peak_force
    v = np.abs(speed[at_limit])
    assert at_limit.sum() > 20
    assert v.min() < 0.05 * motor.no_load_speed and v.max() > reach * motor.no_load_speed, (v.min(), v.max())
    corner = (motor.bus_voltage - motor.resistance * motor.peak_current) / (motor.torque_constant * motor.ratio)
    if reach * motor.no_load_speed > corner:  # past the corner, the voltage line cut the peak force
        past = at_limit & (np.abs(speed) > corner + 0.5 * (motor.no_load_speed - corner))
        assert past.any() and np.all(np.abs(force[past]) < 0.6 * motor.peak_force)


def test_a_stalled_motor_heats_at_the_closed_form_rate():
    """The screw pushing against its end stop at peak current: T(t) = T_a + R_th I² R (1 - e^(-t/τ))."""
    rows, motor = run_saturated("screw", 750)  # 3 s
    force, speed, temperature = rows.T
    stalled = np.abs(speed) < 1e-3
    assert stalled[-250:].all()
    np.testing.assert_allclose(np.abs(force[-250:]), motor.peak_force, rtol=0.02)
    # from the moment it stalls, the winding follows the exponential of peak-current losses
    k0 = int(np.flatnonzero(~stalled)[-1]) + 1  # the stall that lasts to the end
    dt = RobotParams().sim.timestep
    t = (np.arange(len(temperature)) - k0) * dt
    losses = motor.peak_current ** 2 * motor.resistance
    r_th = (motor.max_temperature - motor.ambient_temperature) / (motor.rated_current ** 2 * motor.resistance)
    final = motor.ambient_temperature + r_th * losses
    expected = final + (temperature[k0] - final) * np.exp(-t[k0:] / motor.thermal_time_constant)
    np.testing.assert_allclose(temperature[k0:], expected, rtol=1e-3)
    rate = (temperature[-1] - temperature[k0]) / t[-1]
    assert rate == pytest.approx(r_th * losses / motor.thermal_time_constant, rel=0.05)


def test_past_its_limit_a_motor_derates_to_the_rated_current():
    """Held near the winding limit, the stalled screw gets the derated current limit; at the limit itself
    the rated current, whose losses hold it there."""
    motor = RobotParams().actuators.screw_motor
    for start, expected_current in ((110.0, (motor.peak_current + motor.rated_current) / 2),
                                    (motor.max_temperature, motor.rated_current)):
        rows, _ = run_saturated("screw", 400, temperature=start)
        force, speed, temperature = rows.T
        k = motor.torque_constant * motor.ratio * motor.efficiency
        stalled = np.abs(speed) < 1e-3
        i_lim = np.interp(temperature, [motor.derate_start, motor.max_temperature],
                          [motor.peak_current, motor.rated_current])
        np.testing.assert_allclose(np.abs(force[stalled]), k * i_lim[stalled], rtol=0.02)
        assert np.abs(force[stalled][0]) == pytest.approx(k * expected_current, rel=0.03)
        assert temperature.max() <= motor.max_temperature + 0.5  # derating keeps it at the limit


def test_energy_accounts_are_mechanical_work_and_copper_losses():
    """Over a control period: mechanical power = mean F v; electrical = F v / η + I² R (>= 0)."""
    rm, d, cmd = stand()
    rng = np.random.default_rng(0)
    P = rm.params
    for _ in range(30):
        cmd.command(d, rng.uniform(-0.5, 0.8, 4), rng.uniform(-0.5, 0.5, 4))
        cmd.start_period(d, 1)
        bank = cmd.motors
        bank.step(d, 1)
        acts = bank.table["actuator"].astype(int)
        f, v = d.actuator_force[acts], d.actuator_velocity[acts]
        kinds = [P.actuators.screw_motor] * 4 + [P.actuators.drive_motor] * 4 + [P.actuators.wheel_motor] * 2
        current = np.array([fi / (m.torque_constant * m.ratio * m.efficiency) for fi, m in zip(f, kinds)])
        copper = current ** 2 * np.array([m.resistance for m in kinds])
        eta = np.array([m.efficiency for m in kinds])
        np.testing.assert_allclose(bank.power_mech(), f * v, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(bank.power_elec(), np.maximum(f * v / eta + copper, 0.0), rtol=1e-9, atol=1e-9)


def test_two_environments_in_one_process_do_not_share_motor_state():
    """The envelope lives in each env's own model: two envs stepped in turn match each stepped alone,
    and an Ant-v5 in between is untouched (no process-global MuJoCo callback)."""
    def episode(envs, steps=60):
        out = {id(e): [] for e in envs}
        for e in envs:
            e.reset(seed=4)
        rng = np.random.default_rng(5)
        for _ in range(steps):
            a = rng.uniform(-1, 1, 10).astype(np.float32)
            for e in envs:
                obs, _, terminated, truncated, info = e.step(a if e.action_space.shape == (10,)
                                                             else e.action_space.sample())
                out[id(e)].append(np.concatenate([obs, info.get("motor_temperature", [])]))
                if terminated or truncated:
                    e.reset()
        return [np.array(out[id(e)]) for e in envs]

    alone = episode([gym.make("WheelLeg/StepClimb-v0")])[0]
    ant = gym.make("Ant-v5")
    first, _, second = episode([gym.make("WheelLeg/StepClimb-v0"), ant, gym.make("WheelLeg/StepClimb-v0")])
    np.testing.assert_array_equal(first, alone)
    np.testing.assert_array_equal(second, alone)
    assert not math.isclose(float(alone[-1, -1]), 25.0)  # the motors did heat


def test_info_reports_the_motors():
    env = gym.make("WheelLeg/Turn-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(rng.uniform(-0.3, 0.3, 10).astype(np.float32))
        if terminated or truncated:
            env.reset()
    for key in ("motor_temperature", "motor_power_mech", "motor_power_elec", "motor_load"):
        assert np.shape(info[key]) == (10,), key
    assert np.all(info["motor_power_elec"] >= 0)
    assert np.all(info["motor_temperature"] >= 25.0)
    assert np.shape(info["wheel_normal_force"]) == (4,) and np.shape(info["trunk_angular_velocity"]) == (3,)


def _contact_normal_forces(m, d, wheel_geoms) -> np.ndarray:
    """Each wheel's ground normal force, N: MuJoCo's mj_contactForce over its contacts (the
    reference for the env's touch sensors)."""
    out, f = np.zeros(len(wheel_geoms)), np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if c.efc_address < 0:
            continue
        for w, g in enumerate(wheel_geoms):
            if g in (c.geom1, c.geom2):
                mujoco.mj_contactForce(m, d, i, f)
                out[w] += f[0]
    return out


def test_wheel_force_is_the_largest_over_the_substeps(monkeypatch):
    """``info["wheel_normal_force"]`` is each wheel's largest normal force over the control step's
    substeps (mj_contactForce after every mj_step), not the step's last reading: dropped 0.12 m,
    the wheels' impact falls between control steps, and the two differ."""
    import types

    from wheelleg.envs.robot import motors

    env = gym.make("WheelLeg/StepClimb-v0")
    env.reset(seed=0)
    u = env.unwrapped
    wheels = u.robot.wheel_geoms
    substeps: list[np.ndarray] = []
    real_step = mujoco.mj_step

    def mj_step(m, d):
        real_step(m, d)
        substeps.append(_contact_normal_forces(m, d, wheels))

    monkeypatch.setattr(motors, "mujoco", types.SimpleNamespace(mj_step=mj_step))
    u.data.qpos[2] += 0.12
    mujoco.mj_forward(u.model, u.data)
    differs = 0
    for _ in range(40):
        substeps.clear()
        _, _, terminated, _, info = env.step(np.zeros(10, np.float32))
        assert len(substeps) == u.frame_skip
        peak = np.max(substeps, axis=0)
        np.testing.assert_allclose(info["wheel_normal_force"], peak, rtol=1e-9, atol=1e-9)
        differs += not np.allclose(peak, substeps[-1], rtol=1e-3)
        assert not terminated
    assert differs >= 3  # the impact's substeps: a reading at the step's end would miss them
