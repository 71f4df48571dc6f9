"""``pm2e map``: a stiffness map over a grid or a list of poses (:func:`pm2e_pin.studies.maps.stiffness_map`).

    pm2e map MODEL --grid x=0.12:0.24:61,y=0.10:0.20:51 --fixed rz=0 --metric kmin-trans,cond
    pm2e map MODEL --poses path.csv --fixed rz=0 --metric kmin-trans --csv along.csv
              [--loading thesis|exact|none] [--out map.npz] [--csv map.csv] [--plot map.png]
              [--workers N | --scheduler ADDRESS]
"""
from __future__ import annotations

import argparse
import json
import sys

from ..errors import Pm2eError
from ..files import write_each
from .common import (
    LOADING_HELP,
    analysis_args,
    analysis_options,
    check_output_paths,
    finite,
    frame_arg,
    load_args,
    load_model,
    loads_from_args,
    model_args,
)

EXIT_INTERRUPTED = 130


def add_study_args(p: argparse.ArgumentParser, grid: bool = True) -> None:
    """The options a map and a sweep share: the grid (``grid``: a map's --grid; a sweep has --over), the
    metrics, the analysis, scale-out."""
    if grid:
        where = p.add_mutually_exclusive_group(required=True)
        where.add_argument("--grid", metavar="SPEC",
                           help="NAME=START:STOP:N,... the grid's coordinates of the pose chart (N >= 2 points from "
                           "START to STOP, both included): x y rz (planar), x y z roll pitch yaw; a PM2E: e1.x ... "
                           "e2.yaw, the midpoint x y z and the opening dx dy dz = EE2 - EE1")
        where.add_argument("--poses", metavar="FILE.csv",
                           help="a list of poses (a trajectory, samples): a CSV table whose header names coordinates "
                           "of the pose chart (m, rad), one pose a row, mapped in the file's order")
    p.add_argument("--fixed", metavar="SPEC", help="NAME=VALUE,... coordinates held at a value (others: the base pose)")
    p.add_argument("--pose", metavar="NAME", help="the base pose that gives the coordinates neither --grid nor "
                   "--fixed sets (default: the home pose)")
    p.add_argument("--metric", required=grid, metavar="LIST", help="comma-separated: kmin-trans kmax-trans kmin-rot "
                   "kmax-rot cond-trans cond-rot cond compliance-along=fx deflection:fx=1,fz=-2 deflection-rot:... "
                   "K[x,x]; a PM2E's block metrics e1./e2./rel. (e.g. rel.kmin-trans)")
    analysis_args(p)
    frame_arg(p)
    load_args(p)
    p.add_argument("--workers", type=int, metavar="N", help="run on a Dask LocalCluster of N worker processes "
                   "(pip install 'pm2e-pin[dask]')")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a running Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--route", choices=("auto", "batched", "per-pose"), default="auto",
                   help="auto (default): the batched engine where it covers the analysis, else pose by pose")
    p.add_argument("--chunk-size", type=int, metavar="N", help="poses per chunk (a Dask task; the unit of a partial "
                   "result)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def check_outputs(args) -> None:
    """Refuse bad output options before any computation (a plot of a 4-D grid, chunks of 0 poses)."""
    if args.chunk_size is not None and args.chunk_size < 1:
        raise Pm2eError(None, "--chunk-size", f"{args.chunk_size}: give at least 1 pose per chunk")


def run(args) -> int:
    from ..studies.grids import make_grid
    from ..studies.maps import stiffness_map
    from ..studies.metrics import parse_metrics, split_metrics
    check_outputs(args)
    mech = load_model(args)
    check_output_paths(args, mech)
    names = split_metrics(args.metric)
    if args.poses is not None:
        from ..studies.pose_lists import read_pose_list
        if args.plot:
            raise Pm2eError(None, "--plot", "a plot shows a grid; a list of poses (--poses) is written by --csv or "
                            "--out")
        grid = read_pose_list(mech, args.poses, args.fixed, args.pose, metrics=len(names))
    else:
        grid = make_grid(mech, args.grid, args.fixed, args.pose, metrics=len(names))
    parse_metrics(mech, names)  # an unknown metric before any work
    if args.plot and len(grid.shape) > 3:
        raise Pm2eError(None, "--plot", f"a plot shows 1-, 2- or 3-dimensional grids; --grid has {len(grid.shape)} "
                        "coordinates (write --csv or --out instead)")
    m = stiffness_map(mech, grid, analysis_options(args, loads_from_args(mech, args)), metrics=names,
                      route=args.route, workers=args.workers, scheduler=args.scheduler, chunk_size=args.chunk_size)
    summary = map_summary(mech, m, names)
    if not m.reachable.any() and not m.partial:
        first = next((r for r in m.reason if r), "")
        raise Pm2eError(mech.files, "--poses" if args.poses is not None else "--grid",
                        f"every one of the {len(m)} poses is unreachable (first: {first})")
    written = write_outputs(mech, m, names, args)
    summary["written"] = written
    if args.json:
        print(json.dumps(finite(summary, mech.files), indent=2, allow_nan=False))
    else:
        print(map_text(mech, m, names, summary))
    if m.partial:
        print(f"pm2e: map interrupted: {summary['computed']} of {len(m)} poses computed; the outputs hold them "
              "(marked partial)", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def write_outputs(mech, m, names, args) -> list[str]:
    from ..studies.map_plots import plot_map
    from ..studies.tables import write_map_csv, write_map_npz
    chart = m.grid.chart.describe()
    return write_each([(args.out, lambda: write_map_npz(m, args.out, mech.name, chart)),
                       (args.csv, lambda: write_map_csv(m, names, args.csv)),
                       (args.plot, lambda: plot_map(m, args.plot, names, mech.name, chart))])


def _where(m, k: int) -> str:
    where = ",".join(f"{name}={m.coordinates[name][k]:.6g}" for name in m.grid.varied)
    return f"pose {k + 1} ({where})" if args_listed(m) else where


def args_listed(m) -> bool:
    """Whether the map is of a list of poses (its extremes are named by their row too)."""
    from ..studies.pose_lists import PoseList
    return isinstance(m.grid, PoseList)


def map_summary(mech, m, names) -> dict:
    import numpy as np

    from ..studies.metrics import finite_mean
    s = m.summary()
    out = {"model": mech.files, "grid": m.grid.describe(), "pose_chart": m.grid.chart.describe(),
           "loading": m.loading, "structural": m.structural, "frame": m.frame, "loads": m.loads, "route": m.route,
           "poses": s["poses"], "computed": s["poses"] - s["not_computed"], "reachable": s["reachable"],
           "unreachable": s["unreachable"], "batched": s["batched"], "per_pose": s["per_pose"],
           "partial": m.partial, "metrics": {}}
    for name in names:
        v = m.metrics[name]
        ok = np.isfinite(v)
        entry = {"unit": m.units[name], "values": int(ok.sum()), "without_value": int((m.reachable & ~ok).sum())}
        if ok.any():
            lo, hi = int(np.nanargmin(np.where(ok, v, np.nan))), int(np.nanargmax(np.where(ok, v, np.nan)))
            entry.update({"min": float(v[lo]), "min_at": _where(m, lo), "max": float(v[hi]), "max_at": _where(m, hi),
                          "mean": finite_mean(v)})
        out["metrics"][name] = entry
    return out


def map_text(mech, m, names, s) -> str:
    lines = [f"{mech.name}  map over {s['grid']}: {s['poses']} poses, {s['reachable']} reachable, "
             f"{s['unreachable']} unreachable" + (f", {s['poses'] - s['computed']} not computed (interrupted)"
                                                 if m.partial else ""),
             s["pose_chart"],
             f"loading: {m.loading}: {LOADING_HELP[m.loading]}" + ("" if m.structural else
                                                                  "; no structural compliance (Eq. 3.18)"),
             f"route: {m.route}; {s['batched']} poses batched, {s['per_pose']} by the single-pose API"]
    if m.loads:
        from ..statics.loads import loads_text
        held = "a clamp on the end-effector(s)" if m.hold == "fixture" else "the actuated joints"
        lines.append(f"loads: {loads_text(m.loads)}; the pose held by {held}")
    for name in names:
        e = s["metrics"][name]
        if "min" not in e:
            lines.append(f"{name} ({e['unit']}): no value at any pose")
            continue
        extra = (f"; {e['without_value']} reachable poses without a value (a free direction)"
                 if e["without_value"] else "")
        lines.append(f"{name} ({e['unit']}): min {e['min']:.6g} at {e['min_at']}; max {e['max']:.6g} at "
                     f"{e['max_at']}; mean {e['mean']:.6g}{extra}")
    if s.get("written"):
        lines.append("wrote " + ", ".join(s["written"]))
    return "\n".join(lines)


def add_parser(sub) -> None:
    p = sub.add_parser("map", help="workspace stiffness map over a grid or a list of poses: metrics, CSV, NPZ, plot")
    model_args(p)
    add_study_args(p)
    p.add_argument("--out", metavar="FILE.npz", help="every array of the map (K, wrench, q, metrics, reasons)")
    p.add_argument("--csv", metavar="FILE.csv", help="one row per grid point: coordinates, metrics, reachable, reason")
    p.add_argument("--plot", metavar="FILE.png", help="the metrics over the grid (1-D line, 2-D heat map, 3-D slices)")
    p.set_defaults(func=run)
