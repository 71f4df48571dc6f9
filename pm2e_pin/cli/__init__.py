"""``pm2e``: the command line, one module per command.

    pm2e info MODEL
    pm2e stiffness MODEL --pose NAME [--loading thesis|exact|none] [--moment-arm ee|base] [--json]
    pm2e stiffness MODEL --ee x=0.18,y=0.147,rz=0
    pm2e wrench MODEL --pose NAME [--relative-to POSE] [--frame ee|measurement|world] [--json]
    pm2e view MODEL --pose NAME [--wrench fx=..,fy=..,mz=.. | --ee1-wrench .. --ee2-wrench ..] [--scale S]
              [--chain CHAIN] [--html OUT.html]
    pm2e check MODEL... [--expect FILE] [--update] [--junit-xml OUT.xml] [--json]
    pm2e reproduce [--json|--markdown] [--models DIR] [-o FILE]
    pm2e validate MODEL DATA [--models none,thesis,exact,differential] [--report DIR] [--static] [--power]
    pm2e simulate-measurements MODEL [--poses ...] [--displacements ...] --truth VARIANT -o DATA [--noise ...]
              [--seed ...]

Each command module has ``add_parser(sub)`` and ``run(args)``: it parses its options, calls the
stage that computes the answer, and prints it. Bad input prints one line
``pm2e: error: FILE: ELEMENT: PROBLEM`` and exits with status 2.
"""
from __future__ import annotations

import argparse
import sys

from .. import __version__
from ..errors import Pm2eError
from . import check, info, reproduce, simulate_measurements, stiffness, validate, view, wrench
from .common import parse_joint_stiffness  # noqa: F401 - part of the CLI's Python API

COMMANDS = (info, stiffness, wrench, view, check, reproduce, validate, simulate_measurements)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pm2e", description="Cartesian stiffness of parallel manipulators "
                                 "(Hoevenaars 2016) with Pinocchio.")
    ap.add_argument("--version", action="version", version=f"pm2e-pin {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except Pm2eError as exc:
        print(f"pm2e: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
