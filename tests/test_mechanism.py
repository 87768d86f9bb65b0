"""Checks of wheelleg.envs.mechanism against independent references.

* inverse kinematics against rotation matrices built here and MuJoCo's own forward kinematics;
* rates and accelerations against finite differences along random smooth trajectories;
* forward ∘ inverse kinematics = identity over the sampled workspace;
* Newton–Euler inverse dynamics against MuJoCo's mj_inverse on the closed-chain leg
  (tests/leg_reference.py), and the virtual-power identity for massless chains;
* each check is shown to fail on a perturbed leg.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from leg_reference import MujocoLeg
from wheelleg.envs import mechanism as mech

PAPER = mech.LegParams.paper()
# A robot-sized leg with off-diagonal inertias and its platform centre of mass out at the wheel.
SMALL = mech.LegParams(
    R=0.06, r=0.012, h=0.15, l1_min=0.09, l1_max=0.2, m1=0.15, m2=0.1, e1=0.04, e2=0.03,
    I1=((2e-4, 1e-5, -2e-5), (1e-5, 2.2e-4, 1.5e-5), (-2e-5, 1.5e-5, 4e-5)), I2=(1e-4, 1.05e-4, 1e-5),
    m=0.6, Ip=((1e-3, 5e-5, 0.0), (5e-5, 1.1e-3, -4e-5), (0.0, -4e-5, 1.5e-3)), c=0.12,
    screw_armature=20.0, drive_armature=0.01,
    gravity=(0.0, 0.0, -9.81),
)
MASSLESS_CHAIN = PAPER.replace(m1=0.0, m2=0.0, I1=0.0, I2=0.0)


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(b):
    c, s = math.cos(b), math.sin(b)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def feasible_attitudes(params, n, rng, shrink=1.0):
    """n random feasible attitudes (rejection sampling inside the joint limits)."""
    out = []
    while len(out) < n:
        a = rng.uniform(*params.alpha_limits, 4 * n) * shrink
        b = rng.uniform(*params.beta_limits, 4 * n) * shrink
        ok = mech.feasibility(a, b, params).ok
        out.extend(zip(a[ok], b[ok]))
    return np.array(out[:n]).T


# ------------------------------------------------------------------------------ parameters

def test_paper_case_is_section_5():
    p = PAPER
    assert p.r == 2.0 and p.h == 10.0 and p.R == pytest.approx(math.sqrt(104))
    assert p.h1 == pytest.approx(math.sqrt(104))
    assert (p.l1_min, p.l1_max) == (10.0, 20.0)
    assert (p.m1, p.m2, p.m, p.e1, p.e2, p.c) == (1.0, 1.0, 1.0, 5.0, 5.0, 0.0)
    np.testing.assert_array_equal(p.I1, 0.5 * np.eye(3))
    np.testing.assert_array_equal(p.I2, 0.5 * np.eye(3))
    np.testing.assert_array_equal(p.Ip, 0.8 * np.eye(3))
    assert p.gravity == (0.0, 0.0, -10.0)


@pytest.mark.parametrize("bad, match", [
    (dict(h=-1.0), "h must be > 0"),
    (dict(l1_min=25.0), "l1_min < l1_max"),
    (dict(m=-1.0), "m must be >= 0"),
    (dict(R=float("nan")), "R is NaN"),
    (dict(Ip=((1, 2, 0), (0, 1, 0), (0, 0, 1))), "symmetric"),
    (dict(alpha_limits=(1.0, -1.0)), "alpha_limits"),
    (dict(I1=(1.0, 1.0, 3.0)), "triangle inequality"),
])
def test_bad_params_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        PAPER.replace(**bad)


# ------------------------------------------------------------------------------ positions

def ik_vector_form(alpha, beta, p):
    T = rx(alpha) @ ry(beta)
    b1 = T @ np.array([0.0, -p.r, p.h])
    return np.linalg.norm(b1 - np.array([0.0, -p.R, 0.0]))


@pytest.mark.parametrize("params", [PAPER, SMALL], ids=["paper", "small"])
def test_inverse_kinematics_matches_vector_form(params):
    a, b = feasible_attitudes(params, 200, np.random.default_rng(1))
    l1, gamma = mech.inverse_kinematics(a, b, params)
    ref = np.array([ik_vector_form(x, y, params) for x, y in zip(a, b)])
    np.testing.assert_allclose(l1, ref, rtol=1e-13)
    np.testing.assert_array_equal(gamma, b)
    np.testing.assert_allclose(mech.inverse_kinematics(0.0, 0.0, params)[0], params.l1_rest, rtol=1e-14)


def test_vector_form_check_catches_a_wrong_leg():
    a, b = feasible_attitudes(PAPER, 50, np.random.default_rng(2))
    l1, _ = mech.inverse_kinematics(a, b, PAPER.replace(r=2.02), check=False)
    ref = np.array([ik_vector_form(x, y, PAPER) for x, y in zip(a, b)])
    assert np.max(np.abs(l1 - ref) / ref) > 1e-4


def test_paper_eq4_as_printed_is_not_the_chain_length():
    """docs/mechanism.md §3: eq. 4 prints a relative extension whose cos/sin terms carry the wrong sign.

    As printed it is not zero at rest; with the signs of the mechanics (and R for the h1 it writes,
    equal in the paper's case) it is the relative extension (l1 - l10) / l10 of the vector form.
    """
    p = PAPER

    def eq4(a, b, sign):
        l10 = math.sqrt((p.R - p.r) ** 2 + p.h ** 2)
        return (math.sqrt(p.h1 ** 2 + p.h ** 2 + p.r ** 2 + sign * 2 * p.r * p.R * math.cos(a)
                          + sign * 2 * p.h * p.R * math.sin(a) * math.cos(b)) - l10) / l10

    assert abs(eq4(0.0, 0.0, +1)) > 0.1  # as printed: a relative extension would be 0 at rest
    for a, b in feasible_attitudes(p, 20, np.random.default_rng(12)).T:
        l1 = mech.inverse_kinematics(a, b, p)[0]
        assert eq4(a, b, -1) == pytest.approx((l1 - p.l1_rest) / p.l1_rest, abs=1e-12)


@pytest.mark.parametrize("params", [PAPER, SMALL], ids=["paper", "small"])
def test_positions_match_mujoco_kinematics(params):
    leg = MujocoLeg(params)
    rng = np.random.default_rng(3)
    for a, b in feasible_attitudes(params, 30, rng).T:
        leg.set_state(a, b, 0, 0, 0, 0)
        np.testing.assert_allclose(leg.site_pos(leg.names.p), mech.wheel_centre(a, b, params), atol=1e-12 * params.h)
        np.testing.assert_allclose(leg.site_pos(leg.names.b1), mech.b1_position(a, b, params), atol=1e-12 * params.h)
        # the chain's tree coordinates from the analytic kinematics close the loop
        np.testing.assert_allclose(leg.site_pos(leg.names.tip), leg.site_pos(leg.names.b1), atol=1e-12 * params.h)


def test_paper_half_angle_holds_only_in_its_special_case():
    """§3.1: phi = alpha/2 (the chain's turn about X, theta here) needs R = |OB1| and beta = 0."""
    a = np.linspace(-0.6, 0.2, 7)
    k = mech.chain_kinematics(a, 0 * a, 0 * a, 0 * a, params=PAPER)  # R = h1 in the paper case
    k0 = mech.chain_kinematics(0.0, 0.0, 0.0, 0.0, params=PAPER)
    np.testing.assert_allclose(k.theta - k0.theta, a / 2, atol=1e-12)
    np.testing.assert_allclose(k.phi, 0.0, atol=1e-12)
    other = PAPER.replace(R=9.0)
    k = mech.chain_kinematics(a, 0 * a, 0 * a, 0 * a, params=other)
    k0 = mech.chain_kinematics(0.0, 0.0, 0.0, 0.0, params=other)
    assert np.max(np.abs(k.theta - k0.theta - a / 2)) > 1e-3


# ------------------------------------------------------------------------------ rates

def trajectory(rng, params):
    """A random smooth attitude trajectory that stays feasible: (alpha, beta) functions and derivatives."""
    while True:
        a0, b0 = feasible_attitudes(params, 1, rng, shrink=0.5)[:, 0]
        amp = rng.uniform(0.02, 0.15, 2)
        w = rng.uniform(1.0, 4.0, 2)
        ph = rng.uniform(0, 2 * math.pi, 2)

        def f(t, k=0):
            # k-th derivative of c + A sin(w t + ph)
            out = []
            for c, A, W, P in ((a0, amp[0], w[0], ph[0]), (b0, amp[1], w[1], ph[1])):
                val = A * W ** k * np.sin(W * t + P + k * math.pi / 2)
                out.append(val + (c if k == 0 else 0.0))
            return out

        t = np.linspace(0, 2, 200)
        if np.all(mech.feasibility(*f(t), params).ok):
            return f


@pytest.mark.parametrize("params", [PAPER, SMALL], ids=["paper", "small"])
def test_rates_match_finite_differences(params):
    rng = np.random.default_rng(4)
    dt = 1e-5 * params.h / 10 * 10
    for _ in range(10):
        f = trajectory(rng, params)
        t = rng.uniform(0.1, 1.9, 20)
        (a, b), (da, db), (dda, ddb) = f(t), f(t, 1), f(t, 2)
        k = mech.chain_kinematics(a, b, da, db, dda, ddb, params=params)

        def state(s):
            return mech.chain_kinematics(*f(s), *f(s, 1), *f(s, 2), params=params)

        kp, km, k2p, k2m = state(t + dt), state(t - dt), state(t + 2 * dt), state(t - 2 * dt)

        def fd1(x):  # fourth-order central difference
            return (-getattr(k2p, x) + 8 * getattr(kp, x) - 8 * getattr(km, x) + getattr(k2m, x)) / (12 * dt)

        scale = params.h
        np.testing.assert_allclose(k.l1_dot, fd1("l1"), atol=1e-8 * scale)
        np.testing.assert_allclose(k.l1_ddot, fd1("l1_dot"), atol=1e-7 * scale)
        np.testing.assert_allclose(k.V_B1, fd1("B1"), atol=1e-8 * scale)
        np.testing.assert_allclose(k.a_B1, fd1("V_B1"), atol=1e-7 * scale)
        np.testing.assert_allclose(k.theta_dot, fd1("theta"), atol=1e-8)
        np.testing.assert_allclose(k.phi_dot, fd1("phi"), atol=1e-8)
        np.testing.assert_allclose(k.theta_ddot, fd1("theta_dot"), atol=1e-7)
        np.testing.assert_allclose(k.phi_ddot, fd1("phi_dot"), atol=1e-7)
        np.testing.assert_allclose(k.omega_dot, fd1("omega"), atol=1e-7)
        np.testing.assert_allclose(k.omega_chain_dot, fd1("omega_chain"), atol=1e-7)
        # angular velocities from the rotation matrices: skew(omega) = dT/dt T^T
        for i in range(0, 20, 5):
            for rot, w in ((lambda s: rx(f(s)[0]) @ ry(f(s)[1]), k.omega[i]),
                           (lambda s: rx(state(s).theta) @ ry(state(s).phi), k.omega_chain[i])):
                dT = (rot(t[i] + dt) - rot(t[i] - dt)) / (2 * dt)
                W = dT @ rot(t[i]).T
                np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], w, atol=1e-6)
        # the chain direction turns with the chain
        np.testing.assert_allclose(np.cross(k.omega_chain, k.S1), fd1("S1"), atol=1e-8)


def test_finite_difference_check_catches_wrong_rates():
    """l1_dot of a leg with a different h is not the derivative of this leg's l1."""
    rng = np.random.default_rng(5)
    f = trajectory(rng, PAPER)
    t = np.linspace(0.2, 1.8, 30)
    dt = 1e-5
    wrong = mech.chain_kinematics(*f(t), *f(t, 1), params=PAPER.replace(h=10.05), check=False)
    l1 = lambda s: mech.inverse_kinematics(*f(s), PAPER)[0]  # noqa: E731
    fd = (l1(t + dt) - l1(t - dt)) / (2 * dt)
    assert np.max(np.abs(wrong.l1_dot - fd)) > 1e-3


# ------------------------------------------------------------------------------ forward kinematics

@pytest.mark.parametrize("params", [PAPER, SMALL], ids=["paper", "small"])
def test_forward_inverse_is_identity_over_workspace(params):
    ws = mech.sample_workspace(params, n=151)
    a, b = ws["alpha"][ws["feasible"]], ws["beta"][ws["feasible"]]
    assert a.size > 1000
    l1, gamma = mech.inverse_kinematics(a, b, params)
    a2, b2 = mech.forward_kinematics(l1, gamma, params, check=False)  # grid edges sit on the limits
    np.testing.assert_allclose(a2, a, atol=1e-10)
    np.testing.assert_array_equal(b2, b)
    # and the other way round on the actuator side
    l1b, _ = mech.inverse_kinematics(a2, b2, params, check=False)
    np.testing.assert_allclose(l1b, l1, rtol=1e-12)
    # every sampled wheel centre lies on the sphere of radius h
    np.testing.assert_allclose(np.linalg.norm(ws["P"], axis=-1), params.h, rtol=1e-13)


def test_workspace_is_a_patch_of_the_sphere():
    ws = mech.sample_workspace(PAPER, n=101)
    frac = ws["feasible"].mean()
    assert 0.05 < frac < 0.95  # limited by the stroke: neither empty nor the whole hemisphere


def test_feasibility_stroke_agrees_with_ik():
    rng = np.random.default_rng(6)
    a, b = rng.uniform(-1.5, 1.5, (2, 5000))
    fz = mech.feasibility(a, b, PAPER)
    l1 = np.array([ik_vector_form(x, y, PAPER) for x, y in zip(a, b)])
    np.testing.assert_array_equal(fz.stroke, (l1 >= PAPER.l1_min) & (l1 <= PAPER.l1_max))
    assert fz.ok.any() and not fz.ok.all()
    np.testing.assert_array_equal(fz.ok, fz.stroke & fz.alpha & fz.beta & fz.theta & fz.phi
                                  & fz.transmission & fz.wheel_clearance)


# ------------------------------------------------------------------------------ bad input

@pytest.mark.parametrize("call, match", [
    (lambda: mech.inverse_kinematics(np.nan, 0.0, PAPER), "alpha is NaN"),
    (lambda: mech.inverse_kinematics(0.0, np.array([0.0, np.inf]), PAPER), r"beta is NaN or infinite at index \(1,\)"),
    (lambda: mech.inverse_kinematics(1.2, 0.0, PAPER), "l1 outside"),
    (lambda: mech.inverse_kinematics(0.0, 2.0, PAPER), "beta"),
    (lambda: mech.forward_kinematics(30.0, 0.0, PAPER), "l1 = 30 m is not reachable"),
    (lambda: mech.forward_kinematics(np.nan, 0.0, PAPER), "l1 is NaN"),
    (lambda: mech.inverse_dynamics(0.0, 0.0, np.nan, 0, 0, 0, PAPER), "alpha rate is NaN"),
    (lambda: mech.inverse_dynamics(0.0, 0.0, 0, 0, 0, 0, PAPER, f_ext=[0, np.nan, 0]), "f_ext has NaN"),
    (lambda: mech.inverse_dynamics(0.0, 0.0, 0, 0, 0, 0, PAPER, f_ext=[0, 0]), "f_ext must have a last axis"),
    (lambda: mech.inverse_dynamics(1.2, 0.0, 0, 0, 0, 0, PAPER), "infeasible"),
])
def test_bad_input_raises_naming_the_quantity(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_unchecked_ik_returns_values_and_mask():
    l1, _ = mech.inverse_kinematics(np.array([0.0, 1.2]), 0.0, PAPER, check=False)
    assert np.all(np.isfinite(l1))
    np.testing.assert_array_equal(mech.feasibility(np.array([0.0, 1.2]), 0.0, PAPER).ok, [True, False])


# ------------------------------------------------------------------------------ dynamics

def random_states(params, n, rng):
    a, b = feasible_attitudes(params, n, rng)
    da, db = rng.normal(0, 2, (2, n))
    dda, ddb = rng.normal(0, 5, (2, n))
    g = rng.normal(size=(n, 3))
    g *= 9.81 / np.linalg.norm(g, axis=1, keepdims=True)
    load = 10 * params.m + 5
    f = rng.normal(0, load, (n, 3))
    nm = rng.normal(0, load * params.h * 0.1, (n, 3))
    return a, b, da, db, dda, ddb, g, f, nm


def dynamics_mismatch(analytic_params, mujoco_params, n, seed, loads=True):
    """Largest relative difference of (F, M, f_B1) between the analytic model and MuJoCo."""
    rng = np.random.default_rng(seed)
    leg = MujocoLeg(mujoco_params)
    a, b, da, db, dda, ddb, g, f, nm = random_states(analytic_params, n, rng)
    if not loads:
        f, nm = np.zeros_like(f), np.zeros_like(nm)
    w = mech.inverse_dynamics(a, b, da, db, dda, ddb, analytic_params, f_ext=f, n_ext=nm, gravity=g)
    worst = 0.0
    for i in range(n):
        F, M, lam, gap = leg.inverse_dynamics(a[i], b[i], da[i], db[i], dda[i], ddb[i], gravity=g[i],
                                              f_ext=f[i], n_ext=nm[i])
        assert gap < 1e-9 * analytic_params.h
        ref = np.concatenate([[F, M / analytic_params.h], lam])  # M over h: compare in newtons
        got = np.concatenate([[w.F[i], w.M[i] / analytic_params.h], w.f_B1[i]])
        worst = max(worst, np.max(np.abs(got - ref)) / np.max(np.abs(ref)))
    return worst


CASES = {
    "paper": PAPER,
    "paper_c10": PAPER.replace(c=10.0),
    "massless_chain": MASSLESS_CHAIN,
    "massless_chain_c5": MASSLESS_CHAIN.replace(c=5.0),
    "small_full_inertia": SMALL,
    "small_c0": SMALL.replace(c=0.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_inverse_dynamics_matches_mujoco(name):
    params = CASES[name]
    assert dynamics_mismatch(params, params, n=120, seed=hash(name) % 1000) < 1e-6
    assert dynamics_mismatch(params, params, n=20, seed=7, loads=False) < 1e-6


def test_paper_gravity_only_case_matches_mujoco():
    """The §5 case itself: 2 rad/s about X and Y, g = [0, 0, -10], no load."""
    leg = MujocoLeg(PAPER)
    for t in np.linspace(0.0, 0.15, 7):
        F, M, lam, _ = leg.inverse_dynamics(2 * t, 2 * t, 2, 2, 0, 0)
        w = mech.inverse_dynamics(2 * t, 2 * t, 2, 2, 0, 0, PAPER)
        np.testing.assert_allclose([w.F, w.M], [F, M], rtol=1e-9)
        np.testing.assert_allclose(w.f_B1, lam, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("field, value", [
    ("m1", 1.01), ("m2", 1.01), ("e1", 5.05), ("e2", 5.05), ("I1", 0.505), ("I2", 0.505),
    ("m", 1.01), ("Ip", 0.808), ("screw_armature", 0.1), ("drive_armature", 0.1), ("c", 1.1), ("r", 2.02), ("R", math.sqrt(104) * 1.01), ("h", 10.1),
])
def test_dynamics_check_catches_a_perturbed_parameter(field, value):
    """Each mass property and dimension matters: a 1 % change is caught, ten times the tolerance.

    The base case has c != 0: with the platform's centre of mass at O its mass cannot show.
    """
    base = PAPER.replace(c=1.0)
    perturbed = base.replace(**{field: value})
    assert dynamics_mismatch(base, perturbed, n=20, seed=8) > 1e-5


def test_massless_chain_obeys_virtual_power():
    """[tau_alpha, tau_beta] = J^T [F, M], J = [[dl1/dalpha, dl1/dbeta], [0, 1]] (docs/mechanism.md §5)."""
    rng = np.random.default_rng(9)
    leg = MujocoLeg(MASSLESS_CHAIN)
    a, b, da, db, dda, ddb, g, f, nm = random_states(MASSLESS_CHAIN, 30, rng)
    w = mech.inverse_dynamics(a, b, da, db, dda, ddb, MASSLESS_CHAIN, f_ext=f, n_ext=nm, gravity=g)
    eps = 1e-6
    for i in range(30):
        # platform-side generalised forces from MuJoCo (chain bodies carry ~1e-12 kg)
        leg.inverse_dynamics(a[i], b[i], da[i], db[i], dda[i], ddb[i], gravity=g[i])
        tau = leg.data.qfrc_inverse.copy()
        import mujoco
        qext = np.zeros(leg.model.nv)
        mujoco.mj_applyFT(leg.model, leg.data, f[i], nm[i], leg.data.site(leg.names.p).xpos,
                          leg.model.body(leg.names.platform).id, qext)
        tau = (tau - qext)[[leg.dof["alpha"], leg.dof["beta"]]]
        l1 = lambda x, y: mech.inverse_kinematics(x, y, MASSLESS_CHAIN)[0]  # noqa: E731
        J = np.array([[(l1(a[i] + eps, b[i]) - l1(a[i] - eps, b[i])) / (2 * eps),
                       (l1(a[i], b[i] + eps) - l1(a[i], b[i] - eps)) / (2 * eps)], [0.0, 1.0]])
        np.testing.assert_allclose(J.T @ [w.F[i], w.M[i]], tau, rtol=1e-6, atol=1e-6 * np.abs(tau).max())
        # a massless two-force member: the B1 force is the screw force along the chain
        s1 = mech.chain_kinematics(a[i], b[i], 0, 0, params=MASSLESS_CHAIN).S1
        np.testing.assert_allclose(w.f_B1[i], w.F[i] * s1, atol=1e-9 * abs(w.F[i]) + 1e-12)


def test_dynamics_is_affine_in_acceleration_and_load():
    """What the environment's limiter relies on: F, M are affine in (ddalpha, ddbeta, f_ext)."""
    rng = np.random.default_rng(10)
    a, b, da, db, dda, ddb, g, f, nm = random_states(SMALL, 50, rng)
    w0 = mech.inverse_dynamics(a, b, da, db, 0 * dda, 0 * ddb, SMALL, gravity=g)
    w1 = mech.inverse_dynamics(a, b, da, db, dda, ddb, SMALL, gravity=g)
    w2 = mech.inverse_dynamics(a, b, da, db, 2 * dda, 2 * ddb, SMALL, gravity=g)
    np.testing.assert_allclose(w2.F - w1.F, w1.F - w0.F, atol=1e-9 * np.abs(w1.F).max())
    np.testing.assert_allclose(w2.M - w1.M, w1.M - w0.M, atol=1e-9 * np.abs(w1.M).max())


def test_broadcasting_matches_one_by_one():
    """A batch and its states one at a time give the same numbers, in the broadcast shapes."""
    rng = np.random.default_rng(11)
    n = 40
    a, b, da, db, dda, ddb, g, f, nm = random_states(SMALL, n, rng)
    batch = mech.inverse_dynamics(a, b, da, db, dda, ddb, SMALL, f_ext=f, n_ext=nm, gravity=g)
    for i in range(n):
        one = mech.inverse_dynamics(a[i], b[i], da[i], db[i], dda[i], ddb[i], SMALL, f_ext=f[i], n_ext=nm[i], gravity=g[i])
        assert one.F.shape == () and one.f_B1.shape == (3,)
        np.testing.assert_allclose([one.F, one.M], [batch.F[i], batch.M[i]], rtol=1e-12)
        np.testing.assert_allclose(one.f_B1, batch.f_B1[i], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(one.n_A1, batch.n_A1[i], rtol=1e-12, atol=1e-12)
    grid = mech.inverse_dynamics(a[:8].reshape(2, 4), b[:8].reshape(2, 4), 0, 0, 0, 0, SMALL)
    assert grid.F.shape == (2, 4) and grid.f_B1.shape == (2, 4, 3)
    assert mech.feasibility(a[:6].reshape(2, 3), 0.0, SMALL).ok.shape == (2, 3)


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_equations_match_the_vector_form_reference(name):
    """The compiled one-leg equations (envs/mechanism/kernels.py) against the same equations
    written as 3-vector algebra on arrays (tests/reference_mechanism.py): kinematics, dynamics
    with loads and any gravity, and every limit of the feasible set."""
    import reference_mechanism as ref

    params = CASES[name]
    rng = np.random.default_rng(12)
    a, b, da, db, dda, ddb, g, f, nm = random_states(params, 200, rng)
    w = mech.inverse_dynamics(a, b, da, db, dda, ddb, params, f_ext=f, n_ext=nm, gravity=g)
    F, M, lam, n_A1, _ = ref.inverse_dynamics(a, b, da, db, dda, ddb, params, f_ext=f, n_ext=nm, gravity=g)
    scale = np.abs(F).max() + np.abs(M).max() / params.h
    np.testing.assert_allclose(w.F, F, atol=1e-11 * scale)
    np.testing.assert_allclose(w.M, M, atol=1e-11 * scale * params.h)
    np.testing.assert_allclose(w.f_B1, lam, atol=1e-11 * scale)
    np.testing.assert_allclose(w.n_A1, n_A1, atol=1e-11 * scale * params.h)
    k = mech.chain_kinematics(a, b, da, db, dda, ddb, params=params)
    r = ref.kinematics(a, b, da, db, dda, ddb, params)
    for got, key in ((k.l1, "l1"), (k.l1_dot, "l1d"), (k.l1_ddot, "l1dd"), (k.theta_dot, "thd"),
                     (k.phi_dot, "phid"), (k.theta_ddot, "thdd"), (k.phi_ddot, "phidd"), (k.S1, "S"),
                     (k.P, "P"), (k.B1, "B1"), (k.V_B1, "V"), (k.a_B1, "a"), (k.omega, "w"), (k.omega_dot, "dw"),
                     (k.omega_chain, "w1"), (k.omega_chain_dot, "dw1")):
        np.testing.assert_allclose(got, r[key], rtol=1e-11, atol=1e-11 * (1 + np.abs(r[key]).max()), err_msg=key)
    # the feasible set over the whole joint box, limit by limit
    ga, gb = np.meshgrid(np.linspace(*params.alpha_limits, 61) * 1.1, np.linspace(*params.beta_limits, 61) * 1.1)
    got, want = mech.feasibility(ga, gb, params), ref.feasibility(ga, gb, params)
    for limit in got._fields:
        np.testing.assert_array_equal(getattr(got, limit), want[limit], err_msg=limit)


@pytest.mark.parametrize("field, value", [("m", 1.01), ("e1", 5.05), ("Ip", 0.808), ("R", math.sqrt(104) * 1.01)])
def test_vector_form_comparison_catches_a_perturbed_parameter(field, value):
    """The comparison above is sharp: a reference fed a leg with one parameter 1 % off disagrees."""
    import reference_mechanism as ref

    base = PAPER.replace(c=1.0)
    rng = np.random.default_rng(13)
    a, b, da, db, dda, ddb, g, f, nm = random_states(base, 50, rng)
    w = mech.inverse_dynamics(a, b, da, db, dda, ddb, base, f_ext=f, n_ext=nm, gravity=g)
    F, M, *_ = ref.inverse_dynamics(a, b, da, db, dda, ddb, base.replace(**{field: value}), f_ext=f, n_ext=nm, gravity=g)
    assert max(np.abs(w.F - F).max() / np.abs(F).max(), np.abs(w.M - M).max() / np.abs(M).max()) > 1e-5
