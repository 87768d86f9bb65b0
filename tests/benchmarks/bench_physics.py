"""Raw ``mujoco.mj_step`` rate of the wheel-legged robot next to Gymnasium's Ant, one core.

Run from the repository root:

    .venv/bin/python tests/benchmarks/bench_physics.py              # N = 20000 steps, ~2 min
    .venv/bin/python tests/benchmarks/bench_physics.py --steps 5000 # quicker, noisier

Not a pytest test (pytest collects only ``test_*.py``). In one run on one machine it times
``mujoco.mj_step`` (MuJoCo is single-threaded here: no thread pool is installed; the process is
pinned to one CPU) for

1. ``robot flat``: the robot of :mod:`wheelleg.envs.robot.model` standing on flat ground in its
   stance pose (``set_stance(d, params.stance_alpha)``; the servos hold it, wheels not driven);
2. ``robot step``: the same robot with its front wheels pressed against a 0.1 m step
   (``Terrain.step_up``, edge 5 mm inside the front wheels' leading rim: front wheel centre
   x = hip_x at beta = 0, plus the wheel radius, minus 0.005 m), both differentials driving
   forward at 5 rad/s so the wheel-edge contacts stay loaded. Two rows: ``robot step (build)`` is
   the model of ``RobotModel.build(terrain=Terrain.step_up(...))``, whose blocks ``apply_terrain``
   moves after compiling; ``robot step (spec)`` places the block in the spec before compiling
   (the world body's collision-midphase BVH is computed at compile time, so a block moved
   afterwards can be culled from the collision; the "contacts right after set_stance" lines show
   which model sees the step);
3. ``robot map flat tile`` / ``robot map slope (drive)``: the robot on Traverse's terrain map
   (its 0.1 m heightfield and box pool), standing on a flat tile's platform, and driving at
   5 rad/s up the slope of a slope_up tile of level 5;
4. ``ant zero`` / ``ant rand``: Gymnasium's Ant-v5 model (``gymnasium/envs/mujoco/assets/ant.xml``
   via ``mujoco.MjModel.from_xml_path``), reset to ``qpos0``, zero ctrl / a random ctrl in [-1, 1]
   (seed 0) held constant.

Per case: reset, 500 warm-up steps, then N steps in ONE ``mj_step(m, d, nstep=N)`` call, timed;
best of 5 repeats (each repeat restarts from the same reset, so it is the same trajectory). The
"py-loop" column is the same N steps as N separate ``mj_step`` calls from a Python loop (what an
environment pays per call: the binding's overhead on top), also best of 5. A third untimed pass
reads ``d.nefc`` and ``d.ncon`` after every step for the averages and checks the state.

"sim-s/wall-s" is steps/s times the model's timestep: the robot steps at 0.004 s and the Ant at
0.01 s, so per-step cost and per-simulated-second cost are different comparisons.

The time breakdown uses MuJoCo's own timers (``d.timer[mujoco.mjtTimer.mjTIMER_*]``, on by default
in this MuJoCo; ``duration`` in seconds, ``number`` calls), read over the best timed repeat, as
microseconds per ``mj_step`` and percent of ``mjTIMER_STEP``; indentation shows which timer runs
inside which (``other`` lines: the parent's time not covered by its timed children).
"""

from __future__ import annotations

import os

# one core: keep BLAS/OpenMP pools to one thread (must happen before numpy is imported)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import gc  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Callable  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

WARMUP = 500
REPEATS = 5
STEP_HEIGHT = 0.1
DIFF_SPEED = 5.0
"""Carrier speed command of both differentials in the step case, rad/s."""

T = mujoco.mjtTimer
# (timer, depth): the nesting of MuJoCo's timers inside mj_step (mjTIMER_INVERSE is not used by
# mj_step and is left out)
TIMER_TREE = [
    ("mjTIMER_STEP", 0),
    ("mjTIMER_FORWARD", 1),
    ("mjTIMER_POSITION", 2),
    ("mjTIMER_POS_KINEMATICS", 3),
    ("mjTIMER_POS_INERTIA", 3),
    ("mjTIMER_POS_COLLISION", 3),
    ("mjTIMER_COL_BROAD", 4),
    ("mjTIMER_COL_NARROW", 4),
    ("mjTIMER_POS_MAKE", 3),
    ("mjTIMER_POS_PROJECT", 3),
    ("mjTIMER_VELOCITY", 2),
    ("mjTIMER_ACTUATION", 2),
    ("mjTIMER_CONSTRAINT", 2),
    ("mjTIMER_ADVANCE", 1),
]


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def pin_one_cpu() -> str:
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[-1]})
    return f"pinned to CPU {cpus[-1]} (of {len(cpus)} allowed)"


def enum_name(enum, value) -> str:
    try:
        return enum(int(value)).name
    except ValueError:
        return str(int(value))


@dataclass
class Case:
    name: str
    model: mujoco.MjModel
    reset: Callable[[mujoco.MjData], None]
    """Put ``d`` in the case's initial state (after ``mj_resetData``), ctrl included."""
    check: Callable[[mujoco.MjModel, mujoco.MjData], list[str]] | None = None
    """Extra state lines after the stats pass."""
    results: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    """Case facts for the report (robot model, step edge, ctrl)."""


# ---------------------------------------------------------------------------------------- cases
def step_model_compiled(params, terrain) -> "RobotModel":  # noqa: F821
    """The step model with its block placed in the spec before compiling (not moved afterwards).

    ``RobotModel.build(terrain=...)`` moves the parked block geoms in the compiled model
    (``apply_terrain``); this variant compiles them in place, so every compile-time quantity of
    the world body (its bounding-volume hierarchy for the collision midphase included) matches.
    """
    from wheelleg.envs.robot.model import RobotModel, build_robot_spec
    from wheelleg.envs.robot.terrain import apply_terrain

    spec = build_robot_spec(params)
    for i, blk in enumerate(terrain.blocks):
        g = spec.geom(f"block{i}")
        g.size = [(blk.x_end - blk.x_start) / 2, blk.width / 2, blk.height / 2]
        g.pos = [(blk.x_start + blk.x_end) / 2, 0.0, blk.height / 2]
    model = spec.compile()
    apply_terrain(model, terrain)
    return RobotModel(params, model, False)


def initial_contacts(rm, reset) -> list[str]:
    """Contacts right after the case's reset (set_stance runs mj_forward): pair, count, min dist."""
    m = rm.model
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    reset(d)
    pairs: dict[tuple[str, str], list[float]] = {}
    for i in range(d.ncon):
        key = tuple(sorted((m.geom(d.contact.geom1[i]).name, m.geom(d.contact.geom2[i]).name)))
        pairs.setdefault(key, []).append(float(d.contact.dist[i]))
    return [f"{a}-{b} x{len(v)} (dist {min(v) * 1e3:+.2f} mm)" for (a, b), v in sorted(pairs.items())]


def robot_cases() -> tuple[list[Case], "RobotParams"]:  # noqa: F821
    from wheelleg.envs.robot.model import RobotModel
    from wheelleg.envs.robot.terrain import Terrain

    flat = RobotModel.build(terrain=Terrain.flat())
    P = flat.params
    alpha = P.stance_alpha

    def reset_flat(d):
        flat.set_stance(d, alpha)

    # step edge 5 mm inside the front wheels' leading rim (front wheel centre at x = hip_x, beta = 0)
    edge = P.trunk.hip_x + 0.0 + P.wheel.radius - 0.005
    terrain = Terrain.step_up(distance=edge, height=STEP_HEIGHT)
    built = RobotModel.build(terrain=terrain)
    compiled = step_model_compiled(P, terrain)

    def reset_driving(rm):
        ids = [rm.model.actuator("front_diff").id, rm.model.actuator("rear_diff").id]

        def reset(d):
            rm.set_stance(d, alpha)
            for a in ids:
                d.ctrl[a] = DIFF_SPEED
        return reset

    def check_robot(rm):
        def check(m, d):
            w = d.xpos[rm.wheel_bodies]
            return [f"trunk xyz = ({d.qpos[0]:+.4f}, {d.qpos[1]:+.4f}, {d.qpos[2]:+.4f}) m, "
                    f"trunk speed |v| = {np.linalg.norm(d.qvel[0:3]):.4f} m/s",
                    "wheel centres x (fl fr rl rr) = " + " ".join(f"{x:+.4f}" for x in w[:, 0]) + " m, "
                    "z = " + " ".join(f"{z:+.4f}" for z in w[:, 2]) + " m",
                    "loop gaps (fl fr rl rr) = " + " ".join(f"{g * 1e3:.3f}" for g in rm.loop_gap(d)) + " mm",
                    "wheel spin rates (fl fr rl rr) = " + " ".join(f"{v:+.2f}" for v in d.qvel[rm.dof_wheel])
                    + " rad/s"]
        return check

    # Traverse's ground: the map's 0.1 m heightfield and its box pool, placed for the tile
    import numpy as np_

    from wheelleg.envs.robot.terrain_map import BoxPool, GroundSwitch, TerrainMapParams, generate
    mp = TerrainMapParams()
    tmap = generate(mp, np_.random.default_rng(0))
    on_map = RobotModel.build(terrain=Terrain(surface=tmap), terrain_map=mp)
    pool = BoxPool(on_map.model, tmap)
    switch = GroundSwitch(on_map.model, tmap)

    def reset_map(type_name, drive, plane=False):
        """The robot at the centre of the level-5 tile; ``plane``: with Traverse's GroundSwitch
        (the plane standing in for a flat field or a covering box), else the field and every box."""
        cx, cy = tmap.tile_center(5, type_name)
        ids = [on_map.model.actuator("front_diff").id, on_map.model.actuator("rear_diff").id]

        def reset(d):
            switch.enabled = plane
            switch.update(cx, cy, pool, pool.update(cx, cy))
            on_map.set_stance(d, alpha, trunk_xyz=(cx, cy, P.nominal_ride_height + tmap.start_height(5, type_name)))
            for a in ids:
                d.ctrl[a] = drive
        return reset

    cases = [
        Case("robot flat", flat.model, reset_flat, check_robot(flat), extra=dict(rm=flat)),
        Case("robot step (build)", built.model, reset_driving(built), check_robot(built),
             extra=dict(rm=built, edge=edge)),
        Case("robot step (spec)", compiled.model, reset_driving(compiled), check_robot(compiled),
             extra=dict(rm=compiled, edge=edge)),
        Case("robot map flat tile", on_map.model, reset_map("flat", 0.0), check_robot(on_map), extra=dict(rm=on_map)),
        Case("robot map slope (drive)", on_map.model, reset_map("slope_up", DIFF_SPEED), check_robot(on_map),
             extra=dict(rm=on_map)),
        *(Case(f"robot map {t}{' (plane)' if plane else ''}", on_map.model, reset_map(t, 0.0, plane),
               check_robot(on_map), extra=dict(rm=on_map))
          for t in ("ditch", "stairs_up") for plane in (False, True)),
    ]
    for c in cases:
        c.extra["initial"] = initial_contacts(c.extra["rm"], c.reset)
    return cases, P


def ant_cases() -> tuple[list[Case], str]:
    import gymnasium.envs.mujoco as gm

    path = os.path.join(os.path.dirname(gm.__file__), "assets", "ant.xml")
    zero_model = mujoco.MjModel.from_xml_path(path)
    rand_model = mujoco.MjModel.from_xml_path(path)
    lo, hi = rand_model.actuator_ctrlrange[:, 0], rand_model.actuator_ctrlrange[:, 1]
    u = np.random.default_rng(0).uniform(-1.0, 1.0, rand_model.nu)
    if rand_model.actuator_ctrllimited.all():
        u = np.clip(u, lo, hi)

    def reset_zero(d):
        d.qpos[:] = zero_model.qpos0
        d.ctrl[:] = 0.0
        mujoco.mj_forward(zero_model, d)

    def reset_rand(d):
        d.qpos[:] = rand_model.qpos0
        d.ctrl[:] = u
        mujoco.mj_forward(rand_model, d)

    def check_ant(m, d):
        return [f"torso xyz = ({d.qpos[0]:+.4f}, {d.qpos[1]:+.4f}, {d.qpos[2]:+.4f}) m"]

    cases = [Case("ant zero", zero_model, reset_zero, check_ant),
             Case("ant rand", rand_model, reset_rand, check_ant, extra=dict(ctrl=u))]
    return cases, path


# ---------------------------------------------------------------------------------------- runs
def fresh(case: Case) -> mujoco.MjData:
    d = mujoco.MjData(case.model)
    mujoco.mj_resetData(case.model, d)
    case.reset(d)
    mujoco.mj_step(case.model, d, nstep=WARMUP)
    return d


def timer_snapshot(d) -> np.ndarray:
    return np.array([[t.duration, t.number] for t in d.timer], dtype=float)


def time_nstep_once(case: Case, n: int) -> tuple[float, np.ndarray]:
    """Wall time of n steps in one mj_step call, and the timer deltas over them."""
    d = fresh(case)
    before = timer_snapshot(d)
    gc.disable()
    t0 = time.perf_counter()
    mujoco.mj_step(case.model, d, nstep=n)
    dt = time.perf_counter() - t0
    gc.enable()
    return dt, timer_snapshot(d) - before


def time_loop_once(case: Case, n: int) -> float:
    """Wall time of n steps as n mj_step calls from Python."""
    m, step = case.model, mujoco.mj_step
    d = fresh(case)
    gc.disable()
    t0 = time.perf_counter()
    for _ in range(n):
        step(m, d)
    dt = time.perf_counter() - t0
    gc.enable()
    return dt


def run_timings(cases: list[Case], n: int) -> None:
    """Best of REPEATS, the repeats interleaved across the cases (a burst of load hits all alike)."""
    for c in cases:
        c.results.update(wall_nstep=np.inf, timers=None, wall_loop=np.inf)
    for _ in range(REPEATS):
        for c in cases:
            dt, tm = time_nstep_once(c, n)
            if dt < c.results["wall_nstep"]:
                c.results.update(wall_nstep=dt, timers=tm)
    for _ in range(REPEATS):
        for c in cases:
            c.results["wall_loop"] = min(c.results["wall_loop"], time_loop_once(c, n))


def stats_pass(case: Case, n: int) -> dict:
    m = case.model
    d = fresh(case)
    warn_before = np.array([w.number for w in d.warning])
    nefc = np.empty(n, dtype=np.int64)
    ncon = np.empty(n, dtype=np.int64)
    rm = case.extra.get("rm")
    block = m.geom("block0").id if "edge" in case.extra else None
    wheel_of = {int(g): k for k, g in enumerate(rm.wheel_geoms)} if rm is not None else {}
    block_contacts = np.zeros((n, 4), dtype=np.int64)
    for i in range(n):
        mujoco.mj_step(m, d)
        nefc[i] = d.nefc
        ncon[i] = d.ncon
        if block is not None and d.ncon:
            for a, b in zip(d.contact.geom1[:d.ncon], d.contact.geom2[:d.ncon]):
                other = b if a == block else a if b == block else None
                if other is not None and int(other) in wheel_of:
                    block_contacts[i, wheel_of[int(other)]] += 1
    finite = bool(np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all() and np.isfinite(d.qacc).all())
    warnings = [(enum_name(mujoco.mjtWarning, k), int(w.number), int(w.lastinfo))
                for k, w in enumerate(d.warning)]
    warn_after = np.array([w.number for w in d.warning])
    out = dict(nefc=nefc.mean(), nefc_max=int(nefc.max()), ncon=ncon.mean(), ncon_max=int(ncon.max()),
               finite=finite, warnings=[(name, num, info) for (name, num, info), b in zip(warnings, warn_before)
                                        if num > 0], warn_during=int((warn_after - warn_before).sum()),
               state=case.check(m, d) if case.check else [])
    if block is not None:
        out["block_contact_frac"] = (block_contacts > 0).mean(axis=0)
        out["block_contact_mean"] = block_contacts.sum(axis=1).mean()
    # warm-up window: warnings raised before the timed part
    out["warn_warmup"] = int(warn_before.sum())
    return out


# ---------------------------------------------------------------------------------------- output
def print_table(rows: list[list[str]], header: list[str], right: set[int]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    fmt = lambda cells: "  ".join(c.rjust(w) if i in right else c.ljust(w)  # noqa: E731
                                  for i, (c, w) in enumerate(zip(cells, widths)))
    print(fmt(header))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print(fmt(r))


def print_timers(case: Case, n: int) -> None:
    tm = case.results["timers"]
    total = tm[T.mjTIMER_STEP, 0]
    print(f"\n[{case.name}]  {n} steps, mjTIMER_STEP = {total / n * 1e6:.2f} us/step "
          f"(wall {case.results['wall_nstep'] / n * 1e6:.2f} us/step)")
    # children of each node of TIMER_TREE (indices into it), from the depths
    kids: dict[int, list[int]] = {i: [] for i in range(len(TIMER_TREE))}
    for i, (_, depth) in enumerate(TIMER_TREE):
        for j in range(i - 1, -1, -1):
            if TIMER_TREE[j][1] == depth - 1:
                kids[j].append(i)
                break
    rows = []

    def row(label, depth, dur, calls):
        pct = 100.0 * dur / total if total else float("nan")
        rows.append(["  " * depth + label, f"{dur / n * 1e6:.2f}", f"{pct:.1f}",
                     "" if calls is None else f"{calls / n:.2f}"])

    def walk(i):
        name, depth = TIMER_TREE[i]
        k = int(getattr(T, name))
        row(name, depth, tm[k, 0], tm[k, 1])
        if kids[i]:
            for c in kids[i]:
                walk(c)
            rest = tm[k, 0] - sum(tm[int(getattr(T, TIMER_TREE[c][0])), 0] for c in kids[i])
            row(f"(other in {name.removeprefix('mjTIMER_')})", depth + 1, rest, None)

    walk(0)
    print_table(rows, ["timer", "us/step", "% STEP", "calls/step"], {1, 2, 3})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="timed steps per repeat (default 20000)")
    args = ap.parse_args(argv)
    n = args.steps
    if n <= 0:
        ap.error("--steps must be positive")

    pin = pin_one_cpu()
    import gymnasium

    print("bench_physics: raw mujoco.mj_step rate, single thread")
    print(f"command  {' '.join([Path(sys.executable).name, *sys.argv])}")
    print(f"python   {platform.python_implementation()} {sys.version.split()[0]}")
    print(f"mujoco   {mujoco.__version__}")
    print(f"gymnasium {gymnasium.__version__}")
    print(f"numpy    {np.__version__}")
    print(f"cpu      {cpu_model()}; {pin}; load average at start {load_average()}")
    print(f"method   reset, {WARMUP} warm-up steps, then {n} steps in one mj_step(nstep) call; "
          f"best of {REPEATS} repeats")

    rcases, P = robot_cases()
    acases, ant_path = ant_cases()
    cases = rcases + acases

    m = rcases[0].model
    o = m.opt
    print("\nrobot model solver settings")
    print(f"  timestep       {o.timestep} s")
    print(f"  integrator     {enum_name(mujoco.mjtIntegrator, o.integrator)}")
    print(f"  solver         {enum_name(mujoco.mjtSolver, o.solver)}")
    print(f"  iterations     {o.iterations} (tolerance {o.tolerance:g}; ls_iterations {o.ls_iterations}, "
          f"ls_tolerance {o.ls_tolerance:g}; noslip_iterations {o.noslip_iterations})")
    print(f"  cone           {enum_name(mujoco.mjtCone, o.cone)}")
    print(f"  jacobian       {enum_name(mujoco.mjtJacobian, o.jacobian)}")
    print(f"  sizes          nq {m.nq}, nv {m.nv}, nu {m.nu}, nbody {m.nbody}, ngeom {m.ngeom}, "
          f"neq {m.neq}, njnt {m.njnt}, ntendon {m.ntendon}")
    print(f"  stance         alpha = {P.stance_alpha} rad, beta = 0; diff ctrl 0 (flat) / "
          f"{DIFF_SPEED} rad/s both (step)")
    print(f"  step terrain   Terrain.step_up(distance={rcases[1].extra['edge']:.3f}, height={STEP_HEIGHT}): "
          f"hip_x {P.trunk.hip_x} + wheel radius {P.wheel.radius} - 0.005")
    print("  step variants  (build): RobotModel.build(terrain=...), blocks moved after compiling; "
          "(spec): block placed in the spec, then compiled")
    print("  contacts right after set_stance (pair xcount, deepest dist):")
    for c in rcases:
        print(f"    {c.name:<20} " + ("; ".join(c.extra["initial"]) or "none"))
    rb, rs = rcases[1].model, rcases[2].model
    wb = rb.body_bvhadr[0]
    if wb >= 0:
        same = np.allclose(rb.bvh_aabb[wb:wb + rb.body_bvhnum[0]], rs.bvh_aabb[wb:wb + rs.body_bvhnum[0]])
        print(f"  world-body BVH (midphase) boxes of (build) and (spec) equal: {same}")
    a = acases[0].model.opt
    print("\nant model")
    print(f"  xml            {ant_path}")
    print(f"  timestep       {a.timestep} s; integrator {enum_name(mujoco.mjtIntegrator, a.integrator)}, "
          f"solver {enum_name(mujoco.mjtSolver, a.solver)}, iterations {a.iterations}, "
          f"cone {enum_name(mujoco.mjtCone, a.cone)}")
    print("  rand ctrl      " + " ".join(f"{x:+.3f}" for x in acases[1].extra['ctrl']) + " (seed 0, held)")
    sys.stdout.flush()

    run_timings(cases, n)
    for c in cases:
        c.results.update(stats_pass(c, n))

    ant_rate = n / acases[0].results["wall_nstep"]
    rows = []
    for c in cases:
        r = c.results
        rate = n / r["wall_nstep"]
        ts = c.model.opt.timestep
        rows.append([c.name, f"{ts:g}", str(c.model.nv), f"{r['nefc']:.1f}", f"{r['ncon']:.2f}",
                     f"{rate:,.0f}", f"{rate * ts:,.1f}", f"{rate / ant_rate:.3f}",
                     f"{n / r['wall_loop']:,.0f}", f"{r['wall_nstep'] / n * 1e6:.2f}"])
    print(f"\nresults ({n} steps per repeat, best of {REPEATS}; ratio = steps/s over ant zero's steps/s; "
          "py-loop = N separate mj_step calls from Python)")
    print_table(rows, ["model", "timestep", "nv", "nefc avg", "ncon avg", "steps/s", "sim-s/wall-s",
                       "ratio to ant", "py-loop steps/s", "us/step"], set(range(1, 10)))

    print("\nstate checks (after warm-up + N steps of the untimed stats pass)")
    for c in cases:
        r = c.results
        print(f"  [{c.name}] finite qpos/qvel/qacc: {r['finite']}; nefc max {r['nefc_max']}, "
              f"ncon max {r['ncon_max']}")
        if r["warnings"]:
            print("    MuJoCo warnings (d.warning, name: count, lastinfo): "
                  + ", ".join(f"{nm}: {num} ({info})" for nm, num, info in r["warnings"]))
        else:
            print("    MuJoCo warnings (d.warning): none")
        if "block_contact_frac" in r:
            print("    wheel-step (block0) contacts present in % of steps (fl fr rl rr): "
                  + " ".join(f"{100 * f:.1f}" for f in r["block_contact_frac"])
                  + f"; {r['block_contact_mean']:.2f} wheel-step contacts/step on average")
        for line in r["state"]:
            print("    " + line)

    print("\nwhere the time goes (MuJoCo timers over the best timed repeat; us per mj_step, % of mjTIMER_STEP)")
    for c in cases:
        print_timers(c, n)
    print(f"\nload average at end {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
