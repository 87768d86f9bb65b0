"""Reproduce Figs. 7-9 of the RUPU-RUPR leg paper (§5 simulation case) as PNG files.

Run from the repository root::

    python docs/paper_figures.py --out docs/figures

It writes ``fig7_kinematics.png`` (kinematics), ``fig8_workspace.png`` (workspace of the wheel
centre) and ``fig9_dynamics.png`` (screw force, RUPU torque, RUPR chain constraint torque) into the
``--out`` folder (default ``docs/figures`` under the repository root; created if missing) and prints
one summary line per figure.

Every curve comes from :mod:`wheelleg.envs.mechanism` evaluated on whole arrays of time samples,
for ``LegParams.paper()`` (docs/mechanism.md §6): the platform turns at 2 rad/s about X and about Y,
``alpha(t) = beta(t) = 2 t``, zero angular accelerations, gravity ``params.gravity`` =
[0, 0, -10] m/s², no external load. Time runs from 0 up to just before the attitude first leaves
the feasible set (:func:`~wheelleg.envs.mechanism.feasibility`); that exit time is printed.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from wheelleg.envs.mechanism import (  # noqa: E402
    ChainKinematics,
    LegParams,
    LegWrench,
    chain_kinematics,
    feasibility,
    inverse_dynamics,
    sample_workspace,
    wheel_centre,
)

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO_ROOT / "docs" / "figures"

RATE = 2.0
"""Platform turn rate about X (alpha) and about Y (beta), rad/s (paper §5)."""
N_TIME = 400
N_WORKSPACE = 121
DPI = 120
LIMIT_NAMES = ("stroke", "alpha", "beta", "theta", "phi", "transmission", "wheel_clearance")


def attitude(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The §5 motion: alpha(t) = beta(t) = RATE * t, rad."""
    return RATE * t, RATE * t


def feasible_until(params: LegParams, t_max: float = 10.0, n: int = 20001,
                   tol: float = 1e-10) -> tuple[float, list[str]]:
    """First time the §5 motion leaves the feasible set, and the limits violated there.

    A vectorised scan over ``[0, t_max]`` brackets the exit; bisection then refines it to ``tol``.
    Returns ``(t_exit, names)``: the last feasible time found (just before the exit) and the names
    of the :class:`~wheelleg.envs.mechanism.Feasibility` masks that fail just after it.
    """
    t = np.linspace(0.0, t_max, n)
    ok = feasibility(*attitude(t), params).ok
    if not ok[0]:
        raise ValueError("the §5 motion starts outside the feasible set")
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return t_max, []
    lo, hi = float(t[bad[0] - 1]), float(t[bad[0]])
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if bool(feasibility(*attitude(np.asarray(mid)), params).ok):
            lo = mid
        else:
            hi = mid
    after = feasibility(*attitude(np.asarray(hi)), params)
    return lo, [name for name in LIMIT_NAMES if not bool(getattr(after, name))]


def _label(ax: Axes, title: str, ylabel: str, xlabel: str = "t (s)") -> None:
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _equal_3d(ax, points: np.ndarray) -> None:
    """Equal scale on the three axes of a 3D plot spanning ``points`` (k, 3)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def plot_kinematics(t: np.ndarray, kin: ChainKinematics, params: LegParams, path: Path) -> None:
    """Paper Fig. 7: trajectories, platform and B1 velocities, chain rates, A1 joint angles."""
    fig = plt.figure(figsize=(16, 9.5))
    fig.suptitle("Paper Fig. 7 — numerical simulation results of kinematics "
                 r"($\alpha=\beta=2t$ rad, LegParams.paper())", fontsize=13)
    O = np.zeros(3)
    A1 = np.array([0.0, -params.R, 0.0])

    ax = fig.add_subplot(2, 3, 1, projection="3d", computed_zorder=False)
    ax.plot(*kin.P.T, color="C0", lw=2.5, label="wheel centre P")
    ax.plot(*kin.B1.T, color="C1", lw=2.5, label="B1")
    ax.scatter(*np.stack([kin.P[0], kin.B1[0]]).T, color="k", marker="o", s=12, label="t = 0")
    for i, style in ((0, ":"), (-1, "--")):
        ax.plot(*np.stack([O, kin.P[i]]).T, color="0.5", ls=style, lw=1)
        ax.plot(*np.stack([A1, kin.B1[i]]).T, color="C3", ls=style, lw=1)
    ax.scatter(*O, color="k", s=30)
    ax.scatter(*A1, color="C3", s=30)
    ax.text(*O, "  O", fontsize=9)
    ax.text(*A1, "  A1", fontsize=9)
    ax.plot([], [], color="C3", ls=":", lw=1, label="chain A1B1 at start (:) / end (--)")
    _equal_3d(ax, np.vstack([O, A1, kin.P, kin.B1]))
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    ax.set_title("(a) trajectories of P and B1", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2)

    ax = fig.add_subplot(2, 3, 2)
    for j, name in enumerate("xyz"):
        ax.plot(t, kin.omega[:, j], label=rf"$\omega_{name}$")
    _label(ax, "(b) platform angular velocity", r"$\omega$ (rad/s)")
    ax.legend(fontsize=8)

    ax = fig.add_subplot(2, 3, 3)
    for j, name in enumerate("xyz"):
        ax.plot(t, kin.V_B1[:, j], label=f"$V_{{B1,{name}}}$")
    ax.plot(t, np.linalg.norm(kin.V_B1, axis=1), "k--", lw=1, label=r"$|V_{B1}|$")
    _label(ax, "(c) velocity of B1", r"$V_{B1}$ (m/s)")
    ax.legend(fontsize=8)

    ax = fig.add_subplot(2, 3, 4)
    ax.plot(t, kin.l1_dot, color="C0")
    _label(ax, r"(d) chain extension rate $\dot l_1$", r"$\dot l_1$ (m/s)")

    ax = fig.add_subplot(2, 3, 5)
    ax.plot(t, kin.l1_ddot, color="C1")
    _label(ax, r"(e) chain extension acceleration $\ddot l_1$", r"$\ddot l_1$ (m/s$^2$)")

    ax = fig.add_subplot(2, 3, 6)
    ax.plot(t, np.degrees(kin.theta), label=r"$\theta$ (about X)")
    ax.plot(t, np.degrees(kin.phi), label=r"$\varphi$ (about rotated Y)")
    _label(ax, r"(f) A1 universal-joint angles $\theta$, $\varphi$", "angle (deg)")
    ax.legend(fontsize=8)

    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_workspace(ws: dict[str, np.ndarray], params: LegParams, alpha: np.ndarray,
                   beta: np.ndarray, path: Path) -> None:
    """Paper Fig. 8: reachable wheel centres (a patch of the sphere of radius h) and the (alpha, beta) region."""
    fig = plt.figure(figsize=(14, 6.2))
    fig.suptitle(f"Paper Fig. 8 — workspace of the wheel centre P (LegParams.paper(), "
                 f"{ws['alpha'].shape[0]}×{ws['alpha'].shape[1]} attitude grid)", fontsize=13)
    P = ws["P"]

    ax = fig.add_subplot(1, 2, 1, projection="3d", computed_zorder=False)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    h = params.h
    ax.plot_wireframe(h * np.cos(u) * np.sin(v), h * np.sin(u) * np.sin(v), h * np.cos(v),
                      color="0.8", lw=0.4)
    sc = ax.scatter(*P.T, c=P[:, 2], cmap="viridis", s=2, depthshade=False)
    path_P = wheel_centre(alpha, beta, params)
    ax.plot(*path_P.T, color="r", lw=3, label=r"§5 path of P ($\alpha=\beta=2t$)")
    ax.scatter(0, 0, 0, color="k", s=20)
    ax.text(0, 0, 0, "  O", fontsize=9)
    _equal_3d(ax, np.array([[-h, -h, -h], [h, h, h]]))
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    ax.set_title(f"(a) reachable P: {len(P)} points on the sphere |OP| = h = {h:g} m", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.1, label="Z of P (m)")

    ax = fig.add_subplot(1, 2, 2)
    l1 = np.asarray(feasibility(ws["alpha"], ws["beta"], params).l1)
    mesh = ax.pcolormesh(np.degrees(ws["alpha"]), np.degrees(ws["beta"]),
                         np.ma.masked_where(~ws["feasible"], l1), cmap="plasma", shading="auto")
    ax.contour(np.degrees(ws["alpha"]), np.degrees(ws["beta"]), ws["feasible"].astype(float),
               levels=[0.5], colors="k", linewidths=1)
    ax.plot(np.degrees(alpha), np.degrees(beta), "c-", lw=2, label=r"§5 path $\alpha=\beta=2t$")
    fig.colorbar(mesh, ax=ax, label=r"$l_1$ (m)")
    ax.set_xlim(np.degrees(params.alpha_limits))
    ax.set_ylim(np.degrees(params.beta_limits))
    _label(ax, r"(b) feasible attitudes coloured by $l_1$ (white: infeasible)",
           r"$\beta$ (deg)", r"$\alpha$ (deg)")
    ax.legend(fontsize=8, loc="upper right")

    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_dynamics(t: np.ndarray, wr: LegWrench, path: Path) -> None:
    """Paper Fig. 9: RUPR screw force F, RUPU torque M, RUPR chain constraint torque n_A1."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    fig.suptitle("Paper Fig. 9 — numerical simulation results of dynamics "
                 r"($\alpha=\beta=2t$ rad, g = [0, 0, -10] m/s$^2$, no external load)", fontsize=13)
    ax = axes[0]
    ax.plot(t, wr.F, color="C0")
    _label(ax, "(a) RUPR chain driving (screw) force F", "F (N)")
    ax = axes[1]
    ax.plot(t, wr.M, color="C1")
    _label(ax, "(b) RUPU chain driving torque M", "M (N·m)")
    ax = axes[2]
    for j, name in enumerate("xyz"):
        ax.plot(t, wr.n_A1[:, j], label=f"$n_{{A1,{name}}}$")
    ax.plot(t, np.linalg.norm(wr.n_A1, axis=1), "k--", lw=1.2, label=r"$|n_{A1}|$")
    _label(ax, "(c) RUPR chain constraint torque at A1", r"$n_{A1}$ (N·m)")
    ax.legend(fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="output folder for the PNG files (default: docs/figures in the repo)")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)

    params = LegParams.paper()
    t_exit, violated = feasible_until(params)
    alpha_exit = RATE * t_exit
    print(f"feasible until t = {t_exit:.6f} s (alpha = beta = {alpha_exit:.6f} rad = "
          f"{np.degrees(alpha_exit):.3f} deg); then violated: {', '.join(violated) or 'none'}")
    t = np.linspace(0.0, t_exit, N_TIME)
    alpha, beta = attitude(t)
    assert np.all(feasibility(alpha, beta, params).ok)

    kin = chain_kinematics(alpha, beta, RATE, RATE, 0.0, 0.0, params=params)
    path7 = out / "fig7_kinematics.png"
    plot_kinematics(t, kin, params, path7)
    print(f"{path7}: t in [0, {t[-1]:.4f}] s, {t.size} samples; l1 {kin.l1[0]:.4f} -> "
          f"{kin.l1[-1]:.4f} m; l1_dot in [{kin.l1_dot.min():.4f}, {kin.l1_dot.max():.4f}] m/s; "
          f"l1_ddot in [{kin.l1_ddot.min():.4f}, {kin.l1_ddot.max():.4f}] m/s^2; "
          f"max |V_B1| {np.linalg.norm(kin.V_B1, axis=1).max():.4f} m/s; "
          f"theta {np.degrees(kin.theta[0]):.2f} -> {np.degrees(kin.theta[-1]):.2f} deg, "
          f"phi {np.degrees(kin.phi[0]):.2f} -> {np.degrees(kin.phi[-1]):.2f} deg")

    ws = sample_workspace(params, n=N_WORKSPACE)
    path8 = out / "fig8_workspace.png"
    plot_workspace(ws, params, alpha, beta, path8)
    P = ws["P"]
    feas_a, feas_b = ws["alpha"][ws["feasible"]], ws["beta"][ws["feasible"]]
    radius = np.linalg.norm(P, axis=1)
    print(f"{path8}: {len(P)} of {ws['feasible'].size} grid attitudes feasible; "
          f"alpha in [{np.degrees(feas_a.min()):.1f}, {np.degrees(feas_a.max()):.1f}] deg, "
          f"beta in [{np.degrees(feas_b.min()):.1f}, {np.degrees(feas_b.max()):.1f}] deg; "
          f"|OP| in [{radius.min():.6f}, {radius.max():.6f}] m; "
          f"P_z in [{P[:, 2].min():.3f}, {P[:, 2].max():.3f}] m")

    wr = inverse_dynamics(alpha, beta, RATE, RATE, 0.0, 0.0, params)
    path9 = out / "fig9_dynamics.png"
    plot_dynamics(t, wr, path9)
    n_norm = np.linalg.norm(wr.n_A1, axis=1)
    print(f"{path9}: t in [0, {t[-1]:.4f}] s; F {wr.F[0]:.3f} -> {wr.F[-1]:.3f} N, "
          f"max |F| {np.abs(wr.F).max():.3f} N; M {wr.M[0]:.3f} -> {wr.M[-1]:.3f} N·m, "
          f"max |M| {np.abs(wr.M).max():.3f} N·m; max |n_A1| {n_norm.max():.3f} N·m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
