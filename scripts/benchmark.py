#!/usr/bin/env python3
"""Time per stiffness matrix K, by loading variant, against the finite-difference route.

    python scripts/benchmark.py          # table
    python scripts/benchmark.py --json   # {model: {variant: milliseconds per K}}

Each K is computed at an already assembled configuration (the assembly of the pose itself
is timed separately as ``assemble``); ``fd`` is K by central finite differences of the
re-assembled equilibrium wrench (2 assemblies per axis of the analysis space) where the
mechanism can move along every axis. Mechanisms II and IV move in their constrained directions
only by structural deformation, which a rigid re-assembly cannot follow: there ``fd_estimate``
is the time of the central-difference columns along their degrees of freedom, scaled to all the
columns of K (a lower bound of what finite differences would cost). ``thesis_no_structural`` is
Eq. 3.29's model for a mechanism with structural elements (the variants above include them).
``exact_evaluations`` is how many evaluations of the elastic model's equations ``exact`` makes
(one per step of its solve and the one K is taken from), ``exact_jacobians`` how many of them
form the Jacobian as well (its Newton steps and K's; a chord step reuses the last one), and
``evaluation`` the time of one evaluation with its Jacobian.
``refuse_far_pose`` is the time in which ``assemble`` refuses a pose 1e6 m away (the unit
slip of a pose typed in mm) as unreachable: the reach bound before the solve
(``pm2e_pin.kinematics.assembly.reach_problem``).
The best of several rounds is reported, to filter out the other load on the machine. The benchmark
runs as the ``pm2e`` command does, with one BLAS thread (``pm2e_pin.threads``).

``limit``: Mechanism I's thesis K at 10,000 poses (a 100 x 100 grid) in closed form, vectorised numpy
with the inverse kinematics (:func:`closed_form_K`, the geometry read from the model file), checked
against the package's map of the same poses to 1e-9, and the map's time per pose against it: by the grid,
and by a plain list of the same poses in shuffled order (``list_over_limit``), and by the grid with numpy
alone (``PM2E_COMPILED=0``, as without numba: ``numpy_over_limit``).
``latency``: the N = 1 latency of Mechanism IV, as a stiffness-aware controller asks at every tick: a pose
0.1 mm from the last assembled from the last configuration, then its K (thesis, exact).
``map_exact``: ``exact`` over a 12 x 10 grid of Mechanism IV by ``stiffness_map`` (the batched route:
batches of poses, ``statics.batched_tangent``), and its ratio to the ``thesis`` map of the same grid;
``models``: the same ratio on the 40 x 40 grid of every ``map`` case (the best of two rounds).
``map`` (in the JSON, and a second table): per pose, assembly and K (thesis) over a 40 x 40 grid of
each model's pose chart, by the sequential route of the
single-pose API (``assemble`` from the previous pose of a serpentine traversal, then
``stiffness``; the first poses of the grid) and by ``pm2e_pin.stiffness_map`` (the whole grid),
and their ratio; ``memory``: the peak resident memory of a process that maps 10,000 poses (100 x
100) of Mechanism IV, ``thesis`` (with and without the compiled kernels) and ``exact`` (its own peak,
VmHWM); ``startup``: the wall time of the whole process ``pm2e stiffness models/mechanism_I.urdf
--pose I-a`` (the median of its runs, with Python's bytecode cache as an installation has it,
whatever PYTHONDONTWRITEBYTECODE says).
``design`` (``--designs-only``: these alone): the wall time of the two designs of docs/design.md
(DESIGN_CASES, 4 starts each, run once), their analyses and SLSQP iterations, against the designs
a sweep of 11 values a parameter would map.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pm2e_pin  # noqa: E402
from pm2e_pin.model.poses import Pose, displaced  # noqa: E402
from pm2e_pin.statics.cartesian import net_wrench, stiffness  # noqa: E402
from pm2e_pin.statics.equilibrium import evaluate  # noqa: E402
from pm2e_pin.statics.tangent import held_equilibrium  # noqa: E402
from pm2e_pin.statics.finite_difference import stiffness_fd  # noqa: E402

CASES = {  # model, pose, and for a mechanism that cannot move along every axis its DoF directions
    "mechanism_I": ("mechanism_I.urdf", "I-a", None),
    "griffis_duffy_6ups": ("griffis_duffy_6ups.urdf", "GD", None),
    "mechanism_II": ("mechanism_II.urdf", "II-a", [[0, 0, 0, 0, 0, 1]]),
    "mechanism_III": ("mechanism_III.urdf", "III-a", None),
    "mechanism_IV": ("mechanism_IV.urdf", "IV-a", [[0, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0],
                                                   [0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1]]),
}


MAP_CASES = {  # model: its file, the grid of its pose chart, fixed coordinates
    "mechanism_I": ("mechanism_I.urdf", "x=0.12:0.24:40,y=0.10:0.20:40", "rz=0"),
    "griffis_duffy_6ups": ("griffis_duffy_6ups.urdf", "x=0.08:0.12:40,z=0.105:0.135:40", None),
    "mechanism_III": ("mechanism_III.urdf", "e1.x=0.09:0.11:40,e2.y=0.17:0.19:40", None),
    "mechanism_IV": ("mechanism_IV.urdf", "dx=0.09:0.16:40,z=0.185:0.23:40", None),
}
#: the designs timed (docs/design.md): model, --vary, --over, --fixed, objective, constraints; 4 starts each
DESIGN_CASES = {
    "mechanism_I_4_parameters_15x15": (
        "mechanism_I.urdf", ["leg*_p.rest=0.06:0.12", "leg*_p.stiffness=60:300", "leg1_r1.origin.y=0.17:0.19",
                             "leg3_r1.origin.x=0.35:0.38"], "x=0.14:0.22:15,y=0.11:0.19:15", "rz=0",
        "max worst kmin-trans", ["worst cond-trans <= 2"]),
    "mechanism_IV_flexures_15x15": (
        "mechanism_IV.urdf", ["leg*_flexure.t=0.0015:0.003", "leg*_flexure.L=0.03:0.05", "leg*_flexure.w=0.006:0.012"],
        "dx=0.09:0.16:15,z=0.185:0.23:15", None, "max worst e1.kmin-trans", []),
}
DESIGN_STARTS = 4
SEQUENTIAL_POSES = 120  # poses of the serpentine traversal timed by the sequential route
MEMORY_SCRIPT = """
import sys
import pm2e_pin
from pm2e_pin.studies.grids import make_grid
mech = pm2e_pin.load_mechanism(sys.argv[1])
m = pm2e_pin.stiffness_map(mech, make_grid(mech, "dx=0.09:0.16:100,z=0.185:0.23:100"), metrics=["e1.kmin-trans"],
                           loading=sys.argv[2], progress=False)
assert len(m) == 10000
# VmHWM, this process's own peak: ru_maxrss keeps the peak of the process it was forked from across exec
peak = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(peak / 1024, int(m.reachable.sum()))
"""


def best_ms(fn, repeat: int, rounds: int = 5) -> float:
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t) / repeat)
    return best * 1e3


def fd_column(mech, cfg, direction, h=1e-6):
    """One central-difference column of K along ``direction`` (twists of the EEs, batched)."""
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    sides = []
    for sign in (1.0, -1.0):
        placements = {}
        for i, ee in enumerate(mech.end_effectors):
            step = d[6 * i:6 * i + 6] * sign * h
            placements[ee] = displaced(cfg.ee[ee], step, cfg.reference_point(ee))
        moved = pm2e_pin.assemble(mech, Pose(placements), start=cfg, reference=cfg.reference_local)
        sides.append(net_wrench(mech, moved).values)
    return -(sides[0] - sides[1]) / (2 * h)


def refuse_far_pose(mech, cfg) -> None:
    """Assemble every end-effector 1e6 m along x from ``cfg``: must be refused as unreachable."""
    far = Pose({ee: pin.SE3(M.rotation, M.translation + np.array([1e6, 0.0, 0.0])) for ee, M in cfg.ee.items()})
    try:
        pm2e_pin.assemble(mech, far)
    except pm2e_pin.PoseError as exc:
        assert "unreachable" in str(exc), exc
        return
    raise AssertionError("a pose 1e6 m away was not refused")


def exact_evaluations(mech, cfg, repeat: int) -> tuple[int, int, float]:
    """How many evaluations of the elastic model's equations ``exact`` makes at ``cfg`` (its Newton
    steps and the one K is taken from), how many Jacobians (one per step and K's), and the time of
    one evaluation of the equations (without the Jacobian)."""
    eq = held_equilibrium(mech, cfg)
    steps = int(eq.solution.iterations[0])
    data = pin.Data(mech.model)
    one = best_ms(lambda: evaluate(eq.problem, eq.state, eq.rest, eq.loads, eq.reference_local, data), repeat)
    return steps + 1, steps + 1, one


def run(repeat: int) -> dict:
    out = {}
    for name, (file, pose, dofs) in CASES.items():
        mech = pm2e_pin.load_mechanism(ROOT / "models" / file)
        cfg = pm2e_pin.assemble(mech, pose)
        row = {v: best_ms(lambda v=v: stiffness(mech, cfg, v), repeat) for v in ("thesis", "exact", "none")}
        row["exact_evaluations"], row["exact_jacobians"], row["evaluation"] = exact_evaluations(mech, cfg, repeat)
        if mech.elements:
            row["thesis_no_structural"] = best_ms(lambda: stiffness(mech, cfg, "thesis", structural=False), repeat)
        if dofs is None:
            row["fd"] = best_ms(lambda: stiffness_fd(mech, cfg), max(1, repeat // 20))
        else:
            n = len(dofs[0])
            per_column = best_ms(lambda: [fd_column(mech, cfg, d) for d in dofs], max(1, repeat // 20)) / len(dofs)
            row["fd_estimate"] = per_column * n
        row["assemble"] = best_ms(lambda: pm2e_pin.assemble(mech, pose), max(1, repeat // 20))
        row["refuse_far_pose"] = best_ms(lambda: refuse_far_pose(mech, cfg), max(1, repeat // 20))
        out[name] = row
    return out


def serpentine(shape: tuple) -> list[int]:
    """Flat indices of a 2-D grid, row by row, every other row backwards (each pose next to the last)."""
    out = []
    for i in range(shape[0]):
        row = list(range(i * shape[1], (i + 1) * shape[1]))
        out += row if i % 2 == 0 else row[::-1]
    return out


def map_times(rounds: int) -> dict:
    """Per pose (ms): the sequential route of the single-pose API and stiffness_map, on the same grid."""
    from pm2e_pin.studies.grids import make_grid
    out = {}
    for name, (file, grid_text, fixed) in MAP_CASES.items():
        mech = pm2e_pin.load_mechanism(ROOT / "models" / file)
        grid = make_grid(mech, grid_text, fixed)
        R, p = zip(*grid.placements().values())
        names = list(grid.placements())
        order = serpentine(grid.shape)[:SEQUENTIAL_POSES]

        def sequential():
            prev = None
            for k in order:
                prev = pm2e_pin.assemble(mech, Pose({n: pin.SE3(R[i][k], p[i][k]) for i, n in enumerate(names)}),
                                         start=prev)
                stiffness(mech, prev, "thesis")

        seq = best_ms(sequential, 1, rounds) / len(order)
        mapped = best_ms(lambda: pm2e_pin.stiffness_map(mech, grid, progress=False), 1, rounds) / grid.size
        m = pm2e_pin.stiffness_map(mech, grid, progress=False)
        out[name] = {"poses": grid.size, "reachable": int(m.reachable.sum()), "batched": int((m.routes == 1).sum()),
                     "sequential_ms_per_pose": seq, "stiffness_map_ms_per_pose": mapped, "ratio": seq / mapped}
    return out


LIMIT_GRID = ("x=0.12:0.24:100,y=0.10:0.20:100", "rz=0")  # 10,000 poses of Mechanism I (issue 19's limit row)


def mechanism_I_geometry(mech) -> tuple:
    """Mechanism I's base points a_i, platform points b_i (platform frame), spring stiffness k_i and free
    lengths L0_i, read from its model file (each leg R-P-R: its first joint's origin, the frame it closes on)."""
    model = mech.model
    A, B, k, L0 = [], [], [], []
    for c in mech.chains:
        A.append(model.jointPlacements[c.joints[0].joint_id].translation[:2].copy())
        B.append(model.frames[c.end_frame].placement.translation[:2].copy())
        spring = next(j for j in c.joints if j.kind == "prismatic")
        k.append(spring.role.stiffness)
        L0.append(spring.role.rest)
    return tuple(map(np.array, (A, B, k, L0)))


def closed_form_K(geometry, x, y, phi, loading: str = "thesis") -> np.ndarray:
    """K (N x 3 x 3, rows rz x y, at the platform origin) of Mechanism I at N poses, vectorised, the
    inverse kinematics included: each leg a two-force member of stiffness k along u (its unit vector from
    a_i to the platform point r_i = p + R b_i), tension t = -k (L - L0). With g_i = [rho_i x u_i; u_i]
    (rho_i = R b_i), K = sum k g g^T - t dg/dx, dg/dx = [[-rho.u + rho_perp^T P rho_perp / L, rho_perp^T P / L],
    [P rho_perp / L, P / L]], P = I - u u^T: the exact tangent; the thesis's loading term (Eq. 2.43) leaves
    out the -t rho.u of the rotation (docs/loading-term.md)."""
    A, B, k, L0 = geometry
    c, s = np.cos(phi), np.sin(phi)
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    rho = np.einsum("nij,lj->nli", R, B)
    leg = np.stack([x, y], -1)[:, None, :] + rho - A[None]
    L = np.linalg.norm(leg, axis=-1)
    u = leg / L[..., None]
    perp = np.stack([-rho[..., 1], rho[..., 0]], -1)
    g = np.concatenate([(perp * u).sum(-1, keepdims=True), u], -1)
    t = -k * (L - L0)
    P = np.eye(2) - u[..., :, None] * u[..., None, :]
    M = np.zeros(L.shape + (3, 3))
    M[..., 0, 0] = np.einsum("nli,nlij,nlj->nl", perp, P, perp) / L
    if loading == "exact":
        M[..., 0, 0] -= (rho * u).sum(-1)
    M[..., 0, 1:] = np.einsum("nli,nlij->nlj", perp, P) / L[..., None]
    M[..., 1:, 0] = M[..., 0, 1:]
    M[..., 1:, 1:] = P / L[..., None, None]
    return np.einsum("l,nli,nlj->nij", k, g, g) - np.einsum("nl,nlij->nij", t, M)


def limit_row(rounds: int) -> dict:
    """The closed-form limit (us per pose, the best of ``rounds``): Mechanism I's thesis K at 10,000 poses in
    vectorised numpy, checked against the package's map of the same poses (largest difference relative to
    max |K|), and the map's time per pose against it."""
    from pm2e_pin.studies.grids import make_grid
    mech = pm2e_pin.load_mechanism(ROOT / "models" / "mechanism_I.urdf")
    grid = make_grid(mech, *LIMIT_GRID)
    (R, p), = grid.placements().values()
    phi = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    geometry = mechanism_I_geometry(mech)
    K = closed_form_K(geometry, p[:, 0], p[:, 1], phi)
    m = pm2e_pin.stiffness_map(mech, grid, progress=False)
    ok = m.reachable
    diff = float(np.abs(m.K[ok] - K[ok]).max() / np.abs(K[ok]).max())
    if not diff < 1e-9:
        raise AssertionError(f"the closed form differs from the package's K by {diff:.3g} (relative)")
    (name, (R_all, p_all)), = grid.placements().items()
    shuffled = np.random.default_rng(19).permutation(grid.size)  # a plain list in no order of pose space
    listed = [Pose({name: pin.SE3(R_all[k], p_all[k])}) for k in shuffled]
    m_list = pm2e_pin.stiffness_map(mech, listed, progress=False)
    ok_list = m_list.reachable & ok[shuffled]
    diff_list = float(np.abs(m_list.K[ok_list] - K[shuffled][ok_list]).max() / np.abs(K[ok]).max())
    if not diff_list < 1e-9:
        raise AssertionError(f"the closed form differs from the listed map's K by {diff_list:.3g} (relative)")
    us = best_ms(lambda: closed_form_K(geometry, p[:, 0], p[:, 1], phi), 1, rounds) * 1e3 / grid.size
    mapped = best_ms(lambda: pm2e_pin.stiffness_map(mech, grid, progress=False), 1, rounds) * 1e3 / grid.size
    by_list = best_ms(lambda: pm2e_pin.stiffness_map(mech, listed, progress=False), 1, rounds) * 1e3 / grid.size
    os.environ["PM2E_COMPILED"] = "0"  # the numpy route alone, as without numba
    try:
        numpy_only = best_ms(lambda: pm2e_pin.stiffness_map(mech, grid, progress=False), 1, rounds) * 1e3 / grid.size
    finally:
        del os.environ["PM2E_COMPILED"]
    return {"poses": grid.size, "reachable": int(ok.sum()), "closed_form_us_per_pose": us,
            "relative_difference": diff, "thesis_map_us_per_pose": mapped, "map_over_limit": mapped / us,
            "list_reachable": int(m_list.reachable.sum()), "list_relative_difference": diff_list,
            "thesis_list_us_per_pose": by_list, "list_over_limit": by_list / us,
            "thesis_map_numpy_us_per_pose": numpy_only, "numpy_over_limit": numpy_only / us}


def latency(rounds: int) -> dict:
    """The N = 1 latency of Mechanism IV (microseconds, the best of ``rounds`` x 50 calls): a pose 0.1 mm
    from the last one, assembled from the last configuration, and its K, as a stiffness-aware controller
    would ask for it at every tick; per variant (thesis, exact), with the two steps apart."""
    mech = pm2e_pin.load_mechanism(ROOT / "models" / "mechanism_IV.urdf")
    cfg = pm2e_pin.assemble(mech, "IV-a")
    pose = Pose({n: pin.SE3(M.rotation, M.translation + np.array([0.0, 0.0, 1e-4])) for n, M in cfg.ee.items()})
    out = {"assemble_us": best_ms(lambda: pm2e_pin.assemble(mech, pose, start=cfg), 50, rounds) * 1e3}
    near = pm2e_pin.assemble(mech, pose, start=cfg)
    for v in ("thesis", "exact"):
        out[f"{v}_stiffness_us"] = best_ms(lambda v=v: stiffness(mech, near, v), 50, rounds) * 1e3
        out[f"{v}_us"] = out["assemble_us"] + out[f"{v}_stiffness_us"]
    return out


def exact_map(rounds: int) -> dict:
    """``exact`` over a 12 x 10 grid of Mechanism IV by stiffness_map (the batched route), and the
    ``thesis`` map of the same grid."""
    from pm2e_pin.studies.grids import make_grid
    mech = pm2e_pin.load_mechanism(ROOT / "models" / "mechanism_IV.urdf")
    grid = make_grid(mech, "dx=0.09:0.16:12,z=0.185:0.23:10")
    ms = {v: best_ms(lambda v=v: pm2e_pin.stiffness_map(mech, grid, loading=v, metrics=["e1.kmin-trans"],
                                                        progress=False), 1, rounds) for v in ("exact", "thesis")}
    out = {"poses": grid.size, "total_s": ms["exact"] / 1e3, "ms_per_pose": ms["exact"] / grid.size,
           "thesis_ms_per_pose": ms["thesis"] / grid.size, "exact_over_thesis": ms["exact"] / ms["thesis"]}
    out["models"] = {}  # every map case, its 40 x 40 grid: exact over thesis per pose
    for name, (file, axes, fixed) in MAP_CASES.items():
        mech = pm2e_pin.load_mechanism(ROOT / "models" / file)
        grid = make_grid(mech, axes, fixed)
        t = {v: best_ms(lambda v=v: pm2e_pin.stiffness_map(mech, grid, loading=v, progress=False), 1, 2) / grid.size
             for v in ("exact", "thesis")}
        out["models"][name] = {"exact_ms_per_pose": t["exact"], "thesis_ms_per_pose": t["thesis"],
                               "exact_over_thesis": t["exact"] / t["thesis"]}
    return out


def design_times() -> dict:
    """Wall time (s) of each design of DESIGN_CASES, run once (``pm2e_pin.design``, 4 starts), with its
    analyses, SLSQP iterations, status and answer; ``sweep_designs_11``: the designs of a sweep of 11
    values a parameter over the same box, for comparison."""
    from pm2e_pin.formats import load_design
    from pm2e_pin.studies.design import design
    out = {}
    for name, (model, vary, over, fixed, objective, constraints) in DESIGN_CASES.items():
        d = load_design(ROOT / "models" / model)
        t = time.perf_counter()
        r = design(d, vary, over, objective, constraints, fixed=fixed, starts=DESIGN_STARTS, progress=False)
        out[name] = {"s": time.perf_counter() - t, "evaluations": r.evaluations, "iterations": r.iterations,
                     "status": r.status, "objective": r.objectives[0], "start_objective": r.start.objectives[0],
                     "parameters": r.parameters, "poses": r.points, "sweep_designs_11": 11 ** len(vary)}
    return out


def memory_mb() -> dict:
    """Peak resident memory (MB) of a process that maps 10,000 poses of Mechanism IV, ``thesis`` (with
    the compiled kernels where numba is installed, and without: ``PM2E_COMPILED=0``) and ``exact``
    (each in a process of its own)."""
    out = {}
    for loading, key, compiled in (("thesis", "", "1"), ("thesis", "numpy_", "0"), ("exact", "exact_", "1")):
        run = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, str(ROOT / "models" / "mechanism_IV.urdf"), loading],
                             capture_output=True, text=True, check=True, cwd=ROOT,
                             env={**os.environ, "PM2E_COMPILED": compiled})
        rss, reachable = run.stdout.split()
        out[f"mechanism_IV_10000_poses_{key}peak_rss_mb"] = float(rss)
        out[f"{key}reachable"] = int(reachable)
    return out


def startup_s(runs: int = 15) -> dict:
    """Wall time (s) of the whole process ``pm2e stiffness models/mechanism_I.urdf --pose I-a``."""
    pm2e = Path(sys.executable).parent / "pm2e"
    command = [str(pm2e)] if pm2e.exists() else [sys.executable, "-m", "pm2e_pin"]
    command += ["stiffness", "models/mechanism_I.urdf", "--pose", "I-a"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}  # as installed: with .pyc files
    subprocess.run(command, cwd=ROOT, check=True, capture_output=True, env=env)  # writes them, if missing
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(command, cwd=ROOT, check=True, capture_output=True, env=env)
        times.append(time.perf_counter() - t)
    return {"pm2e_stiffness_I_a_median_s": statistics.median(times), "min_s": min(times), "runs": runs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--markdown", action="store_true", help="print the table of docs/architecture.md")
    ap.add_argument("--repeat", type=int, default=200, help="K evaluations per round")
    ap.add_argument("--map-rounds", type=int, default=3, help="rounds of each map timing")
    ap.add_argument("--designs-only", action="store_true", help="time the designs of docs/design.md only")
    ap.add_argument("--limit-only", action="store_true", help="the closed-form limit and latency rows only")
    args = ap.parse_args(argv)
    from pm2e_pin.threads import one_thread_per_process
    one_thread_per_process()
    if args.limit_only:
        limit, lat = limit_row(args.map_rounds), latency(args.map_rounds)
        text = limit_text(limit) + "\n" + latency_text(lat)
        print(json.dumps({"limit": limit, "latency": lat}) if args.json else text)
        return 0
    if args.designs_only:
        designs = design_times()
        print(json.dumps(designs, indent=2) if args.json else design_table(designs))
        return 0
    results = run(args.repeat)
    maps = map_times(args.map_rounds)
    exact_grid = exact_map(args.map_rounds)
    limit = limit_row(args.map_rounds)
    lat = latency(args.map_rounds)
    memory, startup = memory_mb(), startup_s()
    designs = design_times()
    if args.json:
        out = {m: {v: round(t, 4) for v, t in row.items()} for m, row in results.items()}
        out["map"] = {m: {k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}
                      for m, row in maps.items()}
        out["memory"], out["startup"] = memory, {k: round(v, 4) if isinstance(v, float) else v
                                                 for k, v in startup.items()}
        out["map_exact"] = {k: round(v, 4) if isinstance(v, float) else v for k, v in exact_grid.items()}
        out["limit"] = limit
        out["latency"] = lat
        out["design"] = designs
        print(json.dumps(out))
        return 0
    if args.markdown:
        print(markdown(results))
        return 0
    print(f"{'model':<20} {'variant':<22} {'ms per K':>10}")
    for m, row in results.items():
        for v, t in row.items():
            extra = f"   {v} / thesis = {t / row['thesis']:.1f}x" if v.startswith("fd") or v == "exact" else ""
            if v in ("exact_evaluations", "exact_jacobians"):
                print(f"{m:<20} {v:<22} {t:>10d}")
                continue
            print(f"{m:<20} {v:<22} {t:>10.3f}{extra}")
    print(f"\n{'map (thesis)':<20} {'poses':>6} {'sequential ms/pose':>19} {'stiffness_map ms/pose':>22} {'ratio':>6}")
    for m, row in maps.items():
        print(f"{m:<20} {row['poses']:>6} {row['sequential_ms_per_pose']:>19.3f} "
              f"{row['stiffness_map_ms_per_pose']:>22.4f} {row['ratio']:>5.0f}x")
    print(f"map (exact) mechanism_IV {exact_grid['poses']} poses: {exact_grid['total_s']:.2f} s, "
          f"{exact_grid['ms_per_pose']:.2f} ms a pose, {exact_grid['exact_over_thesis']:.1f}x its thesis map "
          f"({exact_grid['thesis_ms_per_pose']:.2f} ms a pose); 40 x 40: " +
          ", ".join(f"{m} {r['exact_over_thesis']:.1f}x" for m, r in exact_grid["models"].items()))
    print(limit_text(limit))
    print(latency_text(lat))
    print(f"\npeak resident memory, 10,000-pose map of Mechanism IV: "
          f"{memory['mechanism_IV_10000_poses_peak_rss_mb']:.0f} MB (thesis; "
          f"{memory['mechanism_IV_10000_poses_numpy_peak_rss_mb']:.0f} MB without the compiled kernels), "
          f"{memory['mechanism_IV_10000_poses_exact_peak_rss_mb']:.0f} MB (exact)")
    print(f"pm2e stiffness models/mechanism_I.urdf --pose I-a: {startup['pm2e_stiffness_I_a_median_s']:.3f} s "
          f"(median of {startup['runs']} runs, fastest {startup['min_s']:.3f} s)")
    print("\n" + design_table(designs))
    return 0


def limit_text(limit: dict) -> str:
    return (f"limit: Mechanism I's thesis K in closed form, {limit['poses']} poses: "
            f"{limit['closed_form_us_per_pose']:.2f} us a pose (equal to the package's to "
            f"{limit['relative_difference']:.1e}); stiffness_map: {limit['thesis_map_us_per_pose']:.1f} us a pose "
            f"by the grid, {limit['map_over_limit']:.0f}x the limit; {limit['thesis_list_us_per_pose']:.1f} us a pose "
            f"by a shuffled plain list of the same poses, {limit['list_over_limit']:.0f}x; "
            f"{limit['thesis_map_numpy_us_per_pose']:.1f} us a pose by the grid without the compiled kernels, "
            f"{limit['numpy_over_limit']:.0f}x")


def latency_text(lat: dict) -> str:
    return (f"N = 1 latency, Mechanism IV, a pose 0.1 mm above the last: assemble {lat['assemble_us']:.0f} us; "
            f"+ thesis K {lat['thesis_stiffness_us']:.0f} us = {lat['thesis_us']:.0f} us; "
            f"+ exact K {lat['exact_stiffness_us']:.0f} us = {lat['exact_us']:.0f} us")


def design_table(designs: dict) -> str:
    lines = [f"{'design (4 starts)':<34} {'s':>7} {'analyses':>9} {'iterations':>10} {'poses':>6} "
             f"{'sweep of 11^P':>13} status, objective"]
    for name, row in designs.items():
        lines.append(f"{name:<34} {row['s']:>7.1f} {row['evaluations']:>9} {row['iterations']:>10} {row['poses']:>6} "
                     f"{row['sweep_designs_11']:>13} {row['status']}, {row['start_objective']:.6g} -> "
                     f"{row['objective']:.6g}")
    return "\n".join(lines)


def markdown(results: dict) -> str:
    """The table of docs/architecture.md."""
    lines = ["| model | thesis | exact | exact / thesis | exact: evaluations (with Jacobian) x one | none "
             "| finite differences | fd / thesis |",
             "|---|---|---|---|---|---|---|---|"]
    for m, row in results.items():
        fd = row.get("fd", row.get("fd_estimate"))
        est = " (estimated)" if "fd_estimate" in row else ""
        lines.append(f"| {m} ({CASES[m][1]}) | {row['thesis']:.2f} ms | {row['exact']:.2f} ms | "
                     f"{row['exact'] / row['thesis']:.1f}x | {row['exact_evaluations']} ({row['exact_jacobians']}) x "
                     f"{row['evaluation']:.2f} ms | "
                     f"{row['none']:.2f} ms | {fd:.1f} ms{est} | {fd / row['thesis']:.0f}x |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
