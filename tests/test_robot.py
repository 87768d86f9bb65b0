"""The robot model and the leg command pipeline: on a stand and on the floor.

The simulated quantities are checked against the analytic model of wheelleg.envs.mechanism
(positions, screw force and RUPU torque) and against what the README states.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from wheelleg.envs import mechanism as mech
from wheelleg.envs.control.commander import LegCommander
from wheelleg.envs.robot.model import RobotModel
from wheelleg.envs.robot.params import RobotParams
from wheelleg.envs.robot.terrain import Terrain
from reference_pipeline import ReferenceCommander

FRAME_SKIP = RobotParams().sim.frame_skip
README = Path(__file__).resolve().parents[1] / "README.md"


def make(fixed_trunk=False, terrain=None, params=None):
    rm = RobotModel.build(params, terrain, fixed_trunk=fixed_trunk)
    d = mujoco.MjData(rm.model)
    rm.set_stance(d, rm.params.stance_alpha)
    cmd = LegCommander(rm, FRAME_SKIP * rm.model.opt.timestep)
    cmd.reset(d)
    return rm, d, cmd


def warnings(d):
    return {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(d.warning) if w.number}


def random_feasible(params, rng, n=4):
    while True:
        a = rng.uniform(*params.alpha_limits, n)
        b = rng.uniform(*params.beta_limits, n)
        if mech.feasibility(a, b, params).ok.all():
            return a, b


# ------------------------------------------------------------------------------ the model

def test_model_compiles_with_the_closed_chains():
    rm, d, _ = make()
    m = rm.model
    assert m.neq == 4 and all(m.eq_type[i] == mujoco.mjtEq.mjEQ_CONNECT for i in range(4))
    assert m.nu == 10  # 4 screws, 4 RUPU drives, 2 differentials
    # per leg: alpha, beta, theta, phi, l1, wheel; plus the free trunk
    assert m.nv == 6 + 4 * 6
    np.testing.assert_allclose(rm.loop_gap(d), 0.0, atol=1e-12)


def test_mass_and_dimensions_match_the_parameters():
    rm, d, _ = make()
    m, P = rm.model, rm.params
    assert m.body_subtreemass[rm.trunk_body] == pytest.approx(P.total_mass, rel=1e-9)
    assert 10.0 <= P.total_mass <= 25.0
    assert 0.5 <= P.trunk.length <= 0.8
    assert 0.06 <= P.wheel.radius <= 0.12
    assert 1.5 <= P.geometry.h / P.wheel.radius <= 3.0
    g = m.geom_size[rm.trunk_geom]
    np.testing.assert_allclose(2 * g, [P.trunk.length, P.trunk.width, P.trunk.height])
    np.testing.assert_allclose(m.geom_size[rm.wheel_geoms[0]][:2], [P.wheel.radius, P.wheel.width / 2])
    # each wheel centre is h from its hip
    hips = d.xpos[rm.base_bodies]
    np.testing.assert_allclose(np.linalg.norm(d.site_xpos[rm.site_p] - hips, axis=1), P.geometry.h, rtol=1e-12)


def readme_table() -> dict[str, str]:
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and cells[0].startswith("`"):
            rows[cells[0].strip("`")] = cells[1]
    return rows


def readme_number(rows, key):
    match = re.match(r"[-+]?\d+(\.\d+)?", rows[key])
    assert match, f"README value for {key} is not a number: {rows[key]!r}"
    return float(match.group(0))


@pytest.mark.parametrize("key, value", [
    ("trunk.length", lambda P: P.trunk.length), ("trunk.width", lambda P: P.trunk.width),
    ("trunk.height", lambda P: P.trunk.height), ("trunk.mass", lambda P: P.trunk.mass),
    ("wheel.radius", lambda P: P.wheel.radius), ("wheel.mass", lambda P: P.wheel.mass),
    ("geometry.h", lambda P: P.geometry.h), ("geometry.R", lambda P: P.geometry.R),
    ("geometry.r", lambda P: P.geometry.r), ("geometry.l1_min", lambda P: P.geometry.l1_min),
    ("geometry.l1_max", lambda P: P.geometry.l1_max),
    ("actuators.screw_force_max", lambda P: P.actuators.screw_force_max),
    ("actuators.drive_torque_max", lambda P: P.actuators.drive_torque_max),
    ("actuators.wheel_torque_max", lambda P: P.actuators.wheel_torque_max),
    ("total_mass", lambda P: P.total_mass),
])
def test_readme_robot_table_matches_the_model(key, value):
    rows = readme_table()
    assert key in rows, f"README robot table has no row for `{key}`"
    assert readme_number(rows, key) == pytest.approx(value(RobotParams()), rel=1e-3)


def test_rolling_wheels_carry_the_drive_motor_inertia():
    """Both wheels of a pair rolling forward at w: MuJoCo's mass matrix holds the energy of the two
    wheels plus the drive motor spinning at gear x w, ½ (2 I_wheel + rotor gear²) w²."""
    rm = RobotModel.build(fixed_trunk=True)
    m, d, P = rm.model, mujoco.MjData(rm.model), rm.params
    rm.set_stance(d, P.stance_alpha)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    a, w = P.actuators, 3.0
    motor = a.wheel_motor.rotor_inertia * a.wheel_motor.ratio ** 2
    wheel_spin = P.wheel_inertia[2]
    for pair in ((0, 1), (2, 3)):
        v = np.zeros(m.nv)
        v[rm.dof_wheel[list(pair)]] = rm.side[list(pair)] * w  # forward on both sides
        assert 0.5 * v @ M @ v == pytest.approx(0.5 * (2 * wheel_spin + motor) * w ** 2, rel=1e-12)
    assert motor > 2 * wheel_spin  # the motor, not the tyres, is most of what the speed servo turns


def test_leg_frames_lift_on_alpha_and_swing_forward_on_side_beta():
    """+alpha raises every wheel; side * beta moves every wheel forward (the documented convention)."""
    rm, d, _ = make(fixed_trunk=True)
    p0 = d.site_xpos[rm.site_p].copy()
    rm.set_stance(d, rm.params.stance_alpha + 0.2)
    assert np.all(d.site_xpos[rm.site_p][:, 2] > p0[:, 2] + 0.01)
    rm.set_stance(d, rm.params.stance_alpha, beta=0.3 * rm.side)
    assert np.all(d.site_xpos[rm.site_p][:, 0] > p0[:, 0] + 0.01)
    # and the simulated positions are the mechanism's: P in the trunk frame = hip + R_A P_A
    a, b = rm.params.stance_alpha, 0.3 * rm.side
    for i in range(4):
        P_A = mech.wheel_centre(a, b[i], rm.params.leg)
        np.testing.assert_allclose(d.site_xpos[rm.site_p[i]] - d.xpos[rm.trunk_body],
                                   rm.hips[i] + rm.leg_rotations[i] @ P_A, atol=1e-12)


# ------------------------------------------------------------------------------ on the stand

def test_stand_reaches_commanded_attitudes_across_the_workspace():
    rm, d, cmd = make(fixed_trunk=True)
    rng = np.random.default_rng(0)
    worst_gap = 0.0
    for _ in range(12):
        a, b = random_feasible(rm.params.leg, rng)
        for _ in range(int(0.5 / cmd.dt)):
            report = cmd.command(d, a, b)
            cmd.start_period(d, FRAME_SKIP)
            for _ in range(FRAME_SKIP):
                mujoco.mj_step(rm.model, d)
                worst_gap = max(worst_gap, rm.loop_gap(d).max())
        reached = np.stack([d.qpos[rm.qpos_alpha], d.qpos[rm.qpos_beta]], axis=-1)
        assert np.abs(reached - np.stack([a, b], axis=-1)).max() < 0.02
    assert worst_gap < 1e-3
    assert not warnings(d)


def test_stand_simulated_and_predicted_efforts_agree_in_slow_sweeps():
    rm, d, cmd = make(fixed_trunk=True)
    P = rm.params
    t = np.arange(0, 4.0, cmd.dt)
    sim, model = [], []
    for ti in t:
        # slow sweeps over most of the workspace, inside the hinge ranges (a hinge at its limit
        # takes load the actuators do not see), each leg with its own phase
        ph = np.arange(4) * np.pi / 2
        a = P.stance_alpha + 0.3 * np.sin(2 * np.pi * 0.25 * ti + ph)
        b = 0.5 * np.sin(2 * np.pi * 0.5 * ti + ph + 1.0)
        report = cmd.step(d, a, b, FRAME_SKIP)
        if ti > 0.5:
            sim.append(report.actuator_force)
            model.append(report.actuator_force_model)
    sim, model = np.array(sim), np.array(model)
    for j, name in enumerate(("F", "M")):
        peak = np.abs(sim[..., j]).max()
        err = np.abs(sim[..., j] - model[..., j]).max()
        assert err <= 0.10 * peak, f"{name}: max error {err:.3g} vs peak {peak:.3g}"
    assert np.abs(sim[..., 0]).max() > 20.0 and np.abs(sim[..., 1]).max() > 0.05  # the sweep loads both


def test_effort_check_catches_a_wrong_model():
    """The same comparison with a mis-modelled leg (platform mass +30 %) fails."""
    rm, d, cmd = make(fixed_trunk=True)
    wrong = cmd.params.replace(m=1.3 * cmd.params.m)
    cmd.params = wrong
    for _ in range(25):
        report = cmd.step(d, rm.params.stance_alpha, 0.0, FRAME_SKIP)
    sim, model = report.actuator_force[:, 0], report.actuator_force_model[:, 0]
    assert np.abs(sim - model).max() > 0.10 * np.abs(sim).max()


def test_dynamics_limit_keeps_the_predicted_efforts_inside_the_motor_limits():
    rm, d, cmd = make(fixed_trunk=True)
    P = rm.params
    rng = np.random.default_rng(1)
    limited = np.zeros(4, bool)
    for _ in range(40):  # violent random targets every step
        a = rng.uniform(*P.leg.alpha_limits, 4)
        b = rng.uniform(*P.leg.beta_limits, 4)
        s = ReferenceCommander(cmd).measure(d)
        _, _, va0, vb0 = cmd.reference
        report = cmd.command(d, a, b)
        _, _, va1, vb1 = cmd.reference
        # the reference's acceleration over the period, loaded as the limiter loads it
        T = cmd.dt
        w = mech.inverse_dynamics(s.alpha, s.beta, va0, vb0, (va1 - va0) / T, (vb1 - vb0) / T, cmd.params,
                                  f_ext=s.f_ext, n_ext=s.n_ext, gravity=s.gravity, check=False)
        coast = mech.inverse_dynamics(s.alpha, s.beta, va0, vb0, 0, 0, cmd.params, f_ext=s.f_ext,
                                      n_ext=s.n_ext, gravity=s.gravity, check=False)
        # where coasting is inside the limits (and no anti-windup reset), so is the commanded motion
        ok = (np.abs(coast.F) <= P.actuators.screw_force_max) & (np.abs(coast.M) <= P.actuators.drive_torque_max)
        ok &= (va1 != 0) & (vb1 != 0)
        assert ok.any()
        assert np.all(np.abs(w.F[ok]) <= P.actuators.screw_force_max * (1 + 1e-9))
        assert np.all(np.abs(w.M[ok]) <= P.actuators.drive_torque_max * (1 + 1e-9))
        limited |= report.step_fraction < 1
        cmd.advance(d, FRAME_SKIP)
    assert limited.any()
    assert not warnings(d)


def test_infeasible_targets_are_clamped_into_the_feasible_set():
    rm, d, cmd = make(fixed_trunk=True)
    lo, hi = rm.params.leg.alpha_limits
    report = cmd.command(d, [hi + 1.0, hi, lo - 1.0, 0.9], [0.0, 0.7, 0.0, 0.7])
    a, b = report.attitude_cmd.T
    assert np.all(mech.feasibility(a, b, rm.params.leg).ok)
    assert report.clipped[0] and report.clipped[2]


# ------------------------------------------------------------------------------ on the floor

def run_both(fast: LegCommander, slow: ReferenceCommander, rm, d, steps: int):
    """Drive into a step with random targets (beyond the feasible set, wheels at random speeds);
    each control step, run the reference from the compiled pipeline's state, then the compiled
    one; yield (step, expected report, compiled report) before advancing the physics."""
    rng = np.random.default_rng(3)
    P = rm.params
    for k in range(steps):
        if k % 5 == 0:
            a = rng.uniform(*P.leg.alpha_limits, 4) * 1.3
            b = rng.uniform(*P.leg.beta_limits, 4) * 1.3
            d.ctrl[rm.act_diff] = rng.uniform(0.0, P.actuators.wheel_speed_max, 2)
        slow._ref, slow._ctrl_to = fast._ref.copy(), fast._ctrl_to.copy()
        expected = slow.command(d, a, b)
        yield k, expected, fast.command(d, a, b)
        fast.advance(d, FRAME_SKIP)


@pytest.mark.parametrize("dynamics_limit", [True, False])
def test_compiled_pipeline_matches_the_numpy_pipeline(dynamics_limit):
    """The compiled pipeline against the step-by-step numpy reference (tests/reference_pipeline.py,
    whose feasible set and dynamics are the vector-form equations of reference_mechanism), on the
    same states: driving into a step with targets beyond the feasible set, so the clamp, the rate
    and effort limits and the wheel loads all take part."""
    rm, d, fast = make(terrain=Terrain.step_up(0.45, 0.12))
    fast = LegCommander(rm, fast.dt, dynamics_limit=dynamics_limit)
    fast.reset(d)
    slow = ReferenceCommander(fast)
    seen = dict(clipped=0, limited=0)
    for k, expected, got in run_both(fast, slow, rm, d, 400):
        for name in expected._fields:
            np.testing.assert_allclose(getattr(got, name), getattr(expected, name), rtol=1e-9, atol=1e-9,
                                       err_msg=f"{name} at control step {k}")
        np.testing.assert_allclose(fast._ref, slow._ref, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(fast._ctrl_to, slow._ctrl_to, rtol=1e-9, atol=1e-12)
        seen["clipped"] += int(expected.clipped.sum())
        seen["limited"] += int((expected.step_fraction < 1.0).sum())
    assert seen["clipped"] > 50
    assert (seen["limited"] > 50) == dynamics_limit


@pytest.mark.parametrize("stage", ["clamp", "dynamics", "rate", "motor"])
def test_pipeline_comparison_catches_a_changed_stage(stage):
    """The comparison above fails when one stage of the reference is changed: the clamp's
    feasible set (the A1 joint's theta range, the limit the targets here run into, 1 % narrower
    at each end), the dynamics (platform mass +1 %), the speed limits (+1 %), the screw motors' envelope
    (peak current +1 %)."""
    rm, d, fast = make(terrain=Terrain.step_up(0.45, 0.12))
    fast = LegCommander(rm, fast.dt)
    fast.reset(d)
    slow = ReferenceCommander(fast)
    if stage == "clamp":
        lo, hi = slow.params.theta_limits
        slow.params = slow.params.replace(theta_limits=(lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo)))
    elif stage == "dynamics":
        slow.params = slow.params.replace(m=1.01 * slow.params.m)
    elif stage == "rate":
        slow.act = dataclasses.replace(slow.act, screw_speed_max=1.01 * slow.act.screw_speed_max,
                                       drive_speed_max=1.01 * slow.act.drive_speed_max)
    else:
        m = slow.act.screw_motor
        slow.act = dataclasses.replace(slow.act, screw_motor=dataclasses.replace(m, peak_current=1.01 * m.peak_current))
    worst = 0.0
    for _, expected, got in run_both(fast, slow, rm, d, 200):
        worst = max(worst, float(np.abs(fast._ctrl_to - slow._ctrl_to).max()),
                    float(np.abs(got.actuator_force_model - expected.actuator_force_model).max()))
    assert worst > 1e-6, stage


def test_stands_still_for_ten_seconds():
    rm, d, cmd = make()
    a = np.full(4, rm.params.stance_alpha)
    for _ in range(int(1.0 / cmd.dt)):  # settle onto the wheels
        cmd.step(d, a, 0.0, FRAME_SKIP)
    x0, q0 = d.qpos[:3].copy(), d.qpos[3:7].copy()
    for _ in range(int(10.0 / cmd.dt)):
        report = cmd.step(d, a, 0.0, FRAME_SKIP)
    assert np.linalg.norm(d.qpos[:3] - x0) < 1e-3
    assert abs(abs(np.dot(d.qpos[3:7], q0)) - 1.0) < 1e-6
    # standing, the model with the measured wheel loads predicts the simulated screw force
    np.testing.assert_allclose(report.actuator_force_model[:, 0], report.actuator_force[:, 0], rtol=0.01)
    assert not warnings(d)


@pytest.mark.parametrize("speed", [3.0, -6.0])
def test_drives_straight_at_the_commanded_wheel_speed(speed):
    rm, d, cmd = make()
    a = np.full(4, rm.params.stance_alpha)
    d.ctrl[rm.act_diff] = speed
    for _ in range(int(1.5 / cmd.dt)):
        cmd.step(d, a, 0.0, FRAME_SKIP)
    x0, t0 = d.qpos[:3].copy(), d.time
    for _ in range(int(2.0 / cmd.dt)):
        cmd.step(d, a, 0.0, FRAME_SKIP)
    v = (d.qpos[:3] - x0) / (d.time - t0)
    expected = speed * rm.params.wheel.radius
    assert v[0] == pytest.approx(expected, rel=0.05)
    assert abs(v[1]) < 0.01 * abs(expected)
    # carrier speed servo: both wheels of a pair at the commanded mean speed
    fwd = d.qvel[rm.dof_wheel] * rm.side
    np.testing.assert_allclose(fwd, speed, rtol=0.05)


def test_ten_thousand_random_commands_stay_sane():
    rm, d, cmd = make()
    P = rm.params
    rng = np.random.default_rng(2)
    worst_gap = 0.0
    for i in range(10_000):
        if i % 5 == 0:
            a = rng.uniform(*P.leg.alpha_limits, 4)
            b = rng.uniform(*P.leg.beta_limits, 4)
            d.ctrl[rm.act_diff] = rng.uniform(-P.actuators.wheel_speed_max, P.actuators.wheel_speed_max, 2)
        cmd.step(d, a, b, FRAME_SKIP)
        if i % 50 == 0:
            worst_gap = max(worst_gap, rm.loop_gap(d).max())
            assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
            assert np.abs(d.qvel).max() < 1e3
    assert np.all(np.isfinite(d.qacc))
    assert not warnings(d), warnings(d)
    assert worst_gap < 5e-3


@pytest.mark.parametrize("height", [0.08, 0.15])
def test_steps_are_solid(height):
    """A slab carries the robot, and a step stops a robot that drives into it with locked legs."""
    rm, d, cmd = make(terrain=Terrain.step_down(distance=2.0, height=height))
    rm.set_stance(d, rm.params.stance_alpha, trunk_xyz=(0.0, 0.0, rm.params.nominal_ride_height + height + 0.01))
    cmd.reset(d)
    for _ in range(int(1.0 / cmd.dt)):
        cmd.step(d, rm.params.stance_alpha, 0.0, FRAME_SKIP)
    assert d.qpos[2] == pytest.approx(rm.params.nominal_ride_height + height, abs=0.01)
    # a wall far higher than a wheel: driving into it, the robot stops at it
    rm, d, cmd = make(terrain=Terrain.step_up(distance=0.6, height=0.5))
    d.ctrl[rm.act_diff] = 10.0
    for _ in range(int(3.0 / cmd.dt)):
        cmd.step(d, rm.params.stance_alpha, 0.0, FRAME_SKIP)
    # (pushed by the rear wheels, the front ones roll up the face a little and the trunk pitches
    # back, so their rims end short of the face; none passes it, and the trunk stays below its top)
    front_rim = d.site_xpos[rm.site_p[:2], 0].max() + rm.params.wheel.radius
    assert 0.5 < front_rim < 0.6 + 0.02
    assert d.qpos[0] < 0.6 - rm.params.trunk.length / 4
    assert d.qpos[2] < 0.5


def test_step_terrain_is_where_it_is_asked():
    rm, d, _ = make(terrain=Terrain.step_up(distance=1.0, height=0.12, length=2.0))
    g = rm.model.geom("block0").id
    mujoco.mj_forward(rm.model, d)
    assert d.geom_xpos[g][0] - rm.model.geom_size[g][0] == pytest.approx(1.0)
    assert d.geom_xpos[g][2] + rm.model.geom_size[g][2] == pytest.approx(0.12)
    # a ray straight down onto the step hits its top
    geomid = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(rm.model, d, np.array([1.5, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert 1.0 - dist == pytest.approx(0.12)


def test_readme_motor_table_matches_the_parameters():
    """The README's motor table, row by row, against RobotParams (the numbers typed there are checked)."""
    a = RobotParams().actuators
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 12 and cells[0] in ("screw", "drive", "wheel"):
            rows[cells[0]] = cells
    assert set(rows) == {"screw", "drive", "wheel"}
    num = lambda text, k=0: float(re.findall(r"[-+]?\d+(?:\.\d+)?", text)[k])  # noqa: E731
    for kind, m in (("screw", a.screw_motor), ("drive", a.drive_motor), ("wheel", a.wheel_motor)):
        r = rows[kind]
        corner = (m.bus_voltage - m.resistance * m.peak_current) / (m.torque_constant * m.ratio)
        for got, want in ((num(r[2]), m.torque_constant), (num(r[3]), m.resistance), (num(r[4]), m.peak_current),
                          (num(r[4], 1), m.rated_current), (num(r[5]), m.ratio), (num(r[6]), m.efficiency),
                          (num(r[7]), m.peak_force), (num(r[7], 1), m.rated_force), (num(r[8]), m.no_load_speed),
                          (num(r[9]), corner), (num(r[10]), m.thermal_time_constant),
                          (num(r[11]), m.thermal_resistance)):
            assert got == pytest.approx(want, rel=0.01), (kind, r)


def test_planned_speeds_leave_force_to_move_the_leg():
    """The command pipeline plans screw and RUPU speeds where each motor still has at least half its
    peak force (at the no-load speed it has none, and a leg asked for it would get stuck)."""
    a = RobotParams().actuators
    for speed, m in ((a.screw_speed_max, a.screw_motor), (a.drive_speed_max, a.drive_motor)):
        current = min(m.peak_current, (m.bus_voltage - m.torque_constant * m.ratio * speed) / m.resistance)
        assert current >= 0.5 * m.peak_current, (speed, current)


def test_set_stance_closes_every_leg_loop_and_refuses_an_infeasible_attitude():
    """The stance's chain coordinates (mech.chain_pose) close each leg's loop in MuJoCo's own
    kinematics (the piston tip on its platform's B1), at the attitudes given; an attitude outside
    the feasible set raises, naming the limit."""
    rm = RobotModel.build()
    d = mujoco.MjData(rm.model)
    P = rm.params
    rng = np.random.default_rng(0)
    for _ in range(5):
        alpha, beta = P.stance_alpha + rng.uniform(-0.3, 0.3, 4), rng.uniform(-0.3, 0.3, 4)
        rm.set_stance(d, alpha, beta)
        assert np.all(rm.loop_gap(d) < 1e-12)
        np.testing.assert_array_equal(d.qpos[rm.qpos_alpha], alpha)
        np.testing.assert_array_equal(d.qpos[rm.qpos_beta], beta)
    with pytest.raises(ValueError, match=r"index \(2,\): alpha outside alpha_limits"):
        rm.set_stance(d, [P.stance_alpha, P.stance_alpha, P.leg.alpha_limits[1] + 0.1, P.stance_alpha])
