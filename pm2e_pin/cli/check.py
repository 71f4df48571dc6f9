"""``pm2e check``: models under CI against their expectation files (docs/ci-checks.md)."""
from __future__ import annotations


def run(args) -> int:
    from ..check.checks import run_check
    return run_check(args)


def add_parser(sub) -> None:
    from ..check.checks import add_check_arguments
    p = sub.add_parser("check", help="validate models and compare them with their expectation files (for CI)")
    add_check_arguments(p)
    p.set_defaults(func=run)
