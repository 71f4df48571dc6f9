"""``pm2e validate``: measured wrench changes against the models' predictions (Sects. 3.3, 5.7,
6.4): thresholds, filter, normalised errors, Wilcoxon tests, R^2, box and scatter plots."""
from __future__ import annotations

import os


def run(args) -> int:
    from ..errors import Pm2eError
    from ..files import check_report_folder
    from ..studies import measurements, report, validation
    from .common import input_files, load_model

    if args.power:
        validation.check_power(args.draws, args.seed)  # before any work
    mech = load_model(args)
    if args.report:
        check_report_folder(args.report, report.COMMAND, "--report", input_files(args, mech))
    if args.static and (args.models or args.frame != "measurement"):
        raise Pm2eError(None, "--models" if args.models else "--frame", "a static validation compares the static "
                        "analysis (Eq. 5.62) in the sensor frames: no --models, no --frame")
    models = validation.model_names(args.models)
    data = measurements.read_measurements(args.data, mech, static=args.static)
    ignore = tuple(a.strip() for a in (args.ignore or "").split(",") if a.strip())
    if args.static:
        result = validation.validate_static(mech, data, args.threshold_stiffness, ignore)
    else:
        result = validation.validate(mech, data, models, args.frame, args.threshold_stiffness, ignore)
    if args.power:
        result.power = validation.power(result, draws=args.draws, seed=args.seed)
    if args.report:
        names = report.write_report(args.report, result, f"{mech.name}: {data.path}")
    if args.json:
        print(report.report_json_text(result), end="")
    else:
        print(report.report_text(result), end="")
        if args.report:
            print(f"report: {os.path.join(args.report, '')} ({', '.join(names)})")
    return 0


def add_parser(sub) -> None:
    from ..studies.validation import COMPARISON_FRAMES, LOADINGS, MODELS
    from .common import model_args
    p = sub.add_parser("validate", help="compare measured wrench changes with the models' predictions "
                       "(thresholds, normalised errors, Wilcoxon tests, R^2, plots; docs/validation.md)")
    model_args(p)
    p.add_argument("data", help="measurements: CSV with a header, or JSON lines (.jsonl); docs/validation.md")
    p.add_argument("--models", metavar="LIST", help=f"models to compare (default {','.join(MODELS)}; also "
                   f"{', '.join(m + '-rigid' for m in LOADINGS)}: without structural compliance)")
    p.add_argument("--report", metavar="DIR", help="write report.md, report.json, boxplot.png and scatter.png to "
                   "DIR: a new folder, or an earlier report of pm2e validate, replaced whole (any other folder is "
                   "refused)")
    p.add_argument("--static", action="store_true", help="the records are static interaction wrenches, compared "
                   "with the static analysis (Eq. 5.62, Sect. 5.7)")
    p.add_argument("--power", action="store_true", help="also estimate, by resampling the records, how many are "
                   "needed to tell each pair of models apart at p < 0.05")
    p.add_argument("--frame", choices=COMPARISON_FRAMES, default="measurement", help="compare in the sensor "
                   "frames before the displacement (measurement, Eq. 6.30; default) or at the reference points "
                   "with world axes (ee: the frame E of Eq. 3.22)")
    p.add_argument("--ignore", metavar="AXES", help="wrench axes to leave out, e.g. rz (Mechanism III transfers "
                   "no moments, Sect. 6.3.4)")
    p.add_argument("--threshold-stiffness", default="thesis", choices=("thesis", "exact", "none", "thesis-rigid",
                                                                       "exact-rigid", "none-rigid"),
                   help="the K whose smallest diagonal entries set the thresholds (default thesis, as Eqs. 3.24-3.25)")
    p.add_argument("--draws", type=int, default=200, help="--power: resampled data sets per size (default 200)")
    p.add_argument("--seed", type=int, default=0, help="--power: seed of the resampling (default 0)")
    p.add_argument("--json", action="store_true", help="print report.json instead of the summary")
    p.set_defaults(func=run)
