"""``pm2e view``: the meshcat scene of a mechanism, live or as a static page (docs/viewer.md)."""
from __future__ import annotations

import math
import sys

from ..errors import Pm2eError
from .common import analysis_args, analysis_options, check_output_paths, load_model, model_args


def run(args) -> int:
    """``pm2e view``: a live meshcat viewer on 127.0.0.1, or with ``--html`` a static page.

    Messages (an unknown pose, a bad wrench, a singular K) go to stderr; the scene still shows
    the undeformed mechanism, and errors give exit status 2 after the page is written.
    """
    import signal
    import time

    from .. import viz  # meshcat is imported for this command only
    from ..statics.deflection import ee_prefix
    if args.scale is not None and not (math.isfinite(args.scale) and args.scale > 0):
        raise Pm2eError(None, "--scale", f"{args.scale:g} is not a positive finite amplification")
    mech = load_model(args)
    check_output_paths(args, mech)
    if args.nonlinear and args.scale is not None:
        raise Pm2eError(None, "--scale", "--nonlinear draws the solved deflection as it is: give no --scale")
    if args.nonlinear and not (args.wrench or args.ee1_wrench or args.ee2_wrench):
        raise Pm2eError(None, "--nonlinear", "give the wrench to deflect the mechanism with (--wrench, a PM2E: "
                        "--ee1-wrench, --ee2-wrench)")
    options = analysis_options(args)
    v = viz.view(mech, args.pose, args.wrench, (args.ee1_wrench, args.ee2_wrench), args.scale, options.loading,
                 options.structural, args.chain, nonlinear=args.nonlinear)
    for m in v.messages:
        print(f"pm2e: {m.level}: {m.text}", file=sys.stderr)
    if v.deflection is not None:
        several = len(mech.end_effectors) > 1
        what = ("solved large deflection (the elastic model, pm2e deflect)" if v.deflection.solved
                else "dx = K^-1 w")
        drawn = "drawn as it is" if v.deflection.solved else f"drawn x {v.scale:.3g}"
        print(f"{what} at the reference point{'s' if several else ''}, world axes ({drawn}): "
              + "; ".join(v.deflection.text(ee_prefix(mech, ee)) for ee in mech.end_effectors))
    if args.html:
        v.write_html(args.html)
        print(f"wrote {args.html}")
        return 2 if v.errors else 0
    # before the server starts: a SIGTERM or SIGHUP at any later moment exits through atexit, which
    # stops it (and however this process ends, the server ends with it: meshcat_server.start)
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, lambda *_: sys.exit(0))
    vis = v.show()
    print(f"meshcat viewer: {vis.url()} (listening on 127.0.0.1 only; Ctrl-C to stop)", flush=True)
    while True:
        time.sleep(3600)


def add_parser(sub) -> None:
    p = sub.add_parser("view", help="meshcat scene: the mechanism, screws, a load, its deflection, ellipsoids")
    model_args(p)
    p.add_argument("--pose", help="named pose of the model (default: the home pose)")
    p.add_argument("--wrench", metavar="SPEC", help="external wrench on the end-effector at its reference point, "
                   "world axes: fx,fy,fz (N), mx,my,mz (N m); planar models take fx, fy, mz")
    p.add_argument("--ee1-wrench", metavar="SPEC", help="a PM2E: wrench on the first end-effector at its reference "
                   "point (components as --wrench; omitted: zero)")
    p.add_argument("--ee2-wrench", metavar="SPEC", help="a PM2E: wrench on the second end-effector (as --ee1-wrench)")
    p.add_argument("--scale", type=float, help="amplification of the drawn deflection (default: the largest "
                   "displacement drawn as a tenth of the mechanism's size)")
    analysis_args(p, moment_arm=False, torsion=False)
    p.add_argument("--nonlinear", action="store_true", help="draw the solved large deflection under the wrench "
                   "(the elastic model's equilibrium, in increments, as pm2e deflect) instead of the amplified "
                   "linear dx = K^-1 w")
    p.add_argument("--chain", metavar="CHAIN", help="draw this chain's twists and wrenches")
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained page and exit")
    p.set_defaults(func=run)
