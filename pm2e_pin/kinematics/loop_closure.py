"""The loop-closure equations of assembly and their Gauss-Newton solve.

The unknowns are the joints of every chain and the floating joints of bodies that are not
end-effectors (:func:`solved_joints`); the equations are the closures (:class:`Closure`): each
loop of the model file (6-D welds, ``x y rz`` for planar loops, the origins for balls and points)
and each end-effector held at its target, plus the joint couplings. The residual and its Jacobian
come from Pinocchio's forward kinematics and frame Jacobians; :func:`gauss_newton` takes damped
steps with numpy's least-squares solver. The texts say which coordinates of a closure stay open.
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.extension import CLOSURE_TEXT
from ..model.mechanism import Mechanism
from ..model.topology import carrying_joints


POSITION_TOL = 1e-9  # m: a loop that does not close better than this is not closed
ROTATION_TOL = 1e-9  # rad
NEWTON_TOL = 1e-13

# ----------------------------------------------------------------------------- residuals


@dataclass(frozen=True)
class Closure:
    """One closure equation: frame ``tip`` meets frame ``to`` (or a world target)."""

    name: str
    tip: int
    to: int | None  # None: the target is an EE placement (serial arm)
    ee: str | None
    rows: tuple  # which of [x y z rx ry rz] are enforced
    kind: str = "weld"
    checked: tuple = (0, 1, 2, 3, 4, 5)  # which must close at the end (planar: also out of plane)
    dofs: int = 6  # the chain's connectivity


def loop_closures(mech: Mechanism, targets: bool = True) -> list[Closure]:
    """The closure equations: a mechanism of legs, each chain's tip on the frame it closes on (a
    serial arm's on its end-effector target); any other, every loop's two frames and, with
    ``targets``, each end-effector that is a link of the tree (not a body) on its target."""
    out = []
    ee_by_link = {e.link: e.name for e in mech.end_effectors.values()}
    if mech.has_legs:
        for c in mech.chains:
            kind = c.loop.kind if c.loop is not None else "weld"
            rows, checked = CLOSURE_ROWS[kind]
            out.append(Closure(c.name, c.tip_frame, c.end_frame,
                                None if c.end_frame is not None else ee_by_link[c.end], rows, kind, checked,
                                c.connectivity))
        return out
    out += named_closures(mech)
    if targets:
        kind = "planar" if mech.planar else "weld"
        for name, e in mech.end_effectors.items():
            if e.link not in mech.bodies:
                rows, checked = CLOSURE_ROWS[kind]
                if name in mech.directions:  # held in its declared directions only
                    rows = checked = tuple(ROW_NAMES.index(a) for a in mech.directions[name])
                out.append(Closure(name, mech.model.getFrameId(e.link, pin.BODY), None, name, rows, kind, checked,
                                    len(rows)))
    return out


def named_closures(mech: Mechanism) -> list[Closure]:
    """Every loop as the file names it: its two frames, as Pinocchio places them."""
    out = []
    for cl in mech.closures:
        rows, checked = CLOSURE_ROWS[cl.kind]
        out.append(Closure(cl.name, cl.frame_a, cl.frame_b, None, rows, cl.kind, checked, len(rows)))
    return out


def solved_joints(mech: Mechanism) -> list:
    """The revolute and prismatic joints assembly solves for: a mechanism of legs, its chains'
    joints; any other, every joint that moves a closure's frame or an end-effector (the others
    carry nothing and keep their values), but the locked ones."""
    if mech.has_legs:
        return [j for c in mech.chains for j in c.joints]
    frames = [f for cl in mech.closures for f in (cl.frame_a, cl.frame_b)]
    frames += [mech.model.getFrameId(e.link, pin.BODY) for e in mech.end_effectors.values()]
    carrying = carrying_joints(mech.model, frames)
    return [j for j in mech.joints if j.joint_id in carrying and j.role is not None and j.role.role != "locked"]


#: closure type -> (rows of [x y z rx ry rz] solved, rows that must close: a planar model's loops close out of
#: its plane as well, which the chains' geometry must ensure)
CLOSURE_ROWS = {"weld": (tuple(range(6)), tuple(range(6))), "planar": ((0, 1, 5), tuple(range(6))),
                "ball": ((0, 1, 2), (0, 1, 2)), "point": ((0, 1), (0, 1, 2))}
ROW_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def unknown_velocities(mech: Mechanism) -> np.ndarray:
    """Velocity indices solved by assembly: chain joints and non-EE floating bodies."""
    idx = [j.idx_v for j in solved_joints(mech)]
    for b in mech.bodies.values():
        if not b.is_base and b.end_effector is None:
            s = mech.model.idx_vs[b.joint_id]
            idx += list(range(s, s + 6))
    return np.array(sorted(idx), dtype=int)


def closure_errors(mech, data, closures, targets) -> list[np.ndarray]:
    """Per closure: 6-vector [position error (world); rotation error log3(R1 R2^T)]."""
    out = []
    for cl in closures:
        M1 = data.oMf[cl.tip]
        M2 = data.oMf[cl.to] if cl.to is not None else targets[cl.ee]
        e = np.concatenate((M1.translation - M2.translation, pin.log3(M1.rotation @ M2.rotation.T)))
        out.append(e)
    return out


def residual_and_jacobian(mech, data, q, closures, targets, unknown):
    model = mech.model
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    errs = closure_errors(mech, data, closures, targets)
    rows_r, rows_J = [], []
    for cl, e in zip(closures, errs):
        M2 = data.oMf[cl.to] if cl.to is not None else targets[cl.ee]
        R = data.oMf[cl.tip].rotation @ M2.rotation.T
        J = pin.getFrameJacobian(model, data, cl.tip, pin.LOCAL_WORLD_ALIGNED).copy()
        if cl.to is not None:
            J2 = pin.getFrameJacobian(model, data, cl.to, pin.LOCAL_WORLD_ALIGNED)
            J[:3] -= J2[:3]
            J[3:] -= R @ J2[3:]
        J[3:] = pin.Jlog3(R) @ R.T @ J[3:]  # d log3(R1 R2^T) = Jlog3(R) R^T (w1 - R w2)
        rows_r.append(e[list(cl.rows)])
        rows_J.append(J[list(cl.rows)][:, unknown])
    if mech.couplings:
        g, G = coupling_equations(mech, q)
        rows_r.append(g)
        rows_J.append(G[:, unknown])
    if not rows_r:
        return np.zeros(0), np.zeros((0, len(unknown))), errs
    return np.concatenate(rows_r), np.vstack(rows_J), errs


def coupling_equations(mech: Mechanism, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint couplings' equations g = q_joint - poly(q_to - to_ref) - joint_ref (MuJoCo's joint
    equality) and their Jacobian over the velocities (couplings x nv)."""
    model = mech.model
    g, G = np.zeros(len(mech.couplings)), np.zeros((len(mech.couplings), model.nv))
    for i, c in enumerate(mech.couplings):
        a = mech.joint(c.joint)
        q_to = float(q[mech.joint(c.to).idx_q]) if c.to is not None else 0.0
        g[i] = q[a.idx_q] - c.value(q_to)
        G[i, a.idx_v] = 1.0
        if c.to is not None:
            G[i, mech.joint(c.to).idx_v] -= c.value(q_to, 1)
    return g, G


def set_end_effectors(mech: Mechanism, q: np.ndarray, targets: dict) -> None:
    for name, M in targets.items():
        body = mech.body_of_ee(mech.end_effectors[name])
        if body is not None:
            place_body(mech, q, body.name, M)


def gauss_newton(mech, q, targets, closures, unknown, max_iter=40):
    """Damped Gauss-Newton on the closure equations; returns (q, |residual|_inf)."""
    model, data = mech.model, pin.Data(mech.model)
    q = q.copy()
    set_end_effectors(mech, q, targets)
    r, A, _ = residual_and_jacobian(mech, data, q, closures, targets, unknown)
    norm = np.linalg.norm(r)
    for _ in range(max_iter):
        if np.abs(r).max(initial=0.0) < NEWTON_TOL:
            break
        dx = np.zeros(model.nv)
        dx[unknown] = -np.linalg.lstsq(A, r, rcond=None)[0]  # numpy: scipy.linalg costs 0.15 s of start-up
        step, improved = 1.0, False
        for _ in range(12):
            q_try = pin.integrate(model, q, step * dx)
            r_try, A_try, _ = residual_and_jacobian(mech, data, q_try, closures, targets, unknown)
            if np.linalg.norm(r_try) < norm:
                q, r, A, norm, improved = q_try, r_try, A_try, np.linalg.norm(r_try), True
                break
            step *= 0.5
        if not improved:
            break
    return q, float(np.abs(r).max(initial=0.0))

def frames_text(mech: Mechanism, cl: Closure) -> str:
    """`` 'A' and 'B' (<where>)``: the frames the model names for a closure's loop."""
    loop = next((lp for lp in mech.loops if lp.name == cl.name), None)
    if loop is None:
        return ""
    return f" '{loop.link}' and '{loop.to}'" + (f" ({loop.where})" if loop.where else "")


def checked_error(cl: Closure, e: np.ndarray) -> np.ndarray:
    """The closure error with the coordinates the closure leaves free (a ball's rotation) zeroed."""
    out = np.zeros(6)
    out[list(cl.checked)] = e[list(cl.checked)]
    return out


def residual_text(cl: Closure, e: np.ndarray) -> str:
    """Which coordinates of a closure stay open, e.g. ``rz 0.31 rad open; a planar loop closes x, y and rz``:
    names the coordinate a chain cannot reach (a two-joint leg on a planar loop cannot set rz)."""
    open_rows = [k for k in cl.rows if abs(e[k]) > POSITION_TOL]
    parts = [f"{ROW_NAMES[k]} {e[k]:.3g} {'m' if k < 3 else 'rad'}" for k in open_rows] or \
        [f"residual {np.linalg.norm(e[:3]):.3g} m, {np.linalg.norm(e[3:]):.3g} rad"]
    hint = f"; a {cl.kind} closure makes {CLOSURE_TEXT[cl.kind]} coincide"
    pin_closure = "point" if cl.kind == "planar" else "ball"
    if cl.kind in ("planar", "weld") and open_rows and all(k >= 3 for k in open_rows):
        hint += (" and only its rotation stays open: if the chain meets the end-effector at a pin, close it with "
                 f"type=\"{pin_closure}\"")
    elif cl.kind in ("planar", "weld") and cl.dofs < len(cl.rows):
        hint += (f", but the chain has {cl.dofs} joints for those {len(cl.rows)} coordinates, so it reaches only some "
                 f"placements; if it meets the end-effector at a pin, close it with type=\"{pin_closure}\"")
    return "open: " + ", ".join(parts) + hint


def place_body(mech: Mechanism, q: np.ndarray, body: str, M: pin.SE3) -> None:
    s = mech.model.idx_qs[mech.bodies[body].joint_id]
    q[s:s + 7] = pin.SE3ToXYZQUAT(M)
