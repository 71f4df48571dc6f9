"""Stage 4, models under CI: ``pm2e check`` (validation at every named pose, expectation files,
JUnit XML) and its pytest plugin. May import: statics, kinematics, formats, model, errors, labelled.

    from pm2e_pin.check import check_model
    report = check_model("models/mechanism_I.urdf")     # against models/mechanism_I.expect.toml
    print(report.ok, [o.line for o in report.outcomes])
"""
from __future__ import annotations

import importlib

#: the API of pm2e check: name -> module
API = {"check_model": "checks", "run_check": "checks", "expectation_path": "checks", "summary_lines": "checks",
       "totals_line": "checks", "report_json": "checks", "POSE_CHECKS": "checks", "Outcome": "outcome",
       "ModelReport": "outcome", "PASS": "outcome", "FAIL": "outcome", "SKIP": "outcome",
       "read_expectations": "expectations", "write_junit_xml": "junit"}
__all__ = sorted(API)


def __getattr__(name: str):
    if name in API:
        return getattr(importlib.import_module(f"{__name__}.{API[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
