"""``pm2e simulate-measurements``: synthetic measurement data (the format of docs/validation.md)
from a chosen true model, for testing and for planning an experiment."""
from __future__ import annotations

from ..errors import Pm2eError


def run(args) -> int:
    from ..model.poses import named_pose
    from ..studies import measurements
    from ..studies import simulation as S
    from ..studies.validation import check_seed
    from .common import check_output_paths, load_model

    check_seed(args.seed)  # before any work
    mech = load_model(args)
    check_output_paths(args, mech)
    eps = S.parse_resolutions(args.resolutions)
    noise = S.parse_noise(args.noise, eps)
    sensor = parse_sensor(args.sensor)
    plan_needed = args.poses is None or (not args.static and args.displacements is None)
    plan = S.default_plan(mech, args.static) if plan_needed else {}
    poses = S.parse_poses(mech, args.poses) if args.poses else [named_pose(mech, p) for p in plan["poses"]]
    protocol = f"the thesis's measurement plan ({plan['section']})" if plan else "given on the command line"
    if args.static:
        if args.displacements:
            raise Pm2eError(None, "--displacements", "a static data set has no displacements")
        zero = args.zero_pose if args.zero_pose is not None else plan.get("zero_pose")
        zero_pose = parse_zero_pose(mech, zero) if zero else None
        sim = S.simulate_static(mech, poses, eps, zero_pose, noise, args.seed, sensor, protocol)
    else:
        if args.zero_pose:
            raise Pm2eError(None, "--zero-pose", "only for --static")
        truth = S.truth_model(args.truth)
        disps = S.parse_displacements(mech, args.displacements) if args.displacements else \
            [S.parse_displacement(mech, d) for d in plan["displacements"]]
        sim = S.simulate(mech, poses, disps, truth, eps, noise, args.seed, sensor, protocol)
    if not sim.rows:
        raise Pm2eError(None, None, "no record could be simulated: " + "; ".join(f"{i}: {r}" for i, r in sim.skipped))
    measurements.write_measurements(args.output, mech, sim.rows, args.static, sim.comments, sensor is not None)
    print(f"wrote {len(sim.rows)} synthetic records to {args.output} ({sim.comments[1]})")
    for rid, reason in sim.skipped:
        print(f"not simulated: {rid}: {reason}")
    return 0


def parse_zero_pose(mech, text: str):
    from ..studies.simulation import parse_poses
    poses = parse_poses(mech, text, "--zero-pose")
    if len(poses) != 1:
        raise Pm2eError(None, "--zero-pose", f"give one pose, not {len(poses)}")
    return poses[0]


def parse_sensor(text: str | None):
    if not text:
        return None
    from ..studies.simulation import parse_assignments, parse_quantity
    values = dict(parse_assignments(text, "--sensor"))
    if set(values) != {"h_s", "theta"}:
        raise Pm2eError(None, "--sensor", "give h_s=LENGTH,theta=ANGLE (e.g. h_s=42.6mm,theta=0rad)")
    return parse_quantity(values["h_s"], "length", "--sensor"), parse_quantity(values["theta"], "angle", "--sensor")


def add_parser(sub) -> None:
    from .common import model_args
    p = sub.add_parser("simulate-measurements", help="synthetic measurement data from a chosen true model "
                       "(docs/validation.md)")
    model_args(p)
    p.add_argument("--poses", help="pose names (comma-separated, or 'all'), or pose coordinates separated by '|' "
                   "(default: the thesis's measurement plan of a bundled mechanism)")
    p.add_argument("--displacements", help="displacements separated by ';', each AXIS=VALUE,... with units, at the "
                   "reference points, world axes, e.g. 'e1.x=-5mm,e2.x=5mm;e2.rz=0.125rad'; about=midpoint turns "
                   "the rotations about the axis between two end-effectors (default: the thesis's plan)")
    p.add_argument("--truth", help="the true model: none, thesis, exact (-rigid: without structural "
                   "compliance) or differential (the re-assembled model); not for --static")
    p.add_argument("-o", "--output", required=True, metavar="DATA", help="the data file to write (.csv, or .jsonl "
                   "for JSON lines)")
    p.add_argument("--noise", metavar="SPEC", help="standard deviations m=..,f=..,dphi=..,dp=.. with units (the "
                   "wrench readings, the displacement's size), or 'resolution' (each its resolution); default: "
                   "no noise, only the quantisation to the resolutions")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    p.add_argument("--resolutions", metavar="SPEC", help="eps_dphi=..,eps_dp=..,eps_m=..,eps_f=.. with units "
                   "(default: the thesis's set-up, Eqs. 3.20-3.21)")
    p.add_argument("--sensor", metavar="SPEC", help="h_s=..,theta=..: the sensor frame of every record (default: "
                   "the model's measurement frames)")
    p.add_argument("--static", action="store_true", help="static interaction wrenches (Sect. 5.6) instead of "
                   "wrench changes")
    p.add_argument("--zero-pose", metavar="POSE", help="--static: the pose at which the sensors were zeroed "
                   "(default: the plan's, a0 for Mechanism IV)")
    p.set_defaults(func=run)
