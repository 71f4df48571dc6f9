"""``pm2e``: the command line.

    pm2e info MODEL
    pm2e stiffness MODEL --pose NAME [--loading thesis|exact|none] [--moment-arm ee|base] [--json]
    pm2e stiffness MODEL --ee x=0.18,y=0.147,rz=0
    pm2e view MODEL --pose NAME [--wrench fx=..,fy=..,mz=..] [--scale S] [--chain CHAIN] [--html OUT.html]
    pm2e check MODEL... [--expect FILE] [--update] [--junit-xml OUT.xml] [--json]

Bad input prints one line ``pm2e: error: FILE: ELEMENT: PROBLEM`` and exits with status 2.
"""
from __future__ import annotations

import argparse
import json
import sys


from . import __version__
from .assembly import assemble
from .errors import Pm2eError, PoseError
from .finite_difference import stiffness_fd
from .jacobians import chain_screws, mobility
from .mechanism import Mechanism, load_mechanism
from .model_format import JointRole
from .poses import Pose, named_pose, parse_pose_text, pose_dict, pose_text
from .structural import flexure_stiffness
from .cartesian_stiffness import LOADINGS, MOMENT_ARMS, stiffness
from .check import add_check_arguments
from .model_format import TORSION_RULES

LOADING_HELP = {
    "thesis": "Jacobian-derivative term as in the thesis (attachment vectors a_i held constant)",
    "exact": "consistent derivative (reference point fixed on the EE body; equals finite differences)",
    "none": "no loading term, J_e^-T K_qe J_e^-1 (Eq. 2.59)",
}


def parse_joint_stiffness(text: str) -> dict[str, JointRole]:
    """``NAME=K[@REST],...`` (``*`` for every chain joint without a role) -> actuated roles."""
    roles = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}' is not NAME=K or NAME=K@REST")
        name, value = item.split("=", 1)
        k_text, _, rest_text = value.partition("@")
        try:
            k = float(k_text)
            rest = float(rest_text) if rest_text else None
        except ValueError:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness and rest must be numbers") from None
        if not k > 0:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness must be positive")
        roles[name.strip()] = JointRole(name.strip(), "actuated", k, rest, None, "--joint-stiffness")
    return roles


def _load(args) -> Mechanism:
    overrides = parse_joint_stiffness(args.joint_stiffness) if getattr(args, "joint_stiffness", None) else None
    return load_mechanism(args.model, extension=args.extension, joint_stiffness=overrides,
                          end_effector_link=args.ee_link)


def parse_joint_values(mech: Mechanism, text: str) -> dict[str, float]:
    values = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep:
            raise PoseError(None, "--joints", f"'{item}' is not NAME=VALUE")
        if not mech.model.existJointName(name.strip()):
            raise PoseError(mech.files, "--joints", f"unknown joint '{name.strip()}'")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise PoseError(None, "--joints", f"'{value}' is not a number") from None
    return values


def _pose(mech: Mechanism, args) -> Pose:
    if args.pose and (args.ee or args.joints):
        raise PoseError(None, "--pose", "give a pose name, or an explicit --ee / --joints pose, not both")
    if args.pose:
        return named_pose(mech, args.pose)
    if args.ee or args.joints:
        ee = {mech.end_effector.name: parse_pose_text(args.ee, mech.planar)} if args.ee else {}
        joints = parse_joint_values(mech, args.joints) if args.joints else {}
        return Pose(ee, None, joints)
    if mech.home_pose is None:
        raise PoseError(mech.files, None, "no pose given (--pose NAME or --ee ...) and the model has no named pose")
    return named_pose(mech, mech.home_pose)


# ----------------------------------------------------------------------------- info


def info_text(mech: Mechanism) -> str:
    ext = mech.source.extension
    lines = [f"model: {mech.name}  ({mech.files})"]
    if ext.description:
        lines.append(f"  {ext.description}")
    lines.append(f"analysis space: {'planar' if mech.planar else 'spatial'} ({' '.join(mech.axes)})")
    lines.append("bodies:")
    for b in mech.bodies.values():
        kind = "base" if b.is_base else "floating"
        ee = f", end-effector '{b.end_effector}'" if b.end_effector else ""
        lines.append(f"  {b.name} ({kind}{ee})")
    lines.append("end-effectors:")
    for e in mech.end_effectors.values():
        ref = (f"the EE point at world ({_v(e.reference_world)}) m" if e.reference_world is not None
               else f"({_v(e.reference)}) m in the '{e.link}' frame")
        lines.append(f"  {e.name}: link '{e.link}', reference point {ref}")
    lines.append("chains:")
    for c in mech.chains:
        closure = f"loop '{c.loop.name}' ({c.loop.kind}: {c.loop.link} = {c.loop.to})" if c.loop else "ends at the EE"
        lines.append(f"  {c.name}: {c.start} -> {c.end}, C = {c.connectivity}, {closure}")
        for j in c.joints:
            lines.append(f"    {j.name:<24} {j.kind:<9} {_role_text(j)}")
        for el in mech.elements_of(c):
            lines.append(f"    structural: {el.name} ({_element_text(el)})")
    lines.append("loops: " + (", ".join(f"{lp.name} ({lp.kind})" for lp in mech.loops) or "none"))
    try:
        cfg = mech.home_configuration
        mob = mobility(mech, cfg)
        over = (f", overconstrained: {mob.constraints} wrenches of constraint, {mob.redundant} redundant"
                if mob.overconstrained else ", not overconstrained")
        lines.append(f"mobility: {mob.dof} (at pose '{cfg.pose_name}'{over})")
        lines += _screws_text(mech, cfg)
    except Pm2eError as exc:
        lines.append(f"mobility: not computed ({exc})")
    lines.append("named poses:")
    for p in mech.poses.values():
        coords = "; ".join(f"{ee}: " + ",".join(f"{k}={v:.6g}" for k, v in _pose_coords(xyz, rpy, mech.planar).items())
                           for ee, (xyz, rpy) in p.ee.items())
        home = "  (home)" if p.name == mech.home_pose else ""
        lines.append(f"  {p.name}: {coords or 'joint values only'}{home}")
    return "\n".join(lines)


def _element_text(el) -> str:
    spec = el.spec
    if el.kind == "beam":
        return (f"beam on {spec.link}: L = {spec.length:g} m, {spec.b * 1e3:g} x {spec.h * 1e3:g} mm, "
                f"E = {spec.E:.3g} Pa, G = {spec.G:.3g} Pa, torsion {spec.torsion}")
    if el.kind == "cross_flexure":
        return (f"cross flexure on joint {spec.joint}: w = {spec.w * 1e3:g} mm, t = {spec.t * 1e3:g} mm, "
                f"L = {spec.L * 1e3:g} mm, k = {flexure_stiffness(spec):.4g} N m/rad (Eq. 3.10)")
    return f"6x6 compliance on {spec.link}"


def _screws_text(mech: Mechanism, cfg) -> list[str]:
    """Twists of permission and restriction, wrenches of actuation and constraint per chain."""
    axes = " ".join(f"{a:>9}" for a in mech.axes)
    lines = [f"screws at pose '{cfg.pose_name}', at the reference point, world axes "
             "(twists [rad, m], wrenches [N m, N] scaled to unit work on their own twist):",
             f"  {'':<34}{axes}"]
    for c in mech.chains:
        s = chain_screws(mech, cfg, c)
        rule = {"model": " (from the model file)", "complement": " (default rule: orthogonal complement)"}
        lines.append(f"  {c.name}:{rule.get(s.restriction_rule, '')}")
        names = [j.name for j in c.joints] + [f"virtual {k + 1}" for k in range(s.restriction.shape[1])]
        for k, name in enumerate(names):
            kind = "permission" if k < c.connectivity else "restriction"
            lines.append(f"    twist of {kind:<11} {name:<12}" + _vec(s.twists[:, k]))
        for k, name in enumerate(names):
            kind = "actuation" if k < c.connectivity else "constraint"
            lines.append(f"    wrench of {kind:<10} {name:<12}" + _vec(s.inverse_jacobian[k]))
    return lines


def _vec(v) -> str:
    return " ".join(f"{0.0 if abs(x) < 1e-12 else x:>9.4g}" for x in v)


def _pose_coords(xyz, rpy, planar):
    if planar:
        return {"x": xyz[0], "y": xyz[1], "rz": rpy[2]}
    return dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), tuple(xyz) + tuple(rpy)))


def _role_text(j) -> str:
    r = j.role
    if r.role == "zero_stiffness":
        return "zero_stiffness"
    unit = "N m/rad" if j.kind == "revolute" else "N/m"
    runit = "rad" if j.kind == "revolute" else "m"
    rest = f"rest {r.rest:g} {runit}" if r.rest is not None else "rest = current position"
    return f"{r.role}, k = {r.stiffness:g} {unit}, {rest}"


def _v(values) -> str:
    return ", ".join(f"{v:g}" for v in values)


def cmd_info(args) -> int:
    mech = _load(args)
    print(info_text(mech))
    return 0


# ----------------------------------------------------------------------------- stiffness


def stiffness_json(mech, result, fd=None) -> dict:
    cfg = result.configuration
    ee = mech.end_effector.name
    out = {
        "model": mech.files,
        "pose_name": cfg.pose_name,
        "pose": {name: pose_dict(M, mech.planar) for name, M in cfg.ee.items()},
        "axes": list(result.axes),
        "K": result.K.values.tolist(),
        "units": result.K.units(),
        "wrench": result.wrench.values.tolist(),
        "loading": result.loading,
        "moment_arm": result.moment_arm,
        "structural": result.structural,
        "torsion": result.torsion,
        "reference_point": cfg.reference_point(ee).tolist(),
        "residual": cfg.residual,
        "joints": {j.name: float(cfg.q[j.idx_q]) for c in mech.chains for j in c.joints},
    }
    if fd is not None:
        out["K_fd"] = fd.values.tolist()
    return out


def stiffness_text(mech, result, fd=None) -> str:
    cfg = result.configuration
    ee = mech.end_effector.name
    name = f"pose '{cfg.pose_name}'" if cfg.pose_name else "pose"
    arm = ", moment arm from the base point (Sect. 4.2.3)" if result.moment_arm == "base" else ""
    if mech.elements:
        arm += ("; structural compliance on" + (f" (torsion: {result.torsion})" if result.torsion else "")
                if result.structural else "; no structural compliance (Eq. 3.18)")
    lines = [
        f"{mech.name}  {name}: {pose_text(cfg.ee[ee], mech.planar)}  (loop residual {cfg.residual:.2g} m)",
        f"loading: {result.loading}: {LOADING_HELP[result.loading]}{arm}",
        f"reference point: ({_v(cfg.reference_point(ee))}) m, world axes",
        result.K.to_text(f"K = -dW/dx, twists [{' '.join(result.axes)}] at the reference point:"),
        result.wrench.to_text("net wrench of the chains (J_e^-T tau_e):"),
    ]
    if fd is not None:
        lines.append(fd.to_text("K by central finite differences of the assembled equilibrium wrench:"))
    return "\n".join(lines)


def cmd_stiffness(args) -> int:
    mech = _load(args)
    cfg = assemble(mech, _pose(mech, args))
    result = stiffness(mech, cfg, args.loading, args.moment_arm, args.structural, args.torsion)
    fd = stiffness_fd(mech, cfg) if args.finite_differences else None
    if args.json:
        print(json.dumps(stiffness_json(mech, result, fd), indent=2))
    else:
        print(stiffness_text(mech, result, fd))
    return 0


# ----------------------------------------------------------------------------- view


def cmd_view(args) -> int:
    """``pm2e view``: a live meshcat viewer on 127.0.0.1, or with ``--html`` a static page.

    Messages (an unknown pose, a bad wrench, a singular K) go to stderr; the scene still shows
    the undeformed mechanism, and errors give exit status 2 after the page is written.
    """
    import signal
    import time
    from . import viz  # meshcat is imported for this command only
    mech = _load(args)
    v = viz.view(mech, args.pose, args.wrench, (args.ee1_wrench, args.ee2_wrench), args.scale, args.loading,
                 args.structural, args.chain)
    for m in v.messages:
        print(f"pm2e: {m.level}: {m.text}", file=sys.stderr)
    if v.deflection is not None:
        print(f"dx = K^-1 w at the reference point, world axes (drawn x {v.scale:.3g}): {v.deflection.text()}")
    if args.html:
        v.write_html(args.html)
        print(f"wrote {args.html}")
        return 2 if v.errors else 0
    vis = v.show()
    print(f"meshcat viewer: {vis.url()} (listening on 127.0.0.1 only; Ctrl-C to stop)", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # so that the server is stopped at exit
    while True:
        time.sleep(3600)


# ----------------------------------------------------------------------------- check


def cmd_check(args) -> int:
    from .check import run_check
    return run_check(args)


# ----------------------------------------------------------------------------- main


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model file: a URDF with pm2e elements, or a <pm2e:extension> sidecar")
    p.add_argument("--extension", help="sidecar <pm2e:extension> file for a plain URDF")
    p.add_argument("--joint-stiffness", metavar="SPEC",
                   help="NAME=K[@REST],... actuated joint stiffness (N/m or N m/rad); NAME '*' = every "
                        "chain joint without a role; without @REST the joint holds its current position")
    p.add_argument("--ee-link", metavar="LINK", help="end-effector link, for a model that declares none")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pm2e", description="Cartesian stiffness of parallel manipulators "
                                 "(Hoevenaars 2016) with Pinocchio.")
    ap.add_argument("--version", action="version", version=f"pm2e-pin {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="bodies, chains, joints, mobility, loops and named poses")
    _model_args(p)
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("stiffness", help="Cartesian stiffness matrix K at a pose (Eq. 2.43)")
    _model_args(p)
    p.add_argument("--pose", help="named pose of the model")
    p.add_argument("--ee", help="explicit EE pose: planar x=..,y=..,rz=..; spatial x,y,z (m), roll,pitch,yaw "
                   "(rad, URDF rpy); omitted coordinates are 0")
    p.add_argument("--joints", metavar="SPEC", help="NAME=VALUE,... joint values: the pose of a serial arm, "
                   "or assembly seeds that pick the branch of a parallel one")
    p.add_argument("--loading", choices=LOADINGS, default="thesis", help="loading term (default: thesis)")
    p.add_argument("--moment-arm", choices=MOMENT_ARMS, default="ee",
                   help="'base': spring moment arm from the base point (Griffis-Duffy, Sect. 4.2.3)")
    p.add_argument("--structural", action=argparse.BooleanOptionalAction, default=True,
                   help="structural compliance of links and flexures (default on; off: zero stiffness in the "
                        "constrained directions, Eq. 3.18)")
    p.add_argument("--torsion", choices=TORSION_RULES, help="override the beams' torsion rule: 'polar' "
                   "(Eq. 3.12 as printed) or 'saint-venant' (the rectangle's torsion constant)")
    p.add_argument("--finite-differences", action="store_true",
                   help="also give K by central finite differences of the assembled equilibrium wrench")
    p.add_argument("--json", action="store_true", help="one JSON object instead of text")
    p.set_defaults(func=cmd_stiffness)
    p = sub.add_parser("view", help="meshcat scene: the mechanism, screws, a load, its deflection, ellipsoids")
    _model_args(p)
    p.add_argument("--pose", help="named pose of the model (default: the home pose)")
    p.add_argument("--wrench", metavar="SPEC", help="external wrench on the end-effector at its reference point, "
                   "world axes: fx,fy,fz (N), mx,my,mz (N m); planar models take fx, fy, mz")
    p.add_argument("--ee1-wrench", metavar="SPEC", help="wrench on the first end-effector of a PM2E")
    p.add_argument("--ee2-wrench", metavar="SPEC", help="wrench on the second end-effector of a PM2E")
    p.add_argument("--scale", type=float, help="amplification of the drawn deflection (default: the largest "
                   "displacement drawn as a tenth of the mechanism's size)")
    p.add_argument("--loading", choices=LOADINGS, default="thesis", help="loading term (default: thesis)")
    p.add_argument("--structural", action=argparse.BooleanOptionalAction, default=True,
                   help="structural compliance of links and flexures (default on)")
    p.add_argument("--chain", metavar="CHAIN", help="draw this chain's twists and wrenches")
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained page and exit")
    p.set_defaults(func=cmd_view)
    p = sub.add_parser("check", help="validate models and compare them with their expectation files (for CI)")
    add_check_arguments(p)
    p.set_defaults(func=cmd_check)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except Pm2eError as exc:
        print(f"pm2e: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
