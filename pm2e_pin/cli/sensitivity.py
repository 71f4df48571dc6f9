"""``pm2e sensitivity``: dK/dp and d(metric)/dp for model parameters, their relative elasticities, and
manufacturing tolerances propagated to the spread of K (:func:`pm2e_pin.studies.sensitivity.sensitivity`).

    pm2e sensitivity MODEL --pose P --params NAME,... [--metric M] [--tolerance NAME=+-T ...]
                     [--samples N] [--seed S] [--json]
    pm2e sensitivity MODEL --over GRID [--fixed ...] --metric M [--aggregate worst|mean] --params NAME,...
"""
from __future__ import annotations

import json

from ..errors import Pm2eError
from .common import (
    analysis_args,
    analysis_options,
    finite,
    load_args,
    load_model_design,
    loads_from_args,
    model_args,
    pose_args,
    pose_from_args,
)


def run(args) -> int:
    from ..labelled import LabelledMatrix
    from ..studies.sensitivity import sensitivity
    if not args.params:
        raise Pm2eError(None, "--params", "give the parameters, --params NAME,... ('pm2e sweep MODEL --parameters' "
                        "lists them)")
    design, base = load_model_design(args)
    mech = design.mechanism(base)
    options = analysis_options(args, loads_from_args(mech, args))
    if args.over:
        if any(getattr(args, k) for k in ("ee", "ee1", "ee2", "joints")):
            raise Pm2eError(None, "--over", "a grid takes --pose NAME for its other coordinates, not --ee/--joints")
        s = sensitivity(design, args.params, args.pose, args.over, args.metric, args.aggregate, args.fixed, base,
                        args.tolerance, args.samples, args.seed, options)
    else:
        if args.fixed:
            raise Pm2eError(None, "--fixed", "--fixed holds coordinates of a grid: give --over")
        explicit = any(getattr(args, k) for k in ("ee", "ee1", "ee2", "joints"))
        pose = pose_from_args(mech, args) if explicit else args.pose  # a name: each design's own named pose
        s = sensitivity(design, args.params, pose, None, args.metric, "worst", None, base, args.tolerance,
                        args.samples, args.seed, options)
    j = {"model": mech.files, **s.as_json()}
    if args.json:
        print(json.dumps(finite(j, mech.files), indent=2, allow_nan=False))
        return 0
    finite(j, mech.files)
    lines = [f"{mech.name}  sensitivities at {s.where} ({options.loading} loading; central differences, step 1e-4 of "
             f"each value, {s.evaluations} analyses)"]
    if s.K is not None:
        lines.append(LabelledMatrix(s.K, s.axes, s.axes).to_text("K:"))
    if s.metric is not None:
        lines.append(f"{s.metric} = {s.value:.6g} {s.metric_unit}")
    for k, p in enumerate(s.params):
        lines.append("")
        lines.append(f"{p.name} = {p.value:.6g} {p.unit} (step {p.step:.3g} {p.unit})")
        if s.dK is not None:
            e = s.elasticity_K(k)
            lines.append(LabelledMatrix(s.dK[k], s.axes, s.axes).to_text(f"  dK/d{p.name}, per {p.unit} (the units "
                                                                         "below, per " + p.unit + "):"))
            lines.append("  elasticity of K (|dK/dp| p / |K|): " + ("- (the value is 0)" if e is None else f"{e:.4g}"))
        if s.dm is not None:
            e = s.elasticity(k)
            lines.append(f"  d {s.metric} / d {p.name} = {s.dm[k]:.6g} {s.metric_unit} per {p.unit}; elasticity "
                         + ("- (the value is 0)" if e is None else f"{e:.4g}"))
    if s.tolerances:
        fo, mc = s.first_order, s.monte_carlo
        lines.append("")
        lines.append("tolerances (uniform, independent): " + ", ".join(f"{n} +-{t:g}" for n, t in s.tolerances.items()))
        if s.metric is not None:
            lines.append(f"  {s.metric}: first order std {fo['metric_std']:.4g}, bound +-{fo['metric_bound']:.4g} "
                         f"{s.metric_unit}; Monte-Carlo ({mc['samples']} samples, seed {mc['seed']}) std "
                         f"{mc['metric_std']:.4g}, largest deviation {mc['metric_max_deviation']:.4g}")
            ranked = sorted(fo["share"].items(), key=lambda kv: -kv[1])
            lines.append("  share of the variance (the dimension to make precise first): "
                         + ", ".join(f"{n} {100 * v:.1f} %" for n, v in ranked))
        if s.K is not None:
            import numpy as np
            lines.append(LabelledMatrix(np.array(fo["K_std"]), s.axes, s.axes).to_text("  std of K, first order:"))
            lines.append(LabelledMatrix(np.array(mc["K_std"]), s.axes, s.axes).to_text("  std of K, Monte-Carlo:"))
    print("\n".join(lines))
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("sensitivity", help="dK/dp and metric derivatives for model parameters; tolerances "
                       "propagated to the spread of K")
    model_args(p)
    pose_args(p)
    p.add_argument("--params", metavar="NAME,...", help="the parameters (names or patterns, as pm2e sweep --vary)")
    p.add_argument("--metric", metavar="METRIC", help="a map metric (kmin-trans, cond, ...) to differentiate too")
    p.add_argument("--over", metavar="GRID", help="a grid (as pm2e map --grid): differentiate the worst or mean "
                   "metric over it")
    p.add_argument("--fixed", metavar="SPEC", help="with --over: coordinates held at a value")
    p.add_argument("--aggregate", choices=("worst", "mean"), default="worst", help="with --over (default worst)")
    p.add_argument("--tolerance", action="append", metavar="NAME=+-T", help="a manufacturing tolerance of a "
                   "parameter (its unit): its spread of K, first order and by Monte-Carlo; repeat for more")
    p.add_argument("--samples", type=int, default=100, metavar="N", help="Monte-Carlo designs (default 100)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="the Monte-Carlo seed (default 0)")
    analysis_args(p)
    load_args(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run)
