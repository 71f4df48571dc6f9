"""What ``pm2e check`` prints of its reports: the text summary (a line a pose, one for the model,
the totals) and the JSON object (plain JSON values only, a number that is not finite as null).
"""
from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from ..errors import printable
from .outcome import FAIL, PASS, SKIP, ModelReport, Outcome
from .pose_analysis import POSE_CHECKS


# ----------------------------------------------------------------------------- output


def summary_lines(report: ModelReport) -> list[str]:
    """One line per model and pose. A failing check has a line of its own; the same problem at
    several poses (e.g. a model kind the analysis does not cover) is one line naming them all."""
    lines = [_tagged(o.status, o.line, o.warning) for o in report.outcomes if o.pose is None]
    poses = list(dict.fromkeys(o.pose for o in report.outcomes if o.pose is not None))
    failures = [o for o in report.outcomes if o.status == FAIL and o.pose is not None]
    shown = set()
    for pose in poses:
        outcomes = [o for o in report.outcomes if o.pose == pose]
        if not any(o.status == FAIL for o in outcomes):
            lines.append(_pose_line(printable(report.model), printable(pose), outcomes))
        for o in (o for o in outcomes if o.status == FAIL and (o.check, o.detail) not in shown):
            shown.add((o.check, o.detail))
            same = [f"'{x.pose}'" for x in failures if (x.check, x.detail) == (o.check, o.detail)]
            where = f"pose {same[0]}" if len(same) == 1 else f"poses {', '.join(same)}"
            lines.append(f"FAIL  {printable(report.model)}: {printable(where)}: {o.check}: {o.detail}")
    if report.written:
        kept = (f" (pose{'s' if len(report.kept) > 1 else ''} {', '.join(repr(p) for p in report.kept)} did not "
                "compute: kept unchanged)" if report.kept else "")
        lines.append(f"wrote {report.written}{kept}")
    return lines


def _tagged(status: str, text: str, warning: str = "") -> str:
    if status == FAIL:
        return f"FAIL  {text}"
    return f"warn  {text}; {warning}" if warning else f"ok    {text}"


def _pose_line(model: str, pose: str, outcomes: list) -> str:
    parts = [o.detail if o.status == PASS else f"{o.check} not checked" for o in outcomes if o.check in POSE_CHECKS]
    n = sum(1 for o in outcomes if o.check not in POSE_CHECKS)
    parts.append(f"{n} expectation{'' if n == 1 else 's'} met" if n else "no expectations")
    warnings = "; ".join(o.warning for o in outcomes if o.warning)
    return _tagged(PASS, f"{model}: pose '{pose}': " + "; ".join(parts), warnings)


def totals_line(reports: list) -> str:
    counts = {s: sum(o.status == s for r in reports for o in r.outcomes) for s in (PASS, FAIL, SKIP)}
    failing = sum(not r.ok for r in reports)
    return (f"pm2e check: {len(reports)} model(s), {failing} failing; {counts[PASS]} checks passed, "
            f"{counts[FAIL]} failed, {counts[SKIP]} not checked")


def report_json(reports: list) -> dict:
    def outcome(o: Outcome) -> dict:
        d = asdict(o)
        del d["model"]
        return d
    return {"ok": all(r.ok for r in reports),
            "models": [{"model": r.model, "ok": r.ok, "expectation_file": r.expectation_file, "written": r.written,
                        "kept": r.kept, "checks": [outcome(o) for o in r.outcomes]} for r in reports]}

def json_safe(value):
    """Plain JSON values (RFC 8259): numpy numbers as Python ones, and a number that is not
    finite as null (the outcome that holds it has failed and says so in its detail)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
