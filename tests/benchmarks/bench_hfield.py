"""Wheel-ground collision on the heightfield map versus the box step of terrain.py, one core.

Run from the repository root (about 2 s):

    .venv/bin/python tests/benchmarks/bench_hfield.py
    .venv/bin/python tests/benchmarks/bench_hfield.py --steps 2000   # longer timed runs

Not a pytest test. A standalone cart, not the robot: a 18 kg box chassis (its own collisions
off) on a free joint with four cylinder wheels (radius 0.1 m, width 0.05 m, 0.5 kg each, 20 kg in
all) on hinges, each driven by a velocity servo (4 rad/s target, 5 N·m·s/rad, ±8 N·m), starts
with its front wheels 5 cm before a 0.15 m step and drives into it for ``--steps`` steps of
4 ms (the robot's timestep). A plain wheel cannot climb a step of 1.5 radii: the front wheels
press against its face, the loaded wheel-edge contact bench_physics.py also times. Three grounds:

1. ``box``: the terrain of :mod:`wheelleg.envs.robot.terrain` (floor plane, ``Terrain.step_up(1.0,
   0.15)`` placed by ``apply_terrain``): edge at x = 1.0 m;
2. ``hfield 4x8 m``: the step in a :mod:`wheelleg.envs.robot.terrain_map` heightfield of 0.02 m
   cells (``add_heightfield``, ``apply_map``; a map of 1 type x 2 levels, 201 x 401 nodes), the
   map's edge convention: nodes at x <= 1.0 m low, beyond high, so the face is the ramp over
   the cell x = 1.00 .. 1.02 m;
3. ``hfield 40x40 m``: the same step in a default-size map (2001 x 2001 nodes), to show the
   cost does not grow with the map (the collider visits only the cells under the wheel's box).

Timings: MuJoCo's own timers (``data.timer``: mjTIMER_STEP, _POS_COLLISION, _CONSTRAINT), µs per
``mj_step`` over one ``mj_step(m, d, nstep=N)`` call after 50 warm-up steps, best of 5, the
repeats interleaved across the grounds. Contacts:
mean ``d.ncon`` per step of an untimed pass, and the mean contact point and normal of the front
wheels on the step face over its last half.

Edge fidelity, a static probe: one wheel alone (no dynamics), its centre moved in 1 mm steps
across the edge at y = 0; at each x the lowest centre height at which it does not penetrate the
ground (bisection on MuJoCo's contacts, 1e-7 m). For the box this traces the wheel's path over
a sharp edge (ground, the wall at x_e - R, the arc round the corner, the top); "face offset" is
how much further the hfield lets the wheel advance at ground level, "path offset" how much
later (in x) the hfield's path reaches a given centre height. The "centred" column shifts the
hfield's path by half a cell: a ramp centred on the box's edge instead (a map whose edges lie
half a cell earlier).

Printed by ``.venv/bin/python tests/benchmarks/bench_hfield.py`` here (a 2-core VM shared with two
trainings, load average about 6; two more runs gave the same step times within 2 %; the contact
and probe numbers are deterministic):

    MuJoCo 4.0.1, pinned to CPU 1 of 2, load average 6.45 6.08 5.63, 1000 steps of 4 ms

    ground                         box    hfield 4x8 m  hfield 40x40 m
    mj_step µs/step               12.6            96.5           105.6
      collision µs                 3.6            57.6            65.8
      constraint µs                5.0            31.4            32.4
    contacts/step                 5.88           22.07           23.47
    front contact x             1.0004          1.0122          1.0126   m (box edge at 1, ramp to 1.02)
    front contact z             0.1029          0.0907          0.0936   m
    front normal x             -1.0000         -0.9869         -0.9841
    front normal z              0.0000          0.1336          0.1326
    front wheel x               0.9018          0.9141          0.9123   m (centre; box face - R = 0.9)
    climbed the step                no              no              no
    hfield / box mj_step time: 7.63x (4x8 m), 8.35x (40x40 m)

    edge probe (one wheel alone, y = 0, 1 mm steps; lowest non-penetrating centre height):
      box: first touch at x = 0.9000 m (analytic 0.9000), centre over the corner at x = 0.950: 0.2366 m (analytic 0.2366)
                                                                 hfield  centred
      face offset (first touch vs box), mm                        +13.0     +3.0
      path offset at centre z = 0.120 m (the face), mm            +16.0     +6.0
      path offset at centre z = 0.150 m (the top's level), mm     +20.0    +10.0
      path offset at centre z = 0.200 m (the arc), mm             +20.0    +10.0
      path offset at centre z = 0.248 m (the top), mm             +20.0    +10.0
      path offset max over centre z, mm                            20.0     10.0
      on top (x = edge + 3 cm): centre z - (H + R), mm            +0.00    +0.00

    total 1.9 s

Reading: on the heightfield the cart's mj_step costs about 8 times the box step's: the collider
tests every triangle prism under each wheel's bounding box (about 11 x 4 cells at 0.02 m) and
returns one contact per touching prism, 5-6 per wheel instead of 1-2, so the constraint solver
has more rows too. The map's size hardly matters (40 x 40 m costs 9 % more than 4 x 8 m and
also has 6 % more contacts; that contact difference is the trajectory drifting apart: the two
fields differ by float32 rounding, 1e-8 m, and moving the cart's start by 1e-9 m on one field
moves it by millimetres within 200 steps too, as the set of touching prisms flips). Edge fidelity: the
heightfield step is the box step moved by up to one cell, its face the ramp over the first
cell beyond the nominal edge: the wheel gets 13 mm further at axle height and 20 mm at the top
corner (the first high node); on top the path is exact; the contact normal on the face leans
7.6° up (normal z 0.13). Edges half a cell earlier ("centred") would halve that to ±10 mm.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import gc  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from wheelleg.envs.robot import terrain_map as tmap  # noqa: E402
from wheelleg.envs.robot.terrain import Terrain, add_terrain_geoms, apply_terrain  # noqa: E402

R, WIDTH, H = 0.1, 0.05, 0.15  # wheel radius, width; step height, m
EDGE = 1.0  # step edge, world x, m
TIMESTEP = 0.004
WARMUP, REPEATS = 50, 5
WHEEL_X, WHEEL_Y = 0.25, 0.21  # wheel centres from the chassis centre, m
START_X = EDGE - R - 0.05 - WHEEL_X  # chassis x: front wheels 5 cm before the face
GROUNDS = ("box", "hfield 4x8 m", "hfield 40x40 m")
_WHEEL_QUAT = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # cylinder axis (z) along world y


def pin_one_cpu() -> str:
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned"
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[-1]})
    return f"pinned to CPU {cpus[-1]} of {len(cpus)}"


def add_ground(spec: mujoco.MjSpec, ground: str):
    """Add the ground; returns a function that finishes it in the compiled model."""
    if ground == "box":
        spec.add_material(name="grid")  # add_terrain_geoms' floor names it
        add_terrain_geoms(spec)
        return lambda m: apply_terrain(m, Terrain.step_up(EDGE, H))
    small = ground == "hfield 4x8 m"
    params = tmap.TerrainMapParams(levels=2, types=("step_down",)) if small else tmap.TerrainMapParams()
    base = tmap.generate(params, np.random.default_rng(0))
    x0, y0, dx, dy = base.geometry
    nrow, ncol = params.grid_shape
    x, y = x0 + np.arange(ncol) * dx, y0 + np.arange(nrow) * dy
    # the box's slab: x from EDGE to EDGE + 3, |y| <= 2; nodes on the edge stay low (the map's convention)
    slab = (x[None, :] > EDGE + 1e-9) & (x[None, :] <= EDGE + 3.0) & (np.abs(y[:, None]) <= 2.0)
    step = dataclasses.replace(base, heights=np.where(slab, H, 0.0))
    tmap.add_heightfield(spec, params)
    return lambda m: tmap.apply_map(m, step)


def cart(ground: str) -> tuple[mujoco.MjModel, list[int]]:
    """The four-wheel cart on ``ground``; returns the model and the front wheel geoms."""
    spec = mujoco.MjSpec()
    spec.option.timestep = TIMESTEP
    finish = add_ground(spec, ground)
    body = spec.worldbody.add_body(name="chassis", pos=[START_X, 0.0, R + 0.002])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.18, 0.04], mass=18.0, contype=0, conaffinity=0)
    for sx, sy, name in ((1, 1, "fl"), (1, -1, "fr"), (-1, 1, "rl"), (-1, -1, "rr")):
        w = body.add_body(name=name, pos=[sx * WHEEL_X, sy * WHEEL_Y, 0.0])
        w.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
        w.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[R, WIDTH / 2, 0], quat=_WHEEL_QUAT,
                   mass=0.5, friction=[1.0, 0.005, 0.0001])
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT).set_to_velocity(kv=5.0)
        spec.actuator(name).forcelimited = True
        spec.actuator(name).forcerange = [-8.0, 8.0]
    model = spec.compile()
    finish(model)
    return model, [model.geom("fl").id, model.geom("fr").id]


def fresh(model) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.ctrl[:] = 4.0
    mujoco.mj_step(model, d, nstep=WARMUP)
    return d


def timers(d) -> np.ndarray:
    return np.array([[t.duration, t.number] for t in d.timer])


def time_once(model, n: int) -> tuple[float, float, float]:
    """µs per mj_step, and of collision and constraint solving per step (MuJoCo's timers), one run."""
    d = fresh(model)
    before = timers(d)
    gc.disable()
    mujoco.mj_step(model, d, nstep=n)
    gc.enable()
    t = timers(d) - before
    n_steps = t[mujoco.mjtTimer.mjTIMER_STEP][1]
    return tuple(1e6 * t[k][0] / n_steps for k in (mujoco.mjtTimer.mjTIMER_STEP, mujoco.mjtTimer.mjTIMER_POS_COLLISION,
                                                   mujoco.mjtTimer.mjTIMER_CONSTRAINT))


def time_runs(models: dict, n: int) -> dict:
    """Best of REPEATS per ground (by step time), the repeats interleaved across the grounds so
    that a burst of load on this shared machine hits all of them alike."""
    best = {g: (np.inf,) * 3 for g in models}
    for _ in range(REPEATS):
        for g, model in models.items():
            t = time_once(model, n)
            if t[0] < best[g][0]:
                best[g] = t
    return best


def contact_pass(model, front: list[int], n: int) -> dict:
    """Mean contacts per step; mean front-wheel contact on the step face over the last half."""
    d = fresh(model)
    ncon, pos, normal = [], [], []
    for i in range(n):
        mujoco.mj_step(model, d)
        ncon.append(d.ncon)
        if i < n // 2:
            continue
        for k in range(d.ncon):
            c = d.contact[k]
            if (c.geom1 in front or c.geom2 in front) and c.pos[2] > 0.02:  # on the face, not the floor
                nrm = c.frame[:3] * (1 if c.geom2 in front else -1)  # from the ground to the wheel
                pos.append(c.pos.copy())
                normal.append(nrm)
    wheel_x = d.xpos[model.body("fl").id][0]
    pos, normal = np.array(pos).reshape(-1, 3), np.array(normal).reshape(-1, 3)
    return dict(ncon=np.mean(ncon), pos=pos.mean(0) if len(pos) else np.full(3, np.nan),
                normal=normal.mean(0) if len(normal) else np.full(3, np.nan), wheel_x=wheel_x,
                climbed=bool(d.xpos[model.body("fl").id][2] > H))


def probe_profile(ground: str, xs: np.ndarray) -> np.ndarray:
    """Lowest non-penetrating wheel-centre height at each x (y = 0), one wheel alone, m."""
    spec = mujoco.MjSpec()
    finish = add_ground(spec, ground)
    w = spec.worldbody.add_body(name="wheel")
    w.add_freejoint()
    w.add_geom(name="wheel", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[R, WIDTH / 2, 0], quat=_WHEEL_QUAT, mass=0.5)
    m = spec.compile()
    finish(m)
    d = mujoco.MjData(m)
    g = m.geom("wheel").id

    def touching(x, z):
        d.qpos[:7] = [x, 0.0, z, 1, 0, 0, 0]
        mujoco.mj_fwdPosition(m, d)
        return any((d.contact.geom1[k] == g or d.contact.geom2[k] == g) and d.contact.dist[k] < 0
                   for k in range(d.ncon))

    out = np.empty(len(xs))
    for i, x in enumerate(xs):
        lo, hi = 0.0, H + R + 0.01  # centre at ground level penetrates; above the top it is clear
        while hi - lo > 1e-7:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if touching(x, mid) else (lo, mid)
        out[i] = hi
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1000, help="timed steps per run (default 1000: 4 s)")
    args = ap.parse_args()
    if args.steps < 100:
        ap.error(f"--steps must be at least 100, got {args.steps}")
    print(f"MuJoCo {mujoco.__version__}, {pin_one_cpu()}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}, {args.steps} steps of {TIMESTEP * 1e3:g} ms")
    t0 = time.perf_counter()
    carts = {g: cart(g) for g in GROUNDS}
    times = time_runs({g: m for g, (m, _) in carts.items()}, args.steps)
    rows = {g: dict(zip(("step", "col", "con"), times[g]), **contact_pass(m, front, args.steps))
            for g, (m, front) in carts.items()}
    cols = "".join(f"{g:>16}" for g in GROUNDS)
    print(f"\n{'ground':<18}{cols}")
    for label, get, fmt, unit in (
            ("mj_step µs/step", lambda r: r["step"], "{:16.1f}", ""),
            ("  collision µs", lambda r: r["col"], "{:16.1f}", ""),
            ("  constraint µs", lambda r: r["con"], "{:16.1f}", ""),
            ("contacts/step", lambda r: r["ncon"], "{:16.2f}", ""),
            ("front contact x", lambda r: r["pos"][0], "{:16.4f}",
             f"m (box edge at {EDGE:g}, ramp to {EDGE + 0.02:g})"),
            ("front contact z", lambda r: r["pos"][2], "{:16.4f}", "m"),
            ("front normal x", lambda r: r["normal"][0], "{:16.4f}", ""),
            ("front normal z", lambda r: r["normal"][2], "{:16.4f}", ""),
            ("front wheel x", lambda r: r["wheel_x"], "{:16.4f}", f"m (centre; box face - R = {EDGE - R:g})"),
            ("climbed the step", lambda r: "yes" if r["climbed"] else "no", "{:>16}", "")):
        print(f"{label:<18}" + "".join(fmt.format(get(rows[g])) for g in GROUNDS) + f"   {unit}".rstrip())
    ratio = rows["hfield 4x8 m"]["step"] / rows["box"]["step"]
    print(f"hfield / box mj_step time: {ratio:.2f}x (4x8 m), "
          f"{rows['hfield 40x40 m']['step'] / rows['box']['step']:.2f}x (40x40 m)")

    # edge probe: the wheel's centre path over the edge
    step = 0.001
    xs = np.round(np.arange(EDGE - R - 0.03, EDGE + 0.04 + step / 2, step), 9)
    box = probe_profile("box", xs)
    hf = probe_profile("hfield 4x8 m", xs)
    shift = round(0.01 / step)  # half a cell: the ramp centred on the box's edge
    centred = np.concatenate([hf[shift:], np.full(shift, np.nan)])

    def first_touch(z):  # x where the centre path first leaves ground level
        return xs[np.flatnonzero(z > R + 1e-4)[0]]

    analytic_touch = EDGE - R
    fin = np.isfinite(centred)
    print(f"\nedge probe (one wheel alone, y = 0, 1 mm steps; lowest non-penetrating centre height):")
    print(f"  box: first touch at x = {first_touch(box):.4f} m (analytic {analytic_touch:.4f}), centre over the "
          f"corner at x = {EDGE - R / 2:.3f}: {np.interp(EDGE - R / 2, xs, box):.4f} m (analytic "
          f"{H + R * np.sqrt(3) / 2:.4f})")
    print(f"  {'':<56}{'hfield':>9}{'centred':>9}")

    def row(label, fn, fmt="{:>+9.1f}"):
        print(f"  {label:<56}" + fmt.format(fn(hf, np.ones_like(fin))) + fmt.format(fn(centred, fin)))

    # face: how much further the wheel gets at ground level before it meets the step
    row("face offset (first touch vs box), mm", lambda z, ok: 1e3 * (first_touch(z[ok]) - first_touch(box)))

    # the centre's path as x at each height: how far the ramp moves the face and rounds the corner
    def x_at(z, ok, level):
        return xs[ok][np.flatnonzero(z[ok] >= level)[0]]
    for level, what in ((R + 0.02, "the face"), (H, "the top's level"), (H + R / 2, "the arc"),
                        (H + R - 0.002, "the top")):
        row(f"path offset at centre z = {level:.3f} m ({what}), mm",
            lambda z, ok: 1e3 * (x_at(z, ok, level) - x_at(box, np.ones_like(ok), level)))
    levels = np.arange(R + 0.001, H + R - 0.001, 0.001)
    row("path offset max over centre z, mm", lambda z, ok: 1e3 * max(
        abs(x_at(z, ok, v) - x_at(box, np.ones_like(ok), v)) for v in levels), "{:>9.1f}")
    row("on top (x = edge + 3 cm): centre z - (H + R), mm",
        lambda z, ok: 1e3 * (np.interp(EDGE + 0.03, xs[ok], z[ok]) - H - R), "{:>+9.2f}")
    print(f"\ntotal {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
