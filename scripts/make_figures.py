#!/usr/bin/env python3
"""Regenerate the figures of the README and docs/ from the command line that makes each of them.

    python scripts/make_figures.py            # every figure below
    python scripts/make_figures.py --list     # the commands, without running them

Each figure is the ``--plot`` output of the ``pm2e`` command shown beside it in the README, run
from the repository root; nothing is drawn by hand. (The viewer's screenshots are made by
tests/viz, docs/viewer.md.)
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FIGURES = {
    "docs/map-mechanism_I.png": [
        "map", "models/mechanism_I.urdf", "--grid", "x=0.12:0.24:61,y=0.10:0.20:51", "--fixed", "rz=0",
        "--metric", "kmin-trans", "--plot", "docs/map-mechanism_I.png"],
    "docs/map-mechanism_IV.png": [
        "map", "models/mechanism_IV.urdf", "--grid", "dx=0.09:0.16:36,z=0.185:0.23:46", "--metric",
        "e1.kmin-trans,rel.kmin-trans", "--plot", "docs/map-mechanism_IV.png"],
    "docs/sweep-mechanism_I.png": [
        "sweep", "models/mechanism_I.urdf", "--vary", "leg*_p.rest=0.06:0.12:7", "--vary",
        "leg*_p.stiffness=60:300:5", "--over", "x=0.14:0.22:9,y=0.11:0.19:9", "--fixed", "rz=0", "--metric",
        "kmin-trans", "--plot", "docs/sweep-mechanism_I.png"],
}


def command() -> list[str]:
    pm2e = Path(sys.executable).parent / "pm2e"
    return [str(pm2e)] if pm2e.exists() else [sys.executable, "-m", "pm2e_pin"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="print the commands only")
    args = ap.parse_args(argv)
    for figure, cmd in FIGURES.items():
        print("pm2e " + " ".join(f"'{a}'" if "*" in a else a for a in cmd))
        if not args.list:
            subprocess.run(command() + cmd, cwd=ROOT, check=True)
            print(f"-> {figure}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
