"""``pm2e stiffness``: K at a pose (Eqs. 2.43, 6.2), as labelled text or JSON."""
from __future__ import annotations

import json
import sys

from ..errors import PoseError
from ..statics.cartesian import stiffness
from ..statics.deflection import stiffness_warning
from ..statics.finite_difference import stiffness_fd
from ..statics.loads import loads_text
from ..statics.subspace import (
    RestrictedStiffness,
    constrained_text,
    on_freedoms,
    restrict_matrix,
    rigid_constraints,
    with_note,
)
from .common import (
    LOADING_HELP,
    analysis_args,
    analysis_options,
    configuration_from_args,
    finite,
    frame_line,
    joint_values,
    load_args,
    load_model,
    loads_from_args,
    loads_json,
    model_args,
    points_json,
    pose_args,
    pose_line,
    poses,
)


def stiffness_json(mech, result, fd=None) -> dict:
    cfg = result.configuration
    out = {
        "model": mech.files,
        "pose_name": cfg.pose_name,
        "pose": poses(mech, cfg),
        "axes": list(result.axes),
        "K": result.K.values.tolist(),
        "units": result.K.units(),
        "wrench": result.wrench.values.tolist(),
        "loading": result.loading,
        "moment_arm": result.moment_arm,
        "structural": result.structural,
        "torsion": result.torsion,
        "frame": getattr(result, "frame", "ee"),
        "reference_point": points_json(mech, cfg, getattr(result, "frame", "ee")),
        "residual": cfg.residual,
        "joints": joint_values(mech, cfg),
        "loads": loads_json(mech, result.loads),
        "hold": result.hold,
        "joint_torques": dict(result.joint_torques),
        "notes": list(result.notes),
    }
    if isinstance(result, RestrictedStiffness):
        out["directions"] = {ee: list(axes) for ee, axes in mech.directions.items()}
        out["constrained_directions"] = list(result.constrained)
        out["constraint_wrench"] = result.constraint_wrench.values.tolist()
    if fd is not None:
        out["K_fd"] = fd.values.tolist()
    return out


def stiffness_text(mech, result, fd=None) -> str:
    cfg = result.configuration
    arm = ", moment arm from the base point (Sect. 4.2.3)" if result.moment_arm == "base" else ""
    if mech.elements:
        arm += ("; structural compliance on" + (f" (torsion: {result.torsion})" if result.torsion else "")
                if result.structural else "; no structural compliance (Eq. 3.18)")
    lines = [
        pose_line(mech, cfg),
        f"loading: {result.loading}: {LOADING_HELP[result.loading]}{arm}",
        frame_line(mech, cfg, getattr(result, "frame", "ee")),
        result.K.to_text(f"K = -dW/dx, twists [{' '.join(result.axes)}]:"),
        result.wrench.to_text("wrench the mechanism applies (J_e^-T tau_e):"),
    ] + constrained_text(mech, result)
    if result.loads:
        lines.insert(2, "loads: " + loads_text(result.loads, result.hold))
    lines += [f"note: {n}" for n in result.notes]
    if fd is not None:
        lines.append(fd.to_text("K by central finite differences of the assembled equilibrium wrench:"))
    return "\n".join(lines)


def compliance_pose_line(mech, result) -> str:
    """The pose line of C: the end-effectors where C is taken. Where they settled from the posed
    configuration (posed by joints, end-effectors free), the line says so, and that its loop residual
    is the posed assembly's."""
    line = pose_line(mech, result.configuration)
    if not result.settled:
        return line
    name = f"pose '{result.configuration.pose_name}'" if result.configuration.pose_name else "pose"
    return (line.replace(f"  {name}: ", f"  settled equilibrium ({result.settled:.3g} m from {name}): ", 1)
            .replace("(loop residual ", "(the posed assembly's loop residual ", 1))


def compliance_json(mech, result) -> dict:
    cfg = result.configuration
    return {
        "model": mech.files,
        "pose_name": cfg.pose_name,
        "pose": poses(mech, cfg),  # the end-effectors where C is taken (settled, see "settled")
        "settled": result.settled,  # m the end-effectors settled from the posed configuration (0: at the pose)
        "axes": list(result.C.rows),
        "C": result.C.values.tolist(),
        "units": result.C.units(),
        "rank": result.rank,
        "freedoms": result.freedoms.values.T.tolist(),
        "K_freedoms": result.K_freedoms.values.tolist(),
        "loading": result.loading,
        "reference_point": points_json(mech, cfg, "ee"),
        "residual": cfg.residual,
        "joints": joint_values(mech, cfg),
        "notes": list(result.notes),
    }


def compliance_text(mech, result) -> str:
    cfg = result.configuration
    lines = [compliance_pose_line(mech, result), f"loading: {result.loading}: {LOADING_HELP[result.loading]}",
             frame_line(mech, cfg, "ee"),
             result.C.to_text(f"C = dx/dw, twists and wrenches [{' '.join(result.C.rows)}] (rank {result.rank}):"),
             result.freedoms.to_text("the freedoms' twists (columns, rad and m; orthonormal with lengths scaled by "
                                     "the mechanism's size):").rsplit("\nunits:", 1)[0],
             result.K_freedoms.to_text("K on the freedoms (of the coordinates s of dx = F s):")
             .rsplit("\nunits:", 1)[0]]
    lines += [f"note: {n}" for n in result.notes]
    return "\n".join(lines)


def run_compliance(args, mech, cfg, options) -> int:
    from ..statics.compliance import compliance
    if options.loading not in ("exact", "none"):
        raise PoseError(None, "--compliance", f"is taken with --loading exact or none, not {options.loading}")
    if args.finite_differences or options.frame != "ee" or options.moment_arm != "ee":
        raise PoseError(None, "--compliance", "takes no --finite-differences, --frame or --moment-arm")
    result = compliance(mech, cfg, options)
    data = finite(compliance_json(mech, result), mech.files)
    print(json.dumps(data, indent=2, allow_nan=False) if args.json else compliance_text(mech, result))
    return 0


def run(args) -> int:
    mech = load_model(args)
    cfg = configuration_from_args(mech, args)
    options = analysis_options(args, loads_from_args(mech, args))
    if args.compliance:
        return run_compliance(args, mech, cfg, options)
    note = None
    if options.structural and rigid_constraints(mech):  # K on all axes is infinite: on the freedoms instead
        (mech, note), options = on_freedoms(mech, cfg), options.replace(structural=False)
    result = stiffness(mech, cfg, options)
    if note:
        result = with_note(result, note)
    if args.finite_differences and options.frame != "ee":
        raise PoseError(None, "--finite-differences", "finite differences are taken at the EE reference points "
                        "(--frame ee)")
    fd = None
    if args.finite_differences:
        fd = restrict_matrix(mech, stiffness_fd(mech, cfg, options))
    warning = stiffness_warning(mech, result)
    if warning:
        print(f"pm2e: warning: {warning}", file=sys.stderr)
    data = finite(stiffness_json(mech, result, fd), mech.files)
    print(json.dumps(data, indent=2, allow_nan=False) if args.json else stiffness_text(mech, result, fd))
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("stiffness", help="Cartesian stiffness matrix K at a pose (Eqs. 2.43, 6.2)")
    model_args(p)
    pose_args(p)
    analysis_args(p)
    p.add_argument("--finite-differences", action="store_true",
                   help="also give K by central finite differences of the equilibrium wrench (of the elastic model "
                        "with structural compliance)")
    p.add_argument("--compliance", action="store_true",
                   help="the compliance C = dx/dw of the end-effectors instead of K (finite where K is not: an "
                        "end-effector with fewer freedoms), with K on the freedoms; --loading exact or none")
    load_args(p)
    p.add_argument("--json", action="store_true", help="one JSON object instead of text")
    p.set_defaults(func=run)
