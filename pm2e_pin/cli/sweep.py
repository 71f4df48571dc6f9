"""``pm2e sweep``: design sweeps over model parameters, each design mapped over a workspace grid.

    pm2e sweep MODEL --vary NAME=START:STOP:N [--vary ...] --over GRID [--fixed ...] --metric ...
               [--set NAME=VALUE,...] [--csv sweep.csv] [--plot sweep.png] [--out sweep.npz]
    pm2e sweep MODEL --parameters        the parameters a design can change, with their values and units
"""
from __future__ import annotations

import json
import sys

import numpy as np

from ..errors import Pm2eError
from ..files import write_each
from .common import analysis_options, check_output_paths, finite, load_model_design, loads_from_args, model_args
from .map import EXIT_INTERRUPTED, add_study_args, check_outputs


def run(args) -> int:
    design, base = load_model_design(args)
    if args.parameters:
        print(parameters_text(design, base))
        return 0
    if not args.vary:
        raise Pm2eError(None, "--vary", "give at least one --vary NAME=START:STOP:N (--parameters lists the names)")
    if not args.over:
        raise Pm2eError(None, "--over", "give the workspace grid, --over NAME=START:STOP:N,...")
    if not args.metric:
        raise Pm2eError(None, "--metric", "give the metrics, e.g. --metric kmin-trans")
    check_outputs(args)
    from ..studies.sweeps import design_sweep
    mech = design.mechanism(base)
    check_output_paths(args, mech)
    s = design_sweep(design, args.vary, args.over, args.metric, args.fixed, args.pose, base, args.workers,
                     args.scheduler, options=analysis_options(args, loads_from_args(mech, args)),
                     route=args.route, chunk_size=args.chunk_size)
    if not s.reachable.any() and not s.partial:
        first = next((r for r in s.reason if r), "")
        raise Pm2eError(mech.files, "--over", f"no design reaches any grid point (first design: {first})")
    written = write_outputs(mech, s, args)
    if args.json:
        print(json.dumps(finite(sweep_json(mech, s, written), mech.files), indent=2, allow_nan=False))
    else:
        print(sweep_text(mech, s, args, written))
    if s.partial:
        print(f"pm2e: sweep interrupted: {s.computed()} of {len(s)} designs computed; the outputs hold them "
              "(marked partial)", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def write_outputs(mech, s, args) -> list[str]:
    from ..studies.map_plots import plot_sweep
    from ..studies.tables import write_sweep_csv, write_sweep_npz
    return write_each([(args.out, lambda: write_sweep_npz(s, args.out)),
                       (args.csv, lambda: write_sweep_csv(s, args.csv)),
                       (args.plot, lambda: plot_sweep(s, args.plot, mech.name))])


def _num(v) -> str:
    return f"{v:.6g}" if np.isfinite(v) else "-"


def sweep_text(mech, s, args, written) -> str:
    head = [p.name for p in s.parameters]
    lines = [f"{mech.name}  sweep of {', '.join(f'{p.name} ({p.unit})' for p in s.parameters)}: {len(s)} designs, "
             f"each over {s.grid_text} ({s.points} poses)", s.chart_text]
    cols = head + [f"worst {n} ({s.units[n]})" for n in s.metric_names] + \
        [f"mean {n}" for n in s.metric_names] + ["reachable"]
    rows = []
    for k in range(len(s)):
        rows.append([_num(s.values[p.name][k]) for p in s.parameters] +
                    [_num(s.worst[n][k]) for n in s.metric_names] + [_num(s.mean[n][k]) for n in s.metric_names] +
                    [f"{s.reachable[k]}/{s.points}" + (f"  {s.reason[k]}" if s.reason[k] else "")])
    width = [max(len(c), *(len(r[i]) for r in rows)) if i < len(cols) - 1 else 0 for i, c in enumerate(cols)]
    lines.append("  ".join(c.rjust(w) for c, w in zip(cols, width)))
    for r in rows[:60]:
        lines.append("  ".join(v.rjust(w) for v, w in zip(r, width)))
    if len(rows) > 60:
        lines.append(f"... {len(rows) - 60} more designs (--csv writes them all)")
    if s.best is not None:
        first = s.metric_names[0]
        setting = ",".join(f"{n}={v:.6g}" for n, v in s.settings(s.best).items())
        among = " among the designs computed" if s.partial else ""
        lines.append(f"best design{among} (the best worst {first} over the most reachable poses, {s.reachable[s.best]} "
                     f"of {s.points}): {setting}: worst {first} {_num(s.worst[first][s.best])} {s.units[first]}")
        lines.append(f"inspect it: pm2e stiffness {args.model} --set '{setting}'")
    if s.partial:
        lines.append(f"partial: interrupted after {s.computed()} of {len(s)} designs; the others are not computed")
    if written:
        lines.append("wrote " + ", ".join(written))
    return "\n".join(lines)


def sweep_json(mech, s, written) -> dict:
    designs = []
    for k in range(len(s)):
        designs.append({"parameters": {p.name: float(s.values[p.name][k]) for p in s.parameters},
                        "worst": {n: _finite_or_none(s.worst[n][k]) for n in s.metric_names},
                        "mean": {n: _finite_or_none(s.mean[n][k]) for n in s.metric_names},
                        "reachable": int(s.reachable[k]), "reason": s.reason[k]})
    return {"model": mech.files, **s.meta(), "designs": designs,
            "best_design": s.assignments(s.best) if s.best is not None else None, "written": written}


def _finite_or_none(v):
    return float(v) if np.isfinite(v) else None


def parameters_text(design, base: dict) -> str:
    params = design.parameters()
    lines = [f"{len(params)} parameters ({'; '.join(f'{k}={v:g}' for k, v in base.items()) or 'as in the file'}):"]
    for p in params.values():
        value = base.get(p.name, p.value)
        shown = "unset" if value is None else f"{value:.6g}"
        lines.append(f"  {p.name} = {shown} {p.unit}")
    return "\n".join(lines)


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="design sweep: map the workspace for every design of varied model parameters")
    model_args(p)
    p.add_argument("--vary", action="append", metavar="NAME=START:STOP:N", help="a parameter (or several, "
                   "NAME,NAME2=..., or a pattern, 'leg*_r1.stiffness') and its N >= 2 values; repeat for more")
    p.add_argument("--over", metavar="GRID", help="the workspace grid, NAME=START:STOP:N,... (as pm2e map --grid)")
    p.add_argument("--parameters", action="store_true", help="list the model's parameters and exit")
    add_study_args(p, grid=False)
    p.add_argument("--out", metavar="FILE.npz", help="the sweep's arrays")
    p.add_argument("--csv", metavar="FILE.csv", help="one row per design: parameters, worst and mean of each metric")
    p.add_argument("--plot", metavar="FILE.png", help="the first metric's worst (and mean) value per design")
    p.set_defaults(func=run)

