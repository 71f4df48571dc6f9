"""``pm2e check --update``: the current values of every quantity written into the expectation file
for sign-off, keeping its settings, tolerances and bounds (atomically, never a half-written file).
"""
from __future__ import annotations

import math
from pathlib import Path


from .. import __version__
from ..errors import Pm2eError
from ..files import write_atomic
from ..model.mechanism import Mechanism
from .expectations import ExpectationFile, read_expectations, signed_off
from .outcome import FAIL, ModelReport
from .outcome import problem_text
from .pose_analysis import SOURCE, PoseAnalysis, all_quantities, measure, real_numbers


ROUND_OFF = 1e-10  # relative to the largest value of a kind: what round-off may reach (--update)

# ----------------------------------------------------------------------------- --update


def signed_values(a: PoseAnalysis) -> dict | None:
    """Quantity key -> current value at the pose, for sign-off (None: the pose did not compute)."""
    if a.singular:
        return {"singular": True}
    if "stiffness" not in a.results or a.errors.get("mobility analysis"):
        return None
    axes = a.results["stiffness"].result.K.rows
    values = {}
    for q in all_quantities(axes, bool(a.settings["load"])):
        if SOURCE.get(q.kind, "stiffness") not in a.results:
            continue  # e.g. the mobility of a model kind that has no mobility analysis
        try:
            values[q.key] = measure(a, q)
        except Pm2eError:
            continue  # e.g. a deflection where K is singular: not written
    return _signed_entries(values, a.settings)


def _signed_entries(values: dict, settings: dict) -> dict:
    """The entries ``--update`` writes. A value whose tolerance max(atol, rtol |v|) lies below the
    round-off of its kind (ROUND_OFF of the largest |value| of K, of the wrench, of the deflection,
    or of one list) is written with that round-off as its own atol, and as 0.0 if it is no larger,
    so that the file also passes where the last digits come out differently."""
    def family(key):
        return key if isinstance(values[key], list) else key.split("[")[0]
    scale = {}
    for key, v in values.items():
        scale[family(key)] = max([scale.get(family(key), 0.0)] + [abs(x) for x in real_numbers(v)])
    out = {}
    for key, v in values.items():
        elements = real_numbers(v)
        noise = ROUND_OFF * scale[family(key)]
        if not elements or noise <= max(settings["atol"], settings["rtol"] * min(abs(x) for x in elements)):
            out[key] = v
            continue
        atol = _round_up(noise)
        clean = [0.0 if abs(x) <= atol else x for x in elements]
        out[key] = {"value": clean if isinstance(v, list) else clean[0], "atol": atol}
    return out


def _round_up(x: float) -> float:
    """``x`` rounded up to one significant digit (2.46e-8 -> 3e-8)."""
    e = math.floor(math.log10(x))
    return math.ceil(x / 10 ** e) * 10.0 ** e


def write_update(report: ModelReport, mech: Mechanism, old: ExpectationFile, analyses, path: Path):
    """Write the signed-off values (atomically: the old file stays whole until the new one is
    complete). A pose that does not compute keeps its old table unchanged."""
    values = {a.pose: signed_values(a) for a in analyses}
    failed = [p for p, v in values.items() if v is None]
    kept = [p for p in failed if p in old.poses]
    header = [f"pm2e check expectations for {Path(report.model).name} ({mech.name}).",
              f"Written by `pm2e check --update` (pm2e-pin {__version__}): the values computed now, for sign-off.",
              "Review the differences, then commit. Format: docs/ci-checks.md."]
    header += [f"Pose '{p}' did not assemble or K was not computable: its table "
               + ("is kept from the previous file, unchanged." if p in kept else "is not written.") for p in failed]
    try:
        write_atomic(path, signed_off(old, values, header), "expectation file")
    except Pm2eError as exc:
        report.add(None, "expectation file", FAIL, problem_text(exc, report.model))
        return old
    report.written = str(path)
    report.kept = kept
    report.expectation_file = str(path)
    return read_expectations(path)  # what a later check reads: the writer must round-trip
