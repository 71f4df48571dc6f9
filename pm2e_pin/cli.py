"""``pm2e``: the command line.

    pm2e info MODEL
    pm2e stiffness MODEL --pose NAME [--loading thesis|exact|none] [--moment-arm ee|base] [--json]
    pm2e stiffness MODEL --ee x=0.18,y=0.147,rz=0
    pm2e view MODEL --pose NAME [--wrench fx=..,fy=..,mz=.. | --ee1-wrench .. --ee2-wrench ..] [--scale S]
              [--chain CHAIN] [--html OUT.html]
    pm2e check MODEL... [--expect FILE] [--update] [--junit-xml OUT.xml] [--json]

Bad input prints one line ``pm2e: error: FILE: ELEMENT: PROBLEM`` and exits with status 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from . import __version__
from .assembly import assemble
from .errors import Pm2eError, PoseError, StiffnessError
from .finite_difference import stiffness_fd
from .jacobians import chain_screws, mobility
from .mechanism import Mechanism, chain_joint_problem, load_mechanism
from .model_format import JointRole
from .poses import Pose, named_pose, parse_pose_text, pose_dict, pose_text
from .structural import flexure_stiffness
from .cartesian_stiffness import LOADINGS, MOMENT_ARMS, net_wrench, stiffness
from .check import add_check_arguments
from .labelled import LabelledVector
from .graph import pm2e_graph
from .pm2e import FRAMES, differential_wrench, frame_points, pm2e_axes, static_wrenches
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
        name, value = (part.strip() for part in item.split("=", 1))
        k_text, _, rest_text = value.partition("@")
        try:
            k = float(k_text)
            rest = float(rest_text) if rest_text else None
        except ValueError:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness and rest must be numbers") from None
        if not name:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': no joint name")
        if not (np.isfinite(k) and (rest is None or np.isfinite(rest))):
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness and rest must be finite numbers")
        if not k > 0:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness must be positive")
        if name in roles:
            raise Pm2eError(None, "--joint-stiffness", f"joint '{name}' given twice")
        roles[name] = JointRole(name, "actuated", k, rest, None, "--joint-stiffness")
    return roles


def _load(args) -> Mechanism:
    overrides = parse_joint_stiffness(args.joint_stiffness) if getattr(args, "joint_stiffness", None) else None
    return load_mechanism(args.model, extension=args.extension, joint_stiffness=overrides,
                          end_effector_link=args.ee_link)


def parse_joint_values(mech: Mechanism, text: str) -> dict[str, float]:
    """``NAME=VALUE,...`` (rad, m) for joints of the chains; each joint once, finite values."""
    values = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = (part.strip() for part in item.partition("="))
        if not sep:
            raise PoseError(None, "--joints", f"'{item}' is not NAME=VALUE")
        problem = chain_joint_problem(mech.model, mech.chains, name)
        if problem:
            raise PoseError(mech.files, "--joints", problem)
        if name in values:
            raise PoseError(None, "--joints", f"joint '{name}' given twice")
        try:
            values[name] = float(value)
        except ValueError:
            raise PoseError(None, "--joints", f"'{value}' is not a number") from None
        if not np.isfinite(values[name]):
            raise PoseError(None, "--joints", f"'{item}': the value is not finite")
    return values


def _pose(mech: Mechanism, args, option: str = "pose") -> Pose:
    """The pose of the command line: a name, or explicit EE placements (--ee, or --ee1 and --ee2
    for a PM2E) and joint values."""
    name = getattr(args, option)
    explicit = {k: getattr(args, k, None) for k in ("ee", "ee1", "ee2", "joints")}
    if name and option == "pose" and any(explicit.values()):
        raise PoseError(None, "--pose", "give a pose name, or an explicit --ee / --ee1 --ee2 / --joints pose, "
                        "not both")
    if name:
        return named_pose(mech, name)
    if any(explicit.values()):
        return Pose(_explicit_ee(mech, explicit), None,
                    parse_joint_values(mech, explicit["joints"]) if explicit["joints"] else {})
    if mech.home_pose is None:
        raise PoseError(mech.files, None, "no pose given (--pose NAME or --ee ...) and the model has no named pose")
    return named_pose(mech, mech.home_pose)


def _explicit_ee(mech: Mechanism, explicit: dict) -> dict:
    names = list(mech.end_effectors)
    if mech.is_pm2e:
        if explicit["ee"]:
            raise PoseError(None, "--ee", "this model has two end-effectors: give --ee1 and --ee2")
        if bool(explicit["ee1"]) != bool(explicit["ee2"]):
            raise PoseError(None, "--ee1/--ee2", "give both end-effector poses")
        if not explicit["ee1"]:
            return {}
        return {names[0]: parse_pose_text(explicit["ee1"], mech.planar, "--ee1"),
                names[1]: parse_pose_text(explicit["ee2"], mech.planar, "--ee2")}
    if explicit["ee1"] or explicit["ee2"]:
        raise PoseError(None, "--ee1/--ee2", "this model has one end-effector: give --ee")
    return {mech.end_effector.name: parse_pose_text(explicit["ee"], mech.planar)} if explicit["ee"] else {}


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
    if mech.is_pm2e:
        lines += _pm2e_text(mech)
    try:
        cfg = mech.home_configuration
        mob = mobility(mech, cfg)
        over = (f", overconstrained: {mob.constraints} wrenches of constraint, {mob.redundant} redundant"
                if mob.overconstrained else ", not overconstrained")
        lines.append(f"mobility: {mob.dof} (at pose '{cfg.pose_name}'{over})")
        lines += _pm2e_motions_text(mech, mob) if mech.is_pm2e else _screws_text(mech, cfg)
    except Pm2eError as exc:
        lines.append(f"mobility: not computed ({exc})")
    lines.append("named poses:")
    for p in mech.poses.values():
        coords = "; ".join(f"{ee}: " + ",".join(f"{k}={v:.6g}" for k, v in _pose_coords(xyz, rpy, mech.planar).items())
                           for ee, (xyz, rpy) in p.ee.items())
        home = "  (home)" if p.name == mech.home_pose else ""
        lines.append(f"  {p.name}: {coords or 'joint values only'}{home}")
    return "\n".join(lines)


def _pm2e_motions_text(mech: Mechanism, mob) -> list[str]:
    """The end-effector motions a PM2E permits: a basis of twists of both, at the world origin."""
    axes = pm2e_axes(mech, pm2e_graph(mech))
    lines = ["  permitted end-effector twists (a basis, pivots = 1; at the world origin, rad/s and m/s):",
             "    " + " ".join(f"{a:>7}" for a in axes)]
    for t in _echelon(mob.twists.T):
        lines.append("    " + " ".join(f"{v:7.3f}" if abs(v) > 5e-4 else f"{0:7.0f}" for v in t))
    return lines


def _echelon(rows: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The reduced row echelon form of a basis (rows): a 1 at each pivot, the leftmost first,
    so that a basis prints as readable motions (e.g. ``e1.x = 1, e2.x = -1``: gripping)."""
    R = np.array(rows, dtype=float)
    pivot_row = 0
    for col in range(R.shape[1]):
        if pivot_row == len(R):
            break
        best = pivot_row + int(np.argmax(np.abs(R[pivot_row:, col])))
        if abs(R[best, col]) < tol:
            continue
        R[[pivot_row, best]] = R[[best, pivot_row]]
        R[pivot_row] /= R[pivot_row, col]
        others = np.arange(len(R)) != pivot_row
        R[others] -= np.outer(R[others, col], R[pivot_row])
        pivot_row += 1
    return R


def _pm2e_text(mech: Mechanism) -> list[str]:
    """The graph of Fig. 5.3: terminal links, legs, the internal loop, the end-effector serial chains."""
    g = pm2e_graph(mech)
    lines = ["PM2E graph (Fig. 5.3):",
             f"  end-effectors: {g.ee1} on '{g.ee_links[0]}', {g.ee2} on '{g.ee_links[1]}'",
             "  terminal links: " + ", ".join(f"{t} (legs: {', '.join(c.name for c in g.legs[t]) or 'none'})"
                                             for t in g.terminal_links),
             "  internal loop: " + " -> ".join(f"{c.name} ({c.start} -> {c.end})" for c in g.internal)]
    for k in g.ee_chains:
        steps = ", ".join(f"{s.chain.name}{'' if s.forward else ' (reversed)'}" for s in k.steps)
        passes = ", ".join(k.intermediate_links) or "no terminal link"
        lines.append(f"  end-effector serial chain {k.name}: {steps}; C = {k.connectivity}, "
                     f"{mech.dim - k.connectivity} constrained direction(s); passes {passes}")
    return lines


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
        "frame": getattr(result, "frame", "ee"),
        "reference_point": _points_json(mech, cfg, getattr(result, "frame", "ee")),
        "residual": cfg.residual,
        "joints": {j.name: float(cfg.q[j.idx_q]) for c in mech.chains for j in c.joints},
    }
    if fd is not None:
        out["K_fd"] = fd.values.tolist()
    return out


def _points_json(mech, cfg, frame):
    """The reference point(s) the matrix refers to: one list (PM) or one per end-effector (PM2E)."""
    if not mech.is_pm2e:
        return cfg.reference_point(mech.end_effector.name).tolist()
    return {name: M.translation.tolist() for name, M in zip(mech.end_effectors, frame_points(mech, cfg, frame))}


def _pose_line(mech, cfg) -> str:
    name = f"pose '{cfg.pose_name}'" if cfg.pose_name else "pose"
    coords = "; ".join(f"{ee}: {pose_text(M, mech.planar)}" for ee, M in cfg.ee.items())
    return f"{mech.name}  {name}: {coords}  (loop residual {cfg.residual:.2g} m)"


def _frame_line(mech, cfg, frame: str) -> str:
    if not mech.is_pm2e:
        return f"reference point: ({_v(cfg.reference_point(mech.end_effector.name))}) m, world axes"
    what = {"ee": "end-effector reference points, world axes", "world": "the points that coincide with the "
            "world origin, world axes (the thesis's K^O)", "measurement": "measurement frames (Eq. 6.26)"}[frame]
    points = "; ".join(f"{n}: ({_v(M.translation)}) m" for n, M in zip(mech.end_effectors,
                                                                       frame_points(mech, cfg, frame)))
    return f"frame: {frame}, {what}: {points}"


def stiffness_text(mech, result, fd=None) -> str:
    cfg = result.configuration
    arm = ", moment arm from the base point (Sect. 4.2.3)" if result.moment_arm == "base" else ""
    if mech.elements:
        arm += ("; structural compliance on" + (f" (torsion: {result.torsion})" if result.torsion else "")
                if result.structural else "; no structural compliance (Eq. 3.18)")
    lines = [
        _pose_line(mech, cfg),
        f"loading: {result.loading}: {LOADING_HELP[result.loading]}{arm}",
        _frame_line(mech, cfg, getattr(result, "frame", "ee")),
        result.K.to_text(f"K = -dW/dx, twists [{' '.join(result.axes)}]:"),
        result.wrench.to_text("wrench the mechanism applies (J_e^-T tau_e):"),
    ]
    if fd is not None:
        lines.append(fd.to_text("K by central finite differences of the assembled equilibrium wrench:"))
    return "\n".join(lines)


def cmd_stiffness(args) -> int:
    mech = _load(args)
    cfg = assemble(mech, _pose(mech, args))
    result = stiffness(mech, cfg, args.loading, args.moment_arm, args.structural, args.torsion, args.frame)
    if args.finite_differences and args.frame != "ee":
        raise PoseError(None, "--finite-differences", "finite differences are taken at the EE reference points "
                        "(--frame ee)")
    fd = stiffness_fd(mech, cfg) if args.finite_differences else None
    data = finite(stiffness_json(mech, result, fd), mech.files)
    print(json.dumps(data, indent=2, allow_nan=False) if args.json else stiffness_text(mech, result, fd))
    return 0


#: JSON keys whose lists run along the result's axes (entries are named by axis label)
AXIS_KEYS = ("K", "K_fd", "wrench")


def finite(data, file: str | None = None, where: str = "", axes=None):
    """``data`` (the JSON of a result) unchanged if every number in it is finite; otherwise a
    :class:`StiffnessError` naming the first entry that is not (``K[x,y]``, ``wrench[y]``): a
    non-finite number is never printed, as text or as JSON (which has no such numbers: RFC 8259)."""
    if isinstance(data, dict):
        axes = data.get("axes", axes)
        for k, v in data.items():
            finite(v, file, f"{where}.{k}" if where else str(k), axes)
    elif isinstance(data, (list, tuple)):
        by_axis = axes is not None and where.split("[")[0] in AXIS_KEYS and len(data) == len(axes)
        for i, v in enumerate(data):
            label = axes[i] if by_axis else str(i)
            finite(v, file, f"{where[:-1]},{label}]" if where.endswith("]") and by_axis else f"{where}[{label}]",
                   axes)
    elif isinstance(data, float) and not math.isfinite(data):
        raise StiffnessError(file, where, f"is {data}, not a finite number, so it is not printed (the computation "
                             "overflowed: is a stiffness or a length in the wrong unit?)")
    return data


# ----------------------------------------------------------------------------- wrench


def cmd_wrench(args) -> int:
    """``pm2e wrench``: the wrench(es) the mechanism applies on its end-effector(s) at a pose
    (Eqs. 2.20, 5.62, 5.69), or their change from ``--relative-to`` (Eq. 6.29)."""
    mech = _load(args)
    cfg = assemble(mech, _pose(mech, args))
    before = assemble(mech, named_pose(mech, args.relative_to)) if args.relative_to else None
    if mech.is_pm2e:
        W = (differential_wrench(mech, before, cfg, args.frame) if before is not None
             else static_wrenches(mech, cfg, args.frame))
    else:
        if args.frame != "ee":
            raise PoseError(None, "--frame", "a single end-effector's wrench is at its reference point (--frame ee)")
        W = net_wrench(mech, cfg)
        if before is not None:
            W = LabelledVector(W.values - net_wrench(mech, before).values, W.axes)
    title = (f"change of the wrench from pose '{args.relative_to}' (Eq. 6.29)" if before is not None
             else "wrench the mechanism applies")
    data = finite({"model": mech.files, "pose_name": cfg.pose_name,
                   "pose": {n: pose_dict(M, mech.planar) for n, M in cfg.ee.items()},
                   "axes": list(W.axes), "wrench": W.values.tolist(), "frame": args.frame,
                   "relative_to": args.relative_to, "residual": cfg.residual,
                   "reference_point": _points_json(mech, before or cfg, args.frame)}, mech.files)
    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
    else:
        print("\n".join([_pose_line(mech, cfg), _frame_line(mech, before or cfg, args.frame),
                         W.to_text(title + ":")]))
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
    from .deflection import ee_prefix
    if args.scale is not None and not (math.isfinite(args.scale) and args.scale > 0):
        raise Pm2eError(None, "--scale", f"{args.scale:g} is not a positive finite amplification")
    mech = _load(args)
    v = viz.view(mech, args.pose, args.wrench, (args.ee1_wrench, args.ee2_wrench), args.scale, args.loading,
                 args.structural, args.chain)
    for m in v.messages:
        print(f"pm2e: {m.level}: {m.text}", file=sys.stderr)
    if v.deflection is not None:
        several = len(mech.end_effectors) > 1
        print(f"dx = K^-1 w at the reference point{'s' if several else ''}, world axes (drawn x {v.scale:.3g}): "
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


def _pose_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose", help="named pose of the model")
    p.add_argument("--ee", help="explicit EE pose: planar x=..,y=..,rz=..; spatial x,y,z (m), roll,pitch,yaw "
                   "(rad, URDF rpy); omitted coordinates are 0")
    p.add_argument("--ee1", help="explicit pose of the first end-effector of a PM2E (as --ee)")
    p.add_argument("--ee2", help="explicit pose of the second end-effector of a PM2E (as --ee)")
    p.add_argument("--joints", metavar="SPEC", help="NAME=VALUE,... joint values: the pose of a serial arm, "
                   "or assembly seeds that pick the branch of a parallel one")
    p.add_argument("--frame", choices=FRAMES, default="ee", help="PM2E: matrices and wrenches at the EE "
                   "reference points (ee, default), in the measurement frames (measurement, Eq. 6.26) or at the "
                   "points coinciding with the world origin (world)")


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line, ``pm2e: error: ...``, like every other error."""

    def error(self, message: str):
        self.exit(2, f"pm2e: error: {_one_line(message)} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="pm2e", description="Cartesian stiffness of parallel manipulators "
                 "(Hoevenaars 2016) with Pinocchio.")
    ap.add_argument("--version", action="version", version=f"pm2e-pin {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="bodies, chains, joints, mobility, loops and named poses")
    _model_args(p)
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("stiffness", help="Cartesian stiffness matrix K at a pose (Eqs. 2.43, 6.2)")
    _model_args(p)
    _pose_args(p)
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
    p = sub.add_parser("wrench", help="static wrenches on the end-effector(s) (Eqs. 2.20, 5.62, 5.69, 6.29)")
    _model_args(p)
    _pose_args(p)
    p.add_argument("--relative-to", metavar="POSE", help="the change from this named pose (Eq. 6.29), in its "
                   "frames")
    p.add_argument("--json", action="store_true", help="one JSON object instead of text")
    p.set_defaults(func=cmd_wrench)
    p = sub.add_parser("view", help="meshcat scene: the mechanism, screws, a load, its deflection, ellipsoids")
    _model_args(p)
    p.add_argument("--pose", help="named pose of the model (default: the home pose)")
    p.add_argument("--wrench", metavar="SPEC", help="external wrench on the end-effector at its reference point, "
                   "world axes: fx,fy,fz (N), mx,my,mz (N m); planar models take fx, fy, mz")
    p.add_argument("--ee1-wrench", metavar="SPEC", help="a PM2E: wrench on the first end-effector at its reference "
                   "point (components as --wrench; omitted: zero)")
    p.add_argument("--ee2-wrench", metavar="SPEC", help="a PM2E: wrench on the second end-effector (as --ee1-wrench)")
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


#: positional arguments, by their names in argparse's namespace, as the usage line names them
POSITIONAL = {"model": "MODEL", "models": "MODEL"}


def check_not_empty(args: argparse.Namespace) -> None:
    """An option given as an empty string (``--ee ""``, ``--pose ""``) is an error, never the
    same as leaving it out."""
    for key, value in vars(args).items():
        values = value if isinstance(value, list) else [value]
        if any(isinstance(v, str) and not v.strip() for v in values):
            name = POSITIONAL.get(key, "--" + key.replace("_", "-"))
            raise Pm2eError(None, name, "is empty: give a value, or leave the option out")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_not_empty(args)
        with np.errstate(over="ignore", invalid="ignore"):  # what overflows is refused by name (finite)
            return args.func(args)
    except Pm2eError as exc:
        print(f"pm2e: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or device the command reads or writes, outside the checked paths
        if isinstance(exc, BrokenPipeError):  # e.g. `pm2e ... | head`: the reader went away
            _silence_stdout()
            return 1
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"pm2e: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that Python's final flush is quiet."""
    import os
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
