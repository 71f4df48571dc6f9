"""A map's and a sweep's tables: CSV (one row per grid point or design) and NPZ (every array), written atomically.

Map CSV columns, in this order: the grid coordinates (named as in ``--grid`` and ``--fixed``), one
column per metric (named as in ``--metric``), ``reachable`` (1/0) and ``reason`` (why a pose is
not reachable; empty otherwise). A metric without a value (an unreachable pose, a free direction
of a singular K) is an empty cell: no non-finite number is written as a number. Units are in the
NPZ's ``units`` and in the command's text output.
"""
from __future__ import annotations

import csv
import io
import json

import numpy as np

from ..files import write_atomic


def number(v: float) -> str:
    """A finite number with 10 significant digits; an empty cell for NaN or infinity."""
    return f"{float(v):.10g}" if np.isfinite(v) else ""


def map_csv(m, metrics: list[str]) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    coords = list(m.grid.names) if m.grid is not None else []
    w.writerow(coords + list(metrics) + ["reachable", "reason"])
    cols = [m.coordinates[c] for c in coords]
    vals = [m.metrics[name] for name in metrics]
    for k in range(len(m)):
        w.writerow([number(c[k]) for c in cols] + [number(v[k]) for v in vals] +
                   [1 if m.reachable[k] else 0, m.reason[k]])
    return out.getvalue()


def write_map_csv(m, metrics: list[str], path: str) -> None:
    write_atomic(path, map_csv(m, metrics), "CSV table")


def map_meta(m, model_name: str, chart_text: str) -> dict:
    return {"model": m.model, "name": model_name, "axes": list(m.axes), "loading": m.loading,
            "structural": m.structural, "frame": m.frame, "loads": m.loads, "hold": m.hold, "route": m.route,
            "pose_chart": chart_text, "grid": m.grid.describe() if m.grid is not None else None,
            "shape": list(m.shape), "partial": bool(m.partial), "units": dict(m.units), "summary": m.summary(),
            "notes": list(m.notes)}


def write_map_npz(m, path: str, model_name: str, chart_text: str) -> None:
    """Every array of the map; ``coord:NAME`` and ``metric:NAME`` for the coordinates and metrics,
    ``meta`` one JSON string (model, options, units, route, whether partial)."""
    arrays = {"K": m.K, "wrench": m.wrench, "residual": m.residual, "q": m.q, "reachable": m.reachable,
              "reason": np.array(m.reason, dtype=str), "routes": m.routes, "axes": np.array(m.axes, dtype=str),
              "meta": np.array(json.dumps(map_meta(m, model_name, chart_text)))}
    for name, v in m.coordinates.items():
        arrays[f"coord:{name}"] = v
    for name, v in m.metrics.items():
        arrays[f"metric:{name}"] = v
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomic(path, buf.getvalue(), "NPZ file")


def sweep_csv(sweep) -> str:
    """One row per design: the varied parameters (named as in ``--vary``), per metric its worst and
    mean over the workspace, the reachable and total grid points, and why a design has no value."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    head = [p.name for p in sweep.parameters]
    for name in sweep.metric_names:
        head += [f"worst:{name}", f"mean:{name}"]
    w.writerow(head + ["reachable", "points", "reason"])
    for k in range(len(sweep)):
        row = [number(sweep.values[p.name][k]) for p in sweep.parameters]
        for name in sweep.metric_names:
            row += [number(sweep.worst[name][k]), number(sweep.mean[name][k])]
        w.writerow(row + [int(sweep.reachable[k]), int(sweep.points), sweep.reason[k]])
    return out.getvalue()


def write_sweep_csv(sweep, path: str) -> None:
    write_atomic(path, sweep_csv(sweep), "CSV table")


def write_sweep_npz(sweep, path: str) -> None:
    arrays = {"reachable": sweep.reachable, "reason": np.array(sweep.reason, dtype=str),
              "meta": np.array(json.dumps(sweep.meta()))}
    for p in sweep.parameters:
        arrays[f"param:{p.name}"] = sweep.values[p.name]
    for name in sweep.metric_names:
        arrays[f"worst:{name}"] = sweep.worst[name]
        arrays[f"mean:{name}"] = sweep.mean[name]
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomic(path, buf.getvalue(), "NPZ file")
