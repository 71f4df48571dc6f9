"""``pm2e wrench``: the static wrench(es) on the end-effector(s) (Eqs. 2.20, 5.62, 5.69) and their change (Eq. 6.29)."""
from __future__ import annotations

import json

from ..kinematics.assembly import assemble
from ..model.poses import named_pose
from ..statics.cartesian import net_wrench
from ..statics.frames import frame_points
from ..statics.pm2e import differential_wrench, static_wrenches
from ..statics.subspace import split_vector
from .common import (
    configuration_from_args,
    finite,
    frame_line,
    load_model,
    model_args,
    points_json,
    pose_args,
    pose_line,
    poses,
)


def run(args) -> int:
    """``pm2e wrench``: the wrench(es) the mechanism applies on its end-effector(s) at a pose
    (Eqs. 2.20, 5.62, 5.69), or their change from ``--relative-to`` (Eq. 6.29) in the frames
    of that pose, fixed in space."""
    mech = load_model(args)
    cfg = configuration_from_args(mech, args)
    before = assemble(mech, named_pose(mech, args.relative_to)) if args.relative_to else None
    if mech.is_pm2e:
        W = (differential_wrench(mech, before, cfg, args.frame) if before is not None
             else static_wrenches(mech, cfg, args.frame))
    elif before is None and args.frame == "ee":
        W = net_wrench(mech, cfg)
    else:
        from ..studies import differential
        frames = frame_points(mech, before or cfg, args.frame)
        W = (differential.differential_wrench(mech, before, cfg, frames) if before is not None
             else differential.wrenches_in(mech, cfg, frames))
    held = None
    if mech.directions:
        W, held = split_vector(mech, W)
    title = (f"change of the wrench from pose '{args.relative_to}' (Eq. 6.29)" if before is not None
             else "wrench the mechanism applies")
    data = finite({"model": mech.files, "pose_name": cfg.pose_name,
                   "pose": poses(mech, cfg),
                   "axes": list(W.axes), "wrench": W.values.tolist(), "frame": args.frame,
                   "relative_to": args.relative_to, "residual": cfg.residual,
                   "reference_point": points_json(mech, before or cfg, args.frame)}, mech.files)
    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
    else:
        print("\n".join([pose_line(mech, cfg), frame_line(mech, before or cfg, args.frame),
                         W.to_text(title + ":")] + ([held.to_text("carried by the end-effector's constraint (along "
                                                                   "its constrained directions):")] if held else [])))
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("wrench", help="static wrenches on the end-effector(s) (Eqs. 2.20, 5.62, 5.69, 6.29)")
    model_args(p)
    pose_args(p)
    p.add_argument("--relative-to", metavar="POSE", help="the change from this named pose (Eq. 6.29), in its "
                   "frames")
    p.add_argument("--json", action="store_true", help="one JSON object instead of text")
    p.set_defaults(func=run)
