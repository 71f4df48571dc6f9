"""``pm2e info``: bodies, chains, roles, structural elements, the PM2E graph, mobility, screws and poses."""
from __future__ import annotations

import numpy as np

from ..errors import Pm2eError, printable
from ..kinematics.assembly import home_configuration
from ..kinematics.loop_closure import CLOSURE_ROWS
from ..kinematics.jacobians import chain_screws
from ..labelled import ee_axes
from ..model.elements import flexure_stiffness
from ..model.graph import pm2e_graph
from ..model.mechanism import Mechanism
from ..statics.pm2e_jacobian import pm2e_axes
from ..statics.mobility import mobility
from ..statics.redundant import is_redundant_arm
from ..statics.subspace import check_directions
from .common import load_model, model_args, vector_text


def info_text(mech: Mechanism) -> str:
    ext = mech.source.extension
    lines = [f"model: {mech.name}  ({printable(mech.files)})"]
    lines += [f"  imported: {printable(line, keep_spaces=True)}" for line in mech.source.imported]  # file names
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
        ref = (f"the EE point at world ({vector_text(e.reference_world)}) m" if e.reference_world is not None
               else f"({vector_text(e.reference)}) m in the '{e.link}' frame")
        declared = (f"; directions {' '.join(mech.directions[e.name])} (the others constrained: K is on these)"
                    if e.name in mech.directions else "")
        lines.append(f"  {e.name}: link '{e.link}', reference point {ref}{declared}")
    lines.append("chains:")
    for c in mech.chains:
        closure = f"loop '{c.loop.name}' ({c.loop.kind}: {c.loop.link} = {c.loop.to})" if c.loop else "ends at the EE"
        if c.pair_dofs:
            closure += f"; its {'spherical pair' if c.pair_dofs == 3 else 'revolute about z'} counts in C"
        lines.append(f"  {c.name}: {c.start} -> {c.end}, C = {c.connectivity}, {closure}")
        for j in c.joints:
            lines.append(f"    {j.name:<24} {j.kind:<9} {_role_text(j)}")
        for el in mech.elements_of(c):
            lines.append(f"    structural: {el.name} ({_element_text(el)})")
    lines.append("loops: " + (", ".join(f"{lp.name} ({lp.kind})" for lp in mech.loops) or "none"))
    if not mech.has_legs:
        lines += _tree_text(mech)
    elif mech.is_pm2e:
        lines += _pm2e_text(mech)
    lines += _mobility_text(mech)
    lines.append("named poses:")
    for p in mech.poses.values():
        coords = "; ".join(f"{ee}: " + ",".join(f"{k}={v:.6g}" for k, v in _pose_coords(xyz, rpy, mech.planar).items())
                           for ee, (xyz, rpy) in p.ee.items())
        home = "  (home)" if p.name == mech.home_pose else ""
        lines.append(f"  {p.name}: {coords or 'joint values only'}{home}")
    return "\n".join(lines)


def _mobility_text(mech: Mechanism) -> list[str]:
    """One mobility line (at the home pose), then the screws or the end-effectors' motions; what cannot
    be computed is said once, on its own line."""
    try:
        cfg = home_configuration(mech)
        mob = mobility(mech, cfg)
    except Pm2eError as exc:
        return [f"mobility: not computed ({exc})"]
    if mech.has_legs:
        over = (f", overconstrained: {mob.constraints} wrenches of constraint, {mob.redundant} redundant"
                if mob.overconstrained else ", not overconstrained")
    else:  # the closures' equations, the dependent ones left out (statics.equilibrium.redundant_components)
        rows = sum(len(CLOSURE_ROWS[cl.kind][0]) for cl in mech.closures) + len(mech.couplings)
        over = f", closure equations: {rows}, {mob.redundant} of them redundant (left out, rank-revealing)"
    lines = [f"mobility: {mob.dof} (at pose '{cfg.pose_name}'{over})"]
    try:
        if mech.directions:
            check_directions(mech, cfg)
        if not mech.has_legs:
            lines += _motions_text(mech, mob)
        elif is_redundant_arm(mech):
            lines.append(f"redundant serial arm: C = {mech.chains[0].connectivity} joints for a {mech.dim}-dimensional "
                         "analysis; K by the compliance route, C = J K_q^-1 J^T (statics/redundant.py)")
        else:
            lines += _motions_text(mech, mob) if mech.is_pm2e else _screws_text(mech, cfg)
    except Pm2eError as exc:
        lines.append(f"screws: not computed ({exc})")
    return lines


def _tree_text(mech: Mechanism) -> list[str]:
    """A mechanism that is not the thesis's legs: its joints, closures, couplings and tendon springs."""
    lines = [f"topology: a kinematic tree with closures, not legs from body to body ({mech.legs_problem}); "
             "loading none and exact analyse it, thesis does not", "joints:"]
    for j in mech.joints:
        lines.append(f"  {j.name:<26} {j.kind:<9} {_role_text(j) if j.role is not None else 'carries nothing'}")
    lines.append("closures: " + (", ".join(f"{c.name} ({c.kind})" for c in mech.closures) or "none"))
    if mech.ignored_closures:
        lines.append(f"left out, in branches that carry nothing to an end-effector: {', '.join(mech.ignored_closures)}")
    for c in mech.couplings:
        poly = " + ".join(f"{v:g} d^{k}" for k, v in enumerate(c.polycoef) if v)
        lines.append(f"coupling {c.name}: {c.joint} = {c.joint_ref:g} + {poly or '0'}"
                     + (f", d = {c.to} - {c.to_ref:g}" if c.to is not None else ""))
    for t in mech.tendons:
        terms = " + ".join(f"{coef:g} {j}" for j, coef in t.terms)
        rest = f"rest {t.rest:g}" if t.rest is not None else "rest = its length at the pose"
        lines.append(f"tendon spring {t.name}: k = {t.stiffness:g} on {terms}, {rest}")
    return lines


def _motions_text(mech: Mechanism, mob) -> list[str]:
    """The end-effector motions a PM2E permits: a basis of twists of both, at the world origin."""
    axes = pm2e_axes(mech, pm2e_graph(mech)) if mech.has_legs else ee_axes(mech.planar, len(mech.end_effectors))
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
        names = c.twist_names + [f"virtual {k + 1}" for k in range(s.restriction.shape[1])]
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
    if r.role in ("zero_stiffness", "locked"):
        return r.role
    unit = "N m/rad" if j.kind == "revolute" else "N/m"
    runit = "rad" if j.kind == "revolute" else "m"
    rest = f"rest {r.rest:g} {runit}" if r.rest is not None else "rest = current position"
    return f"{r.role}, k = {r.stiffness:g} {unit}, {rest}"


def run(args) -> int:
    mech = load_model(args)
    print(info_text(mech))
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("info", help="bodies, chains, joints, mobility, loops and named poses")
    model_args(p)
    p.set_defaults(func=run)
