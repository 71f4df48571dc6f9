"""``pm2e design``: stiffness-driven dimensional synthesis (:func:`pm2e_pin.studies.design.design`).

    pm2e design MODEL --vary NAME=LO:HI [--vary ...] --over GRID [--fixed SPEC] [--pose NAME]
         --objective 'min|max worst|mean METRIC' [--objective ... (a Pareto front)]
         [--constraint 'worst|mean METRIC <=|>= VALUE' ...] [--starts N] [--seed S]
         [--out BEST_MODEL] [--report DIR] [--json] [--plot FILE.png] [--csv FRONT.csv]

Exit status: 0 optimal, 1 infeasible (the least-violating design is printed, nothing is written as
the best model), 2 bad input, 130 stopped by Ctrl-C (the best design so far, marked stopped).
"""
from __future__ import annotations

import json
import sys

from ..errors import Pm2eError
from .common import analysis_options, check_output_paths, finite, load_model_design, loads_from_args, model_args
from .map import EXIT_INTERRUPTED, add_study_args, check_outputs

EXIT_INFEASIBLE = 1
REPORT_COMMAND = "pm2e design"


def run(args) -> int:
    from ..files import check_report_folder
    from ..studies.design import make_problem
    if args.metric:
        raise Pm2eError(None, "--metric", "pm2e design takes --objective and --constraint (each names its metric)")
    if not args.vary:
        raise Pm2eError(None, "--vary", "give at least one --vary NAME=LO:HI ('pm2e sweep MODEL --parameters' "
                        "lists the names)")
    if not args.over:
        raise Pm2eError(None, "--over", "give the workspace grid, --over NAME=START:STOP:N,...")
    if not args.objective:
        raise Pm2eError(None, "--objective", "give the objective, e.g. --objective 'max worst kmin-trans'")
    check_outputs(args)
    design, base = load_model_design(args)
    mech = design.mechanism(base)
    check_output_paths(args, mech)
    check_companions(args, design, mech)
    if args.report:
        from .common import input_files
        check_report_folder(args.report, REPORT_COMMAND, "--report", input_files(args, mech))
    if args.starts < 1:
        raise Pm2eError(None, "--starts", f"{args.starts}: give at least 1 start")
    problem = make_problem(design, args.vary, args.over, args.objective, args.constraint or (), args.fixed,
                           args.pose, base, analysis_options(args, loads_from_args(mech, args)),
                           route=args.route, chunk_size=args.chunk_size)
    if len(problem.objectives) == 2:
        return run_pareto(args, mech, problem)
    if args.csv:
        raise Pm2eError(None, "--csv", "the table of a Pareto front: give two --objective")
    from ..studies.design import design as solve
    r = solve(None, problem=problem, starts=args.starts, seed=args.seed, workers=args.workers,
              scheduler=args.scheduler)
    try:
        written, notes = write_outputs(args, mech, design, r)
    except Pm2eError:  # a file that cannot be written: the design found is shown all the same, then the error
        show_design(args, mech, r, [], [])
        raise
    show_design(args, mech, r, written, notes)
    if r.status == "stopped":
        print("pm2e: design interrupted: the best design so far is shown (status stopped)", file=sys.stderr)
        return EXIT_INTERRUPTED
    if r.status == "infeasible":
        print("pm2e: design: no design meets the constraints with every pose reachable; the least-violating one "
              "is shown (status infeasible)", file=sys.stderr)
        return EXIT_INFEASIBLE
    return 0


def show_design(args, mech, r, written: list, notes: list) -> None:
    """The result on the standard output: one JSON object (``--json``) or the text summary."""
    out = {"model": mech.files, **r.as_json(), "written": written}
    out["notes"] = out["notes"] + notes
    if args.json:
        print(json.dumps(finite(out, mech.files), indent=2, allow_nan=False))
    else:
        print(design_text(mech, r, args, written, notes))


def write_outputs(args, mech, design, r) -> tuple[list, list]:
    """Write what was asked for; (the paths written, notes on them)."""
    from ..files import write_each
    from ..studies import design_plots
    notes: list = []
    writes = [(args.plot, lambda: design_plots.plot_convergence(r, args.plot, mech.name))]
    if r.violation == 0 and r.x is not None:
        writes.insert(0, (args.out, lambda: write_model(args, design, r.assignments(), notes)))
    if args.report:
        writes.append((args.report, lambda: design_plots.write_report(args.report, r, mech, design,
                                                                      REPORT_COMMAND)))
    return write_each(writes), notes


def write_model(args, design, values: dict, notes: list) -> list[str]:
    """The best design as the input's model files, the changed values only, read back and checked
    before anything is written (:func:`pm2e_pin.formats.edit.write_design`); the files written."""
    from ..formats.edit import write_design
    from .export import export_text
    written, more = write_design(design, values, args.model, args.out, args.extension,
                                 getattr(args, "closures", None), export_text, args.ee_link,
                                 getattr(args, "ee_directions", None))
    notes.extend(more)
    return written


def check_companions(args, design, mech) -> None:
    """The files --out may write beside it: neither an input nor another output (before the run)."""
    from ..files import check_outputs
    from ..formats.edit import companions
    from .common import input_files
    if not args.out:
        return
    extra = companions(design, args.model, args.out, args.extension, getattr(args, "closures", None))
    outputs = [("--out", args.out)] + [("--out (beside it)", p) for p in extra]
    outputs += [(o, getattr(args, k)) for k, o in (("plot", "--plot"), ("csv", "--csv")) if getattr(args, k, None)]
    check_outputs(outputs, input_files(args, mech))


def _n(v) -> str:
    return "-" if v is None else f"{v:.6g}"


def design_text(mech, r, args, written, notes=()) -> str:
    j = r.as_json()
    g = j["objective"]
    p = r.problem
    lines = [f"{mech.name}  design of {', '.join(f'{b.name} ({b.unit}, {b.lo:g} to {b.hi:g})' for b in p.bounds)} "
             f"over {args.over}: status {r.status}"]
    lines.append(f"objective: {g['sense']} {g['aggregate']} {g['metric']}: {_n(j['start']['objective'])} -> "
                 f"{_n(g['value'])} {g['unit']}" + ("" if j["start"]["feasible"] else
                                                    f"  (the file's design is infeasible: "
                                                    f"{j['start']['reason'] or 'a constraint is not met'})"))
    for b in p.bounds:
        lines.append(f"  {b.name}: {j['start']['parameters'][b.name]:.6g} -> {j['parameters'][b.name]:.6g} {b.unit}")
    for c in j["constraints"]:
        state = "active" if c["active"] else ("met" if c["met"] else "NOT MET")
        lines.append(f"constraint {c['constraint']}: {_n(c['value'])} {c['unit']} ({state})")
    plural = "s" if len(r.starts) != 1 else ""
    lines.append(f"{len(r.starts)} start{plural} (seed {args.seed}), {j['iterations']} SLSQP iterations, "
                 f"{j['evaluations']} designs analysed (each over {r.grid_points()} poses)")
    for note in r.notes:
        lines.append(f"note: {note}")
    if r.status != "infeasible":
        setting = ",".join(f"{n}={v:.9g}" for n, v in p.settings(r.x).items())
        lines.append(f"inspect it: pm2e map {args.model} --set '{setting}' --grid {args.over} ...")
    if written:
        lines.append("wrote " + ", ".join(written))
    lines += [f"note: {note}" for note in notes]
    return "\n".join(lines)


def run_pareto(args, mech, problem) -> int:
    from ..files import write_each
    from ..studies import design_plots
    from ..studies.pareto import pareto
    if args.out or args.report:
        raise Pm2eError(None, "--out" if args.out else "--report", "a Pareto front has many designs: write its "
                        "table (--csv) and plot (--plot), then design the one you pick")
    front = pareto(problem, args.pareto_points, args.starts, args.seed, args.workers, args.scheduler)
    rows = front.rows()
    written = write_each([(args.csv, lambda: design_plots.write_front_csv(front, args.csv)),
                          (args.plot, lambda: design_plots.plot_front(front, args.plot, mech.name))])
    f1, f2 = problem.objectives
    if args.json:
        out = {"model": mech.files, "objectives": [g.text for g in problem.objectives],
               "units": {g.text: g.metric.unit for g in problem.objectives}, "front": rows,
               "status": "stopped" if front.partial else "optimal", "written": written}
        print(json.dumps(finite(out, mech.files), indent=2, allow_nan=False))
    else:
        print(f"{mech.name}  Pareto front of '{f1.text}' and '{f2.text}' over {args.over} (epsilon-constraint on "
              f"the second): {len(rows)} designs")
        for row in rows:
            params = ", ".join(f"{n}={v:.6g}" for n, v in row["parameters"].items())
            vals = "; ".join(f"{k}: {_n(v)}" for k, v in row["objectives"].items())
            print(f"  {vals}  ({params}) [{row['status']}]")
        if written:
            print("wrote " + ", ".join(written))
    if front.partial:
        print("pm2e: design interrupted: the front's designs so far are shown", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("design", help="dimensional synthesis: the parameters that optimise a stiffness metric "
                       "over a workspace grid")
    model_args(p)
    p.add_argument("--vary", action="append", metavar="NAME=LO:HI", help="a parameter (as pm2e sweep --vary: "
                   "a name, NAME,NAME2 or a pattern 'leg*_p.rest') and its bounds; repeat for more")
    p.add_argument("--over", metavar="GRID", help="the workspace grid, NAME=START:STOP:N,... (as pm2e map --grid); "
                   "every pose of it must stay reachable")
    p.add_argument("--objective", action="append", metavar="'min|max worst|mean METRIC'",
                   help="what to optimise, e.g. 'max worst kmin-trans'; twice: a Pareto front")
    p.add_argument("--constraint", action="append", metavar="'worst|mean METRIC <=|>= VALUE'",
                   help="a bound on a metric over the grid, e.g. 'worst cond-trans <= 20'; repeat for more")
    p.add_argument("--starts", type=int, default=4, metavar="N", help="SLSQP starts: the file's design, then a "
                   "Latin hypercube (default 4)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="the Latin hypercube's seed (default 0)")
    p.add_argument("--pareto-points", type=int, default=5, metavar="N", help="two objectives: designs on the "
                   "front (default 5)")
    add_study_args(p, grid=False)
    p.add_argument("--out", metavar="BEST_MODEL", help="the best design as a model file (the input with the "
                   "changed values)")
    p.add_argument("--report", metavar="DIR", help="report.md, report.json, before/after maps and the convergence "
                   "plot")
    p.add_argument("--plot", metavar="FILE.png", help="the convergence plot (two objectives: the Pareto front)")
    p.add_argument("--csv", metavar="FILE.csv", help="two objectives: the front's table")
    p.set_defaults(func=run)
