"""Timestep and solver study: does the chosen physics step (0.004 s, Euler, loop solref
0.008) hold up against a fine reference, and what do the alternatives cost or break?

Run from the repository root (one process, about a minute):

    .venv/bin/python tests/benchmarks/timestep_study.py

Not a pytest test (pytest collects only ``test_*.py``). Every setting keeps the control period at
``CONTROL_DT`` = ``RobotParams().sim.control_period`` (0.02 s): ``n_substeps = round(0.02 / timestep)``
physics steps per control step, ``LegCommander(robot, n_substeps * timestep)``. Settings
(everything else ``RobotParams()``, whose wheels carry the drive motor's inertia,
``RobotParams.wheel_armature``):

* timestep 0.0005 (the reference), 0.001, 0.002, 0.004 (chosen), 0.005 s with the default solver
  (``euler``, loop-closure solref (0.008, 1.0));
* at 0.004 s: integrator ``implicitfast``; loop solref (0.02, 1.0) (MuJoCo's default stiffness);
* at 0.002 s: loop solref (0.004, 1.0) (the same "time constant = 2 timesteps" rule);
* extra rows at 0.004 s with ``RK4``, and RK4 at 3 and 2 substeps per control step (0.0067,
  0.010 s), to see what accuracy at fewer substeps would cost (RK4 evaluates the dynamics four
  times per step).

Scenario B is also run once at 0.00025 s to show how far the 0.0005 s reference itself is from
converged (the "reference check" line).

MuJoCo clamps a solref time constant to at least 2 timesteps (``refsafe``, on by default), so at
0.005 s the default solref 0.008 is in effect 0.010 s: the "eff. solref" column shows the time
constant actually used.

Scenarios per setting:

A. *random commands*: ``A_CONTROL_STEPS`` = 2000 control steps (40 s) on flat ground from the
   stance, new attitude targets for every leg (uniform in ``RobotParams().leg.alpha_limits`` /
   ``beta_limits``) and new differential speeds (uniform in ±``wheel_speed_max``) every 5 control
   steps; one fixed random sequence (seed ``SEED``) for all settings. Recorded: the largest loop
   gap (``RobotModel.loop_gap``, sampled after every physics step), MuJoCo warnings
   (``data.warning[i].number``) and the largest |qvel| of any dof.
B. *step climb*: legs held at the stance by the pipeline, both differentials at 8 rad/s, into a
   0.10 m step whose edge is 0.5 m ahead (as ``policies.scripted.legs_locked_step_climb``), for
   4 s (the run goes on after the climb so that whole trajectories are compared). Recorded: trunk
   (x, z) at every control step, its largest distance from the 0.0005 s reference run at the same
   instants, the time at which ``on_top_of_step`` first holds, and the largest loop gap.
C. *wall clock* of scenario A: ``steps/s`` is physics steps per second of time spent inside
   ``mj_step`` alone; ``sim-s/wall-s`` is simulated seconds per wall second of the whole scenario
   (command pipeline, set-point ramps and ``mj_step``; the study's own bookkeeping - loop gap,
   warning and NaN checks - is timed separately and left out); ``phys sim-s/s`` is steps/s times
   the timestep. Fastest of ``TIMING_REPEATS`` runs of A.

A run is marked ``diverged`` when it raises, when its state turns non-finite, when MuJoCo flags
a bad qpos / qvel / qacc (it then resets the state by itself), or when some |qvel| exceeds
``QVEL_BLOWUP``; its row shows what was measured up to that point.

Two conclusion lines each pick the largest timestep whose runs pass: no divergence and no
warnings in A or B, A gap < ``GAP_LIMIT_MM``, the same climb outcome as the reference, and

* *brief*: B deviation (trunk distance at the same instants) < ``DEVIATION_LIMIT_MM``;
* *shape*: B dz (height error at the same instants) and B path (distance between the two trunk
  paths in the x-z plane, timing left out) both < ``DEVIATION_LIMIT_MM``. The same-instant
  deviation is almost all along-track: each wheel's impact on the step edge costs a little
  timestep-dependent forward progress, which the run then carries as a constant lag.
"""

from __future__ import annotations

import os

# one core: keep BLAS/OpenMP pools to one thread (must happen before numpy is imported)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field, replace  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from wheelleg.envs.control.commander import LegCommander  # noqa: E402
from wheelleg.envs.robot.model import RobotModel  # noqa: E402
from wheelleg.envs.robot.params import RobotParams  # noqa: E402
from wheelleg.envs.robot.terrain import Terrain  # noqa: E402
from wheelleg.envs.tasks.step_climb import on_top_of_step  # noqa: E402

CONTROL_DT = RobotParams().sim.control_period
"""Control period of every setting, s."""
SEED = 0
A_CONTROL_STEPS = 2000
"""Scenario A length in control steps (40 s)."""
A_HOLD = 5
"""Control steps between new random targets in scenario A."""
B_DURATION = 4.0
"""Scenario B length, s."""
B_WHEEL_SPEED = 8.0
"""Differential (carrier) speed in scenario B, rad/s."""
B_STEP_DISTANCE = 0.5
"""Distance from x = 0 to the step's edge, m."""
B_STEP_HEIGHT = 0.10
"""Step height, m."""
GAP_LIMIT_MM = 1.0
DEVIATION_LIMIT_MM = 5.0
TIMING_REPEATS = 2
"""Scenario A is run this many times per setting; the wall-clock columns are the fastest run
(the runs are deterministic: the other columns are the same in each)."""
QVEL_BLOWUP = 1.0e4
"""|qvel| above this (rad/s or m/s) counts as divergence."""

_BAD_STATE = {mujoco.mjtWarning.mjWARN_BADQPOS.value, mujoco.mjtWarning.mjWARN_BADQVEL.value,
              mujoco.mjtWarning.mjWARN_BADQACC.value}
_N_WARNING = mujoco.mjtWarning.mjNWARNING.value


@dataclass(frozen=True)
class Setting:
    name: str
    timestep: float
    integrator: str | None = None
    """None: the default of ``SimParams``."""
    loop_solref: tuple[float, float] | None = None
    """None: the default of ``SimParams``."""

    def params(self) -> RobotParams:
        p = RobotParams()
        changes = {"timestep": self.timestep}
        if self.integrator is not None:
            changes["integrator"] = self.integrator
        if self.loop_solref is not None:
            changes["loop_solref"] = self.loop_solref
        return p.replace(sim=replace(p.sim, **changes))

    @property
    def n_substeps(self) -> int:
        return round(CONTROL_DT / self.timestep)


SETTINGS = (
    Setting("dt 0.5 ms (reference)", 0.0005),
    Setting("dt 1 ms", 0.001),
    Setting("dt 2 ms", 0.002),
    Setting("dt 4 ms (chosen)", 0.004),
    Setting("dt 5 ms", 0.005),
    Setting("dt 4 ms, implicitfast", 0.004, integrator="implicitfast"),
    Setting("dt 4 ms, solref 0.02", 0.004, loop_solref=(0.02, 1.0)),
    Setting("dt 2 ms, solref 0.004", 0.002, loop_solref=(0.004, 1.0)),
    Setting("dt 4 ms, RK4", 0.004, integrator="RK4"),
    Setting("dt 6.7 ms, RK4", CONTROL_DT / 3, integrator="RK4"),
    Setting("dt 10 ms, RK4", 0.010, integrator="RK4"),
)


@dataclass
class RunResult:
    """What one scenario run measured (up to the divergence, if any)."""

    max_gap_m: float = 0.0
    max_qvel: float = 0.0
    max_qvel_dof: str = ""
    warnings: dict[str, int] = field(default_factory=dict)
    diverged: str = ""
    """Empty, or why the run was stopped."""
    control_steps: int = 0
    physics_steps: int = 0
    sim_time: float = 0.0
    wall_total: float = 0.0
    wall_physics: float = 0.0
    wall_bookkeeping: float = 0.0
    trunk_xz: np.ndarray | None = None
    """(control steps, 2) trunk x, z after each control step, m (scenario B)."""
    climb_time: float | None = None

    def warning_text(self) -> str:
        return ",".join(f"{k.removeprefix('mjWARN_')}:{v}" for k, v in self.warnings.items()) or "0"


def _dof_name(model: mujoco.MjModel, dof: int) -> str:
    j = int(model.dof_jntid[dof])
    name = model.joint(j).name
    if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
        name += "[" + ("x", "y", "z", "wx", "wy", "wz")[dof - model.jnt_dofadr[j]] + "]"
    return name


def _run(setting: Setting, terrain: Terrain, n_control: int, commands, *, record_trunk: bool = False,
         step_edge: tuple[float, float] | None = None) -> RunResult:
    """Run ``n_control`` control steps from the stance; ``commands(k, data, robot)`` returns the
    (alpha, beta) targets of control step k and may set the differential speeds."""
    res = RunResult()
    trunk = []
    t_start = time.perf_counter()
    try:
        robot = RobotModel.build(setting.params(), terrain)
        m = robot.model
        data = mujoco.MjData(m)
        robot.set_stance(data, robot.params.stance_alpha)
        n_sub = setting.n_substeps
        cmd = LegCommander(robot, n_sub * m.opt.timestep)
        cmd.reset(data)
        t_start = time.perf_counter()
        for k in range(n_control):
            alpha_t, beta_t = commands(k, data, robot)
            cmd.command(data, alpha_t, beta_t)
            cmd.start_period(data, n_sub)
            for _ in range(n_sub):
                t0 = time.perf_counter()
                mujoco.mj_step(m, data)
                t1 = time.perf_counter()
                res.wall_physics += t1 - t0
                res.physics_steps += 1
                # site_xpos is from this step's forward pass (the state before the integration)
                res.max_gap_m = max(res.max_gap_m, float(np.max(robot.loop_gap(data))))
                res.wall_bookkeeping += time.perf_counter() - t1
            t1 = time.perf_counter()
            res.control_steps = k + 1
            res.sim_time = data.time
            bad = False
            for w in range(_N_WARNING):
                n = int(data.warning[w].number)
                if n:
                    res.warnings[mujoco.mjtWarning(w).name] = n
                    bad |= w in _BAD_STATE
            if bad:
                res.diverged = "bad state (MuJoCo reset it)"
            elif not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
                res.diverged = "non-finite state"
            else:
                v = np.abs(data.qvel)
                j = int(np.argmax(v))
                if v[j] > res.max_qvel:
                    res.max_qvel, res.max_qvel_dof = float(v[j]), _dof_name(m, j)
                if res.max_qvel > QVEL_BLOWUP:
                    res.diverged = f"|qvel| > {QVEL_BLOWUP:g}"
                if not np.isfinite(res.max_gap_m):
                    res.diverged = "non-finite loop gap"
            if res.diverged:
                # MuJoCo's reset on a bad state also set data.time back to 0
                res.sim_time = (k + 1) * n_sub * m.opt.timestep
                break
            if record_trunk:
                trunk.append((data.qpos[0], data.qpos[2]))
            if step_edge is not None and res.climb_time is None and on_top_of_step(robot, data, *step_edge):
                res.climb_time = data.time
            res.wall_bookkeeping += time.perf_counter() - t1
    except Exception as e:  # noqa: BLE001 - a diverged run must not stop the study
        res.diverged = f"{type(e).__name__}: {e}"
    res.wall_total = time.perf_counter() - t_start
    if record_trunk:
        res.trunk_xz = np.array(trunk, dtype=float).reshape(-1, 2)
    return res


def random_command_sequence(seed: int = SEED):
    """The scenario A targets: (alpha (n, 4), beta (n, 4), differential speeds (n, 2)) per hold."""
    p = RobotParams()
    rng = np.random.default_rng(seed)
    n = math.ceil(A_CONTROL_STEPS / A_HOLD)
    alpha = rng.uniform(*p.leg.alpha_limits, size=(n, 4))
    beta = rng.uniform(*p.leg.beta_limits, size=(n, 4))
    vmax = p.actuators.wheel_speed_max
    diff = rng.uniform(-vmax, vmax, size=(n, 2))
    return alpha, beta, diff


def scenario_a(setting: Setting, sequence) -> RunResult:
    alpha, beta, diff = sequence

    def commands(k, data, robot):
        j = k // A_HOLD
        data.ctrl[robot.act_diff] = diff[j]
        return alpha[j], beta[j]

    return _run(setting, Terrain.flat(), A_CONTROL_STEPS, commands)


def scenario_b(setting: Setting) -> RunResult:
    def commands(k, data, robot):
        data.ctrl[robot.act_diff] = B_WHEEL_SPEED
        return robot.params.stance_alpha, 0.0

    n = round(B_DURATION / CONTROL_DT)
    return _run(setting, Terrain.step_up(distance=B_STEP_DISTANCE, height=B_STEP_HEIGHT), n, commands,
                record_trunk=True, step_edge=(B_STEP_DISTANCE, B_STEP_HEIGHT))


def _overlap_path_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Largest distance from the points of path ``p`` (within ``q``'s x range) to polyline ``q``."""
    p = p[(p[:, 0] >= q[:, 0].min()) & (p[:, 0] <= q[:, 0].max())]
    if len(p) == 0 or len(q) < 2:
        return float("nan")
    a, ab = q[:-1], q[1:] - q[:-1]
    t = np.einsum("ijk,jk->ij", p[:, None, :] - a[None], ab) / np.maximum(np.einsum("jk,jk->j", ab, ab), 1e-300)
    foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return float(np.max(np.min(np.linalg.norm(foot - p[:, None, :], axis=2), axis=1)))


def trajectory_errors(run: RunResult, ref: RunResult) -> tuple[float, float, float] | None:
    """Trunk (x, z) errors against the reference, mm: (largest distance at the same control
    instants, largest |z| difference at the same instants, largest distance between the two
    paths in the x-z plane where their x ranges overlap - the climb's shape regardless of timing)."""
    if run.trunk_xz is None or ref.trunk_xz is None or run.diverged or ref.diverged:
        return None
    n = min(len(run.trunk_xz), len(ref.trunk_xz))
    if n < 2:
        return None
    p, q = run.trunk_xz[:n], ref.trunk_xz[:n]
    d = p - q
    path = max(_overlap_path_distance(p, q), _overlap_path_distance(q, p))
    return 1e3 * float(np.max(np.linalg.norm(d, axis=1))), 1e3 * float(np.max(np.abs(d[:, 1]))), 1e3 * path


def effective_solref(setting: Setting) -> float:
    """The loop time constant MuJoCo uses (clamped to >= 2 timesteps unless refsafe is off)."""
    tc = setting.params().sim.loop_solref[0]
    return max(tc, 2 * setting.timestep)


REFERENCE_CHECK = Setting("dt 0.25 ms (B only)", 0.00025)
"""Half the reference timestep, run on scenario B only, to show how far the reference itself is
from converged."""


def _passes(a: RunResult, b: RunResult, errors, ref_b: RunResult, *, shape: bool) -> bool:
    """The pass criteria; ``shape``: judge B by the z and path errors instead of the same-instant one."""
    if a.diverged or b.diverged or a.warnings or b.warnings or errors is None:
        return False
    if not 1e3 * a.max_gap_m < GAP_LIMIT_MM or (b.climb_time is None) != (ref_b.climb_time is None):
        return False
    dev, dz, path = errors
    return (dz < DEVIATION_LIMIT_MM and path < DEVIATION_LIMIT_MM) if shape else dev < DEVIATION_LIMIT_MM


def _conclusion(label: str, results, key: int) -> None:
    passing = [r for r in results[1:] if r[key]]
    if not passing:
        print(f"CONCLUSION ({label}): no setting other than the reference passes.")
        return
    dt_best = max(r[0].timestep for r in passing)
    best = ", ".join(f"'{r[0].name}'" for r in passing if r[0].timestep == dt_best)
    failing = ", ".join(f"'{r[0].name}'" for r in results[1:] if not r[key]) or "none"
    print(f"CONCLUSION ({label}): largest passing timestep {dt_best} s: {best}; failing: {failing}.")
    timed = [r for r in passing if r[4]]
    if timed:  # a larger step is no gain if each step costs more (RK4): rank by simulated s per wall s
        fastest = max(timed, key=lambda r: r[4])
        others = ", ".join(f"'{r[0].name}' {r[4]:.1f}" for r in timed if r is not fastest)
        print(f"  fastest passing setting (scenario A sim-s/wall-s, pipeline included): '{fastest[0].name}' "
              f"{fastest[4]:.1f}; others: {others or 'none'}.")


def main() -> None:
    if hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
        except OSError:
            pass
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}, load average {load}; control period {CONTROL_DT} s")
    d = RobotParams().sim
    print(f"default solver: integrator {d.integrator}, iterations {d.iterations}, loop solref {d.loop_solref}, "
          f"loop solimp {d.loop_solimp}")
    print(f"A: {A_CONTROL_STEPS} control steps ({A_CONTROL_STEPS * CONTROL_DT:g} s) of random targets "
          f"(new every {A_HOLD}), seed {SEED}; B: {B_STEP_HEIGHT} m step at {B_STEP_DISTANCE} m, "
          f"{B_WHEEL_SPEED} rad/s, {B_DURATION} s\n")
    sequence = random_command_sequence()
    rows = []
    for s in SETTINGS:
        print(f"  running {s.name} ...", file=sys.stderr, flush=True)
        a = scenario_a(s, sequence)
        for _ in range(TIMING_REPEATS - 1):
            again = scenario_a(s, sequence)
            if (again.max_gap_m, again.max_qvel, again.sim_time) != (a.max_gap_m, a.max_qvel, a.sim_time):
                print(f"  note: scenario A of '{s.name}' is not deterministic", file=sys.stderr)
            if again.wall_total - again.wall_bookkeeping < a.wall_total - a.wall_bookkeeping:
                a.wall_total, a.wall_bookkeeping = again.wall_total, again.wall_bookkeeping
            a.wall_physics = min(a.wall_physics, again.wall_physics)
        rows.append((s, a, scenario_b(s)))
    print(f"  running {REFERENCE_CHECK.name} ...", file=sys.stderr, flush=True)
    fine_b = scenario_b(REFERENCE_CHECK)
    ref_b = rows[0][2]

    def fmt(x, spec):
        return "n/a" if x is None or not np.isfinite(x) else format(x, spec)

    header = (f"{'setting':<22} {'timestep':>8} {'sub':>3} {'integrator':>12} {'eff.solref':>10} "
              f"{'A gap mm':>9} {'A warnings':>10} {'A max|qvel|':>11} {'B dev mm':>9} {'B dz mm':>8} "
              f"{'B path mm':>9} {'B climbed':>9} {'B gap mm':>8} {'steps/s':>8} {'phys sim-s/s':>12} {'sim-s/wall-s':>12}  status")
    print(header)
    print("-" * len(header))
    results = []
    for s, a, b in rows:
        p = s.params().sim
        err = trajectory_errors(b, ref_b)
        dev, dz, path = err if err is not None else (None, None, None)
        climbed = f"{b.climb_time:.2f} s" if b.climb_time is not None else "no"
        wall = a.wall_total - a.wall_bookkeeping
        rate = a.physics_steps / a.wall_physics if a.wall_physics > 0 else None
        speed = a.sim_time / wall if wall > 0 and a.sim_time > 0 else None
        status = "; ".join(f"{tag} diverged: {r.diverged} at t={r.sim_time:.2f} s"
                           for tag, r in (("A", a), ("B", b)) if r.diverged) or "ok"
        if b.warnings:
            status += f"; B warnings {b.warning_text()}"
        print(f"{s.name:<22} {s.timestep:>8.4f} {s.n_substeps:>3d} {p.integrator:>12} {effective_solref(s):>10.3f} "
              f"{1e3 * a.max_gap_m:>9.3f} {a.warning_text():>10} {a.max_qvel:>11.1f} {fmt(dev, '9.2f'):>9} "
              f"{fmt(dz, '8.2f'):>8} {fmt(path, '9.2f'):>9} {climbed:>9} {1e3 * b.max_gap_m:>8.3f} "
              f"{fmt(rate, '8.0f'):>8} {fmt(rate and rate * s.timestep, '12.1f'):>12} {fmt(speed, '12.2f'):>12}  {status}")
        results.append((s, a, b, err, speed, _passes(a, b, err, ref_b, shape=False),
                        _passes(a, b, err, ref_b, shape=True)))

    print()
    print("columns: A gap = largest loop-closure gap over every physics step of A; B dev = largest trunk (x, z) "
          "distance from the reference at the same control instants; B dz = its z part; B path = largest distance "
          "between the two trunk paths in the x-z plane (timing left out); B climbed = when trunk and all wheels "
          "are up on the step; eff.solref = loop time constant after MuJoCo's clamp to >= 2 timesteps; steps/s and phys sim-s/s = time inside "
          f"mj_step alone, sim-s/wall-s = whole scenario A incl. the command pipeline (fastest of {TIMING_REPEATS} runs).")
    print("largest |qvel| (scenario A, dof): "
          + ", ".join(f"{s.name}: {a.max_qvel:.1f} ({a.max_qvel_dof})" for s, a, *_ in results))
    err = trajectory_errors(ref_b, fine_b)
    if err is not None:
        print(f"reference check: B of '{SETTINGS[0].name}' against '{REFERENCE_CHECK.name}': dev {err[0]:.2f} mm, "
              f"dz {err[1]:.2f} mm, path {err[2]:.2f} mm; climbed at "
              f"{fmt(ref_b.climb_time, '.2f')} / {fmt(fine_b.climb_time, '.2f')} s.")
    else:
        print(f"reference check: '{REFERENCE_CHECK.name}' or the reference diverged ({fine_b.diverged or ref_b.diverged}).")
    for i, (s, a, b, *_) in enumerate(results):
        for t, a2, b2, *_ in results[:i]:
            if (b.trunk_xz is not None and b2.trunk_xz is not None and b.trunk_xz.shape == b2.trunk_xz.shape
                    and np.array_equal(b.trunk_xz, b2.trunk_xz) and a.max_gap_m == a2.max_gap_m
                    and a.max_qvel == a2.max_qvel):
                print(f"'{s.name}' reproduces '{t.name}' exactly (A gap, A qvel and the B trajectory are equal).")
    print(f"criteria (brief): no divergence or warnings in A and B, A gap < {GAP_LIMIT_MM} mm, B dev < "
          f"{DEVIATION_LIMIT_MM} mm, same climb outcome as the reference.")
    _conclusion("brief: B dev", results, 5)
    print(f"criteria (shape): the same, with B dz < {DEVIATION_LIMIT_MM} mm and B path < {DEVIATION_LIMIT_MM} mm "
          f"in place of B dev (the along-track lag that the edge impacts leave is not counted).")
    _conclusion("shape: B dz and B path", results, 6)
    def use(r):  # the largest of the measured/bar ratios of the shape criteria: 1 is the edge
        return max(1e3 * r[1].max_gap_m / GAP_LIMIT_MM, r[3][1] / DEVIATION_LIMIT_MM, r[3][2] / DEVIATION_LIMIT_MM)

    print("  bar use (largest of A gap, B dz, B path over their bars) of the settings passing the shape criteria: "
          + ", ".join(f"'{r[0].name}' {use(r):.2f}" for r in results[1:] if r[6]))
    chosen = next(r for r in results if r[0].name.endswith("(chosen)"))
    ref_speed = results[0][4]
    if chosen[4] and ref_speed:
        print(f"chosen setting {chosen[0].timestep} s runs scenario A at {chosen[4] / ref_speed:.1f}x the reference's "
              f"speed; it {'passes' if chosen[5] else 'fails'} the brief criteria and "
              f"{'passes' if chosen[6] else 'fails'} the shape criteria.")


if __name__ == "__main__":
    main()
