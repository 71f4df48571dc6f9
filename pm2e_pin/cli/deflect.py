"""``pm2e deflect``: where a load takes the mechanism (large deflections, in increments), and K there."""
from __future__ import annotations

import json

from ..errors import Pm2eError
from ..statics.large_deflection import DEFAULT_STEPS, MAX_STEPS, deflect
from ..statics.subspace import constrained_text
from .common import (
    analysis_args,
    analysis_options,
    configuration_from_args,
    finite,
    joint_values,
    load_args,
    load_model,
    loads_from_args,
    loads_json,
    model_args,
    pose_args,
    pose_line,
    poses,
)
from ..statics.loads import loads_text


def deflect_json(mech, d) -> dict:
    K = d.stiffness
    cfg = d.configuration
    return {
        "model": mech.files,
        "pose_name": None,  # the deflected equilibrium has none; the start's is in "start"
        "pose": poses(mech, cfg),
        "joints": joint_values(mech, cfg),
        "start": {"pose_name": d.start.pose_name, "pose": poses(mech, d.start), "joints": joint_values(mech, d.start)},
        "displacement": d.displacement.as_dict(),
        "axes": list(K.axes),
        "K": K.K.values.tolist(),
        "units": K.K.units(),
        "wrench": K.wrench.values.tolist(),
        "loads": loads_json(mech, d.loads),
        "holding": {name: [float(v) for v in w] for name, w in d.holding.items()},
        "increments": [{"fraction": i.fraction, "iterations": i.iterations, "residual": i.residual,
                        "substeps": i.substeps}
                       for i in d.increments],
        "residual": d.residual,
        "joint_torques": dict(K.joint_torques),
        "notes": list(K.notes),
    }


def deflect_text(mech, d) -> str:
    cfg = d.configuration
    joints = "  ".join(f"{j.name}={cfg.q[j.idx_q]:.6g}" for c in mech.chains for j in c.joints)
    steps = ", ".join(f"{i.iterations}" + (f" in {i.substeps} sub-steps" if i.substeps > 1 else "")
                      for i in d.increments)
    return "\n".join([
        "start: " + pose_line(mech, d.start),
        "loads: " + loads_text(d.loads)
        + " (added to the wrench that holds the start pose)",
        "deflected: " + pose_line(mech, cfg),
        d.displacement.to_text("displacement (finite twist from the start at the reference point, world axes):",
                               units="twist"),
        f"joints: {joints}",
        K_text(d),
        *constrained_text(mech, d.stiffness),
        f"increments: {len(d.increments)} (Newton steps: {steps}); residual {d.residual:.2g} (relative)",
    ] + [f"note: {n}" for n in d.stiffness.notes[1:]])


def K_text(d) -> str:
    K = d.stiffness
    return "\n".join([K.K.to_text(f"K at the deflected equilibrium (exact), twists [{' '.join(K.axes)}]:"),
                      K.wrench.to_text("wrench the mechanism applies there:")])


def run(args) -> int:
    mech = load_model(args)
    cfg = configuration_from_args(mech, args)
    loads = loads_from_args(mech, args)
    if not loads:
        raise Pm2eError(None, "--load", "give a load to deflect the mechanism with: --load (a PM2E: --ee1-load, "
                        "--ee2-load), --gravity or --torques")
    options = analysis_options(args, loads)
    d = deflect(mech, cfg, options, args.steps)
    data = finite(deflect_json(mech, d), mech.files)
    print(json.dumps(data, indent=2, allow_nan=False) if args.json else deflect_text(mech, d))
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("deflect", help="large deflection under a load (in increments) and K at the deflected "
                       "equilibrium")
    model_args(p)
    pose_args(p, frame=False)  # the displacement and K are at the reference points, world axes
    load_args(p, hold=False)  # the end-effectors are free: the load deflects them
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS, help=f"load increments (default {DEFAULT_STEPS}, "
                   f"at most {MAX_STEPS})")
    analysis_args(p, moment_arm=False, loading=False)  # K at the deflected equilibrium is exact's
    p.add_argument("--json", action="store_true", help="one JSON object instead of text")
    p.set_defaults(func=run)
