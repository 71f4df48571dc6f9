#!/usr/bin/env python3
"""Time per stiffness matrix K, by loading variant, against the finite-difference route.

    python scripts/benchmark.py          # table
    python scripts/benchmark.py --json   # {model: {variant: milliseconds per K}}

Each K is computed at an already assembled configuration (the assembly of the pose itself
is timed separately as ``assemble``); ``fd`` is K by central finite differences of the
re-assembled equilibrium wrench (2 assemblies per axis of the analysis space; only where the
mechanism can move along every axis, so not for the 1-DoF Mechanism II, whose constrained
directions move only by structural deformation). ``thesis_no_structural`` is Eq. 3.29's
model for a mechanism with structural elements (the variants above include them). The best of
several rounds is reported, to filter out the other load on the machine.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pm2e_pin  # noqa: E402
from pm2e_pin.finite_difference import stiffness_fd  # noqa: E402
from pm2e_pin.jacobians import mobility  # noqa: E402
from pm2e_pin.cartesian_stiffness import stiffness  # noqa: E402

CASES = {
    "mechanism_I": ("mechanism_I.urdf", "I-a"),
    "griffis_duffy_6ups": ("griffis_duffy_6ups.urdf", "GD"),
    "mechanism_II": ("mechanism_II.urdf", "II-a"),
}


def best_ms(fn, repeat: int, rounds: int = 5) -> float:
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t) / repeat)
    return best * 1e3


def run(repeat: int) -> dict:
    out = {}
    for name, (file, pose) in CASES.items():
        mech = pm2e_pin.load_mechanism(ROOT / "models" / file)
        cfg = pm2e_pin.assemble(mech, pose)
        row = {v: best_ms(lambda v=v: stiffness(mech, cfg, v), repeat) for v in ("thesis", "exact", "none")}
        if mech.elements:
            row["thesis_no_structural"] = best_ms(lambda: stiffness(mech, cfg, "thesis", structural=False), repeat)
        if mobility(mech, cfg).dof == mech.dim:  # finite differences need every direction to be movable
            row["fd"] = best_ms(lambda: stiffness_fd(mech, cfg), max(1, repeat // 20))
        row["assemble"] = best_ms(lambda: pm2e_pin.assemble(mech, pose), max(1, repeat // 20))
        out[name] = row
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--repeat", type=int, default=200, help="K evaluations per round")
    args = ap.parse_args(argv)
    results = run(args.repeat)
    if args.json:
        print(json.dumps({m: {v: round(t, 4) for v, t in row.items()} for m, row in results.items()}))
        return 0
    print(f"{'model':<20} {'variant':<22} {'ms per K':>10}")
    for m, row in results.items():
        for v, t in row.items():
            extra = f"   fd / thesis = {row['fd'] / row['thesis']:.0f}x" if v == "fd" else ""
            print(f"{m:<20} {v:<22} {t:>10.3f}{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
