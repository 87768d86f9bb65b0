"""Wall time of the leg kinematics and dynamics in :mod:`wheelleg.envs.mechanism`, one core.

Run from the repository root:

    .venv/bin/python tests/benchmarks/bench_mechanism.py          # ~30 s
    .venv/bin/python tests/benchmarks/bench_mechanism.py --quick  # ~5 s, noisier

Not a pytest test (pytest collects only ``test_*.py``). For a batch of N legs (N = 4: one robot,
N = 4096: a vectorised training batch) it times ONE call of each function, best of ``--repeat``
repeats of enough loops to last ``--min-time`` s, with a small robot-like leg and random feasible
states (attitudes by rejection sampling against ``mech.feasibility``, rates ~ N(0, 2) rad/s,
accelerations ~ N(0, 10) rad/s², gravity of norm 9.81 m/s² in a random direction per leg, a random
wheel force and moment per leg). Next to it, for the same 4 states: the MuJoCo reference of
``tests/leg_reference.py`` (``MujocoLeg.inverse_dynamics`` looped 4 times in Python) and
``mujoco.mj_inverse`` alone (one call), so the numpy cost reads against MuJoCo's own.

The environment calls ``inverse_kinematics`` + ``inverse_dynamics`` once per control step for
its 4 legs; the target for that row at N = 4 is <= 50 us. The "leg pipeline" row is the mechanism
work of ``envs/leg_command.py`` per control step as written now: one ``feasibility`` (the clamp when
the targets are feasible), three ``inverse_kinematics(check=False)`` and one batched
``inverse_dynamics(check=False)`` over 3 N rows (no step, rate-limited step, measured motion).
"""

from __future__ import annotations

import os

# one core: keep BLAS/OpenMP pools to one thread (must happen before numpy is imported)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import timeit  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: leg_reference

import wheelleg.envs.mechanism as mech  # noqa: E402

TARGET_US = 50.0
"""Budget for IK + inverse dynamics of the 4 legs in one control step, us."""

SMALL_LEG = mech.LegParams(
    R=0.06, r=0.012, h=0.15, l1_min=0.1, l1_max=0.2, m1=0.15, m2=0.1, e1=0.04, e2=0.03,
    I1=(2e-4, 2e-4, 2e-5), I2=(1e-4, 1e-4, 1e-5), m=0.6, Ip=(1e-3, 1e-3, 1.5e-3), c=0.12,
    gravity=(0.0, 0.0, -9.81),
)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def sample_states(params: mech.LegParams, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """n random feasible leg states (arrays of shape (n,) and (n, 3))."""
    alpha, beta = np.empty(0), np.empty(0)
    while alpha.size < n:
        a = rng.uniform(*params.alpha_limits, size=2 * n)
        b = rng.uniform(*params.beta_limits, size=2 * n)
        ok = mech.feasibility(a, b, params).ok
        alpha, beta = np.concatenate([alpha, a[ok]]), np.concatenate([beta, b[ok]])
    alpha, beta = alpha[:n], beta[:n]
    assert mech.feasibility(alpha, beta, params).ok.all()
    g = rng.normal(size=(n, 3))
    g *= 9.81 / np.linalg.norm(g, axis=-1, keepdims=True)
    return dict(
        alpha=alpha, beta=beta,
        da=rng.normal(0.0, 2.0, n), db=rng.normal(0.0, 2.0, n),
        dda=rng.normal(0.0, 10.0, n), ddb=rng.normal(0.0, 10.0, n),
        gravity=g,
        f_ext=rng.normal(0.0, 10.0, (n, 3)),   # wheel contact force, N
        n_ext=rng.normal(0.0, 0.5, (n, 3)),    # wheel moment, N m
    )


def best_time(fn, repeat: int, min_time: float) -> tuple[float, int]:
    """Best seconds per call of ``fn()``, over ``repeat`` repeats of loops lasting >= min_time."""
    timer = timeit.Timer(fn)
    number = 1
    while True:
        t = timer.timeit(number)
        if t >= min_time:
            break
        number = max(number * 2, int(number * 1.2 * min_time / max(t, 1e-9)))
    times = [t] + timer.repeat(repeat=repeat - 1, number=number)
    return min(times) / number, number


def pin_one_core() -> str:
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[-1]})
    return f"pinned to CPU {cpus[-1]} (of {len(cpus)} allowed)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="repeats, best one kept (default 7)")
    ap.add_argument("--min-time", type=float, default=0.2, help="seconds per repeat (default 0.2)")
    ap.add_argument("--quick", action="store_true", help="--repeat 3 --min-time 0.05")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-pin", action="store_true", help="do not pin the process to one CPU")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeat, args.min_time = 3, 0.05

    pin = "not pinned (--no-pin)" if args.no_pin else pin_one_core()
    try:
        import threadpoolctl
        threadpoolctl.threadpool_limits(1)
        pools = f"threadpoolctl {threadpoolctl.__version__}: limited to 1 thread"
    except ImportError:
        pools = "threadpoolctl not installed (OMP/OPENBLAS/MKL_NUM_THREADS=1 only)"
    try:
        import mujoco
        from leg_reference import MujocoLeg
    except ImportError as exc:  # the numpy rows still run
        mujoco, MujocoLeg, mj_error = None, None, exc
    print(f"python  {platform.python_implementation()} {sys.version.split()[0]}")
    print(f"numpy   {np.__version__}")
    print(f"mujoco  {mujoco.__version__ if mujoco else f'not available ({mj_error})'}")
    print(f"cpu     {cpu_model()}; {pin}; {pools}")
    print(f"timing  best of {args.repeat} repeats, each >= {args.min_time:g} s of loops; one call per loop")
    p = SMALL_LEG
    print(f"leg     R={p.R} r={p.r} h={p.h} l1=[{p.l1_min}, {p.l1_max}] m1={p.m1} m2={p.m2} m={p.m} c={p.c}")
    print()

    rng = np.random.default_rng(args.seed)
    rows: list[tuple[str, int, float, str]] = []  # (operation, N, seconds per call, note)
    per_n: dict[tuple[str, int], float] = {}

    def bench(label, n, fn, note=""):
        fn()  # warm up (and fail early)
        t, _ = best_time(fn, args.repeat, args.min_time)
        rows.append((label, n, t, note))
        per_n[label, n] = t

    for n in (4, 4096):
        s = sample_states(p, n, rng)
        a, b, da, db, dda, ddb = (s[k] for k in ("alpha", "beta", "da", "db", "dda", "ddb"))
        g, f, m = s["gravity"], s["f_ext"], s["n_ext"]

        def ik_id(check):
            def run():
                mech.inverse_kinematics(a, b, p, check=check)
                mech.inverse_dynamics(a, b, da, db, dda, ddb, p, f, m, gravity=g, check=check)
            return run

        bench("inverse_kinematics (check=True)", n, lambda: mech.inverse_kinematics(a, b, p))
        bench("inverse_kinematics (check=False)", n, lambda: mech.inverse_kinematics(a, b, p, check=False))
        bench("feasibility", n, lambda: mech.feasibility(a, b, p))
        bench("inverse_dynamics (check=True)", n,
              lambda: mech.inverse_dynamics(a, b, da, db, dda, ddb, p, f, m, gravity=g))
        bench("inverse_dynamics (check=False)", n,
              lambda: mech.inverse_dynamics(a, b, da, db, dda, ddb, p, f, m, gravity=g, check=False))
        bench("IK + inverse_dynamics (check=True)", n, ik_id(True))
        bench("IK + inverse_dynamics (check=False)", n, ik_id(False))

        three = lambda x: np.concatenate([x, x, x])  # noqa: E731
        a3, b3, da3, db3, dda3, ddb3, g3, f3, m3 = map(three, (a, b, da, db, dda, ddb, g, f, m))

        def pipeline():
            mech.feasibility(a, b, p)
            for _ in range(3):
                mech.inverse_kinematics(a, b, p, check=False)
            mech.inverse_dynamics(a3, b3, da3, db3, dda3, ddb3, p, f3, m3, gravity=g3, check=False)

        bench("leg pipeline: feasibility + 3 IK + ID(3N rows)", n, pipeline)

        if n == 4 and MujocoLeg is not None:
            leg = MujocoLeg(p)
            states = [tuple(s[k][i] for k in ("alpha", "beta", "da", "db", "dda", "ddb")) for i in range(n)]

            def mj_loop():
                for i, st in enumerate(states):
                    leg.inverse_dynamics(*st, gravity=g[i], f_ext=f[i], n_ext=m[i])

            ours = mech.inverse_dynamics(a, b, da, db, dda, ddb, p, f, m, gravity=g)
            ref = [leg.inverse_dynamics(*st, gravity=g[i], f_ext=f[i], n_ext=m[i]) for i, st in enumerate(states)]
            err_f = max(abs(ours.F[i] - r[0]) for i, r in enumerate(ref))
            err_m = max(abs(ours.M[i] - r[1]) for i, r in enumerate(ref))
            err_l = max(np.abs(ours.f_B1[i] - r[2]).max() for i, r in enumerate(ref))
            bench("ref: MujocoLeg.inverse_dynamics x4 (Python loop)", n, mj_loop, "reference")
            leg.inverse_dynamics(*states[0], gravity=g[0], f_ext=f[0], n_ext=m[0])  # leaves state 0 set
            model, data = leg.model, leg.data
            bench("ref: mujoco.mj_inverse alone (1 call)", 1, lambda: mujoco.mj_inverse(model, data), "reference")

    # target / reference column
    ref_loop = per_n.get(("ref: MujocoLeg.inverse_dynamics x4 (Python loop)", 4))
    table = []
    for label, n, t, note in rows:
        us = t * 1e6
        if (label.startswith("IK + inverse_dynamics") or label.startswith("leg pipeline")) and n == 4:
            verdict = "OK" if us <= TARGET_US else "MISSED"
            note = f"target <= {TARGET_US:g} us: {verdict}"
        elif label.startswith("inverse_dynamics") and n == 4 and ref_loop:
            note = f"{t / ref_loop:.2f} x MujocoLeg x4 loop"
        table.append((label, str(n), f"{us:,.1f}", f"{us / n:,.3f}", note))
    head = ("operation", "N", "us per call", "us per leg", "target / reference")
    widths = [max(len(r[i]) for r in table + [head]) for i in range(len(head))]
    right = (False, True, True, True, False)

    def fmt(r):
        return "  ".join(c.rjust(w) if rj else c.ljust(w) for c, w, rj in zip(r, widths, right)).rstrip()

    print(fmt(head))
    print("  ".join("-" * w for w in widths))
    for i, r in enumerate(table):
        if i and table[i - 1][1] != r[1] and r[1] == "4096":
            print()
        print(fmt(r))
    if MujocoLeg is not None:
        print()
        print(f"check   numpy vs MuJoCo on the 4 states: max |dF| = {err_f:.2e} N, max |dM| = {err_m:.2e} N m, "
              f"max |d f_B1| = {err_l:.2e} N")
    return 0


if __name__ == "__main__":
    sys.exit(main())
