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
``refuse_far_pose`` is the time in which ``assemble`` refuses a pose 1e6 m away (the unit
slip of a pose typed in mm) as unreachable: the reach bound before the solve
(``pm2e_pin.kinematics.assembly.reach_problem``).
The best of several rounds is reported, to filter out the other load on the machine.
"""
from __future__ import annotations

import argparse
import json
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
from pm2e_pin.statics.finite_difference import stiffness_fd  # noqa: E402

CASES = {  # model, pose, and for a mechanism that cannot move along every axis its DoF directions
    "mechanism_I": ("mechanism_I.urdf", "I-a", None),
    "griffis_duffy_6ups": ("griffis_duffy_6ups.urdf", "GD", None),
    "mechanism_II": ("mechanism_II.urdf", "II-a", [[0, 0, 0, 0, 0, 1]]),
    "mechanism_III": ("mechanism_III.urdf", "III-a", None),
    "mechanism_IV": ("mechanism_IV.urdf", "IV-a", [[0, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0],
                                                   [0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1]]),
}


def best_ms(fn, repeat: int, rounds: int = 5) -> float:
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t) / repeat)
    return best * 1e3


def fd_column(mech, cfg, direction, h=1e-6):
    """One central-difference column of K along ``direction`` (twists of the EEs, stacked)."""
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


def run(repeat: int) -> dict:
    out = {}
    for name, (file, pose, dofs) in CASES.items():
        mech = pm2e_pin.load_mechanism(ROOT / "models" / file)
        cfg = pm2e_pin.assemble(mech, pose)
        row = {v: best_ms(lambda v=v: stiffness(mech, cfg, v), repeat) for v in ("thesis", "exact", "none")}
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--markdown", action="store_true", help="print the table of docs/architecture.md")
    ap.add_argument("--repeat", type=int, default=200, help="K evaluations per round")
    args = ap.parse_args(argv)
    results = run(args.repeat)
    if args.json:
        print(json.dumps({m: {v: round(t, 4) for v, t in row.items()} for m, row in results.items()}))
        return 0
    if args.markdown:
        print(markdown(results))
        return 0
    print(f"{'model':<20} {'variant':<22} {'ms per K':>10}")
    for m, row in results.items():
        for v, t in row.items():
            extra = f"   {v} / thesis = {t / row['thesis']:.1f}x" if v.startswith("fd") or v == "exact" else ""
            print(f"{m:<20} {v:<22} {t:>10.3f}{extra}")
    return 0


def markdown(results: dict) -> str:
    """The table of docs/architecture.md."""
    lines = ["| model | thesis | exact | exact / thesis | none | finite differences | fd / thesis |",
             "|---|---|---|---|---|---|---|"]
    for m, row in results.items():
        fd = row.get("fd", row.get("fd_estimate"))
        est = " (estimated)" if "fd_estimate" in row else ""
        lines.append(f"| {m} ({CASES[m][1]}) | {row['thesis']:.2f} ms | {row['exact']:.2f} ms | "
                     f"{row['exact'] / row['thesis']:.1f}x | {row['none']:.2f} ms | {fd:.1f} ms{est} | "
                     f"{fd / row['thesis']:.0f}x |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
