"""Assembly: given the end-effector pose(s), solve every joint so that all loops close.

This is the thesis's leg-by-leg inverse kinematics, generalised: the unknowns are the
joints of every chain (and the floating joints of bodies that are not end-effectors), the
equations are the loop closures (6D welds, or ``x y rz`` for planar loops). They are solved
by damped Gauss-Newton steps on Pinocchio's forward kinematics and frame Jacobians, with
numpy's least-squares solver for each step.

The assembly branch is deterministic: the home configuration is solved once from the joint
seeds of the model file, and every other pose is reached from it by continuation along the
straight path in pose space (a pose that carries its own joint seeds starts from those).
"""

import math
import weakref
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from ..errors import ModelError, PoseError
from ..model.mechanism import Mechanism, wrap_angle
from ..model.poses import Pose, named_pose
from .loop_closure import (
    POSITION_TOL,
    ROTATION_TOL,
    checked_error,
    closure_errors,
    coupling_equations,
    frames_text,
    gauss_newton,
    loop_closures,
    named_closures,
    place_body,
    residual_text,
    set_end_effectors,
    solved_joints,
    unknown_velocities,
)


MAX_STEPS = 1000  # continuation steps along the path in pose space, at most


@dataclass(frozen=True, eq=False)
class Configuration:
    """What depends on the pose: joint coordinates, EE placements, reference points."""

    q: np.ndarray
    ee: dict  # ee name -> pin.SE3 (world)
    reference_local: dict  # ee name -> reference point in the EE link frame
    residual: float  # largest loop-closure position error, m
    residual_rotation: float  # largest loop-closure rotation error, rad
    pose_name: str | None = None
    data: pin.Data = field(default=None, repr=False)
    posed_joints: tuple = ()  # the joints a pose by joint values gave (their servos' set points)

    @property
    def label(self) -> str:
        """How messages name this configuration: ``pose 'I-a'``, or ``the given pose``."""
        return f"pose '{self.pose_name}'" if self.pose_name else "the given pose"

    def reference_point(self, ee_name: str) -> np.ndarray:
        """The EE reference point in world coordinates."""
        return self.ee[ee_name].act(self.reference_local[ee_name])

    def joint_value(self, mech: Mechanism, name: str) -> float:
        jid = mech.model.getJointId(name)
        return float(self.q[mech.model.idx_qs[jid]])


def detached(cfg: Configuration) -> Configuration:
    """``cfg`` without its Pinocchio data: the joint values and placements a result keeps (a ``Data``
    is megabytes for a large model; :func:`with_kinematics` computes it again)."""
    return cfg if cfg.data is None else replace(cfg, data=None)


def attached(mech: Mechanism, cfg: Configuration) -> Configuration:
    """``cfg`` with its Pinocchio data: itself, or (a result's :func:`detached` configuration) with
    the data computed again."""
    return cfg if cfg.data is not None else with_kinematics(mech, cfg)


def with_kinematics(mech: Mechanism, cfg: Configuration, data: pin.Data | None = None) -> Configuration:
    """``cfg`` with its Pinocchio data computed (joint and frame placements, joint Jacobians), in
    ``data`` if given (a ``Data`` of the model that nothing else uses any more)."""
    data = pin.Data(mech.model) if data is None else data
    pin.computeJointJacobians(mech.model, data, cfg.q)
    pin.updateFramePlacements(mech.model, data)
    return replace(cfg, data=data)

def _ee_placements_from_q(mech, q) -> dict:
    data = pin.Data(mech.model)
    pin.framesForwardKinematics(mech.model, data, q)
    return {name: data.oMf[mech.model.getFrameId(e.link, pin.BODY)].copy() for name, e in mech.end_effectors.items()}


def _path_steps(start: dict, target: dict, size: float) -> int:
    """Continuation steps: about 0.2 rad and a tenth of the mechanism size per step (at most
    MAX_STEPS; :func:`reach_problem` has refused targets out of reach before)."""
    n = 1.0
    for name, M in target.items():
        d = start[name].actInv(M)
        n = max(n, np.linalg.norm(pin.log3(d.rotation)) / 0.2,
                math.hypot(*(M.translation - start[name].translation)) / (0.1 * size))
    return int(np.ceil(min(n, MAX_STEPS)))


def chain_reach(mech: Mechanism, chain) -> tuple[float, list] | None:
    """An upper bound on the distance from a chain's first joint to its tip frame, whatever its
    joint values: the lengths of the offsets between its joints and to the tip, plus the
    largest travel of each prismatic joint. Returns (bound, prismatic joints); None where the
    chain is not a plain sequence of joints or a stroke is unbounded."""
    model = mech.model
    reach, prismatic = 0.0, []
    for k, j in enumerate(chain.joints):
        if k > 0:
            if model.parents[j.joint_id] != chain.joints[k - 1].joint_id:
                return None
            reach += float(np.linalg.norm(model.jointPlacements[j.joint_id].translation))
        if j.kind == "prismatic":
            stroke = max(abs(v) for v in mech.limits(j.joint_id))
            if not np.isfinite(stroke):
                return None
            reach += stroke
            prismatic.append(j)
    tip = model.frames[chain.tip_frame]
    if not chain.joints or tip.parentJoint != chain.joints[-1].joint_id:
        return None
    return reach + float(np.linalg.norm(tip.placement.translation)), prismatic


def reach_problem(mech: Mechanism, q: np.ndarray, targets: dict) -> str | None:
    """Why the EE targets are out of reach, or None: a chain from the base whose end (on an
    end-effector) would lie farther from its first joint than :func:`chain_reach` allows.
    A cheap test before the solve, so that a unit slip (mm for m) is refused at once."""
    q = q.copy()
    set_end_effectors(mech, q, targets)
    data = pin.Data(mech.model)
    pin.framesForwardKinematics(mech.model, data, q)
    ee_links = {e.link: name for name, e in mech.end_effectors.items()}
    for c in mech.chains:
        if not mech.bodies[c.start].is_base or c.end not in ee_links:
            continue
        bound = chain_reach(mech, c)
        if bound is None:
            continue
        reach, prismatic = bound
        first = c.joints[0].joint_id
        origin = (data.oMi[mech.model.parents[first]] * mech.model.jointPlacements[first]).translation
        goal = targets[ee_links[c.end]].translation if c.end_frame is None else data.oMf[c.end_frame].translation
        planar = c.loop is not None and c.loop.kind == "planar"
        distance = math.hypot(*(goal - origin)[:2 if planar else 3])
        if distance > reach * (1 + 1e-9) + POSITION_TOL:
            strokes = ", ".join(f"'{j.name}' up to {max(abs(v) for v in mech.limits(j.joint_id)):.6g} m"
                                for j in prismatic)
            return (f"unreachable: loop '{c.name}' cannot close: its end would be {distance:.6g} m from its first "
                    f"joint, beyond the chain's reach of {reach:.6g} m (its link offsets"
                    + (f" and prismatic joint(s) {strokes})" if prismatic else ")"))
    return None


def _interpolate(start: dict, target: dict, s: float) -> dict:
    return {name: pin.SE3.Interpolate(start[name], M, s) for name, M in target.items()}


def mechanism_size(mech, q) -> float:
    """The largest extent (m) of the chains' first joints and last frames at ``q`` (a mechanism
    without legs: of its joints and its closures' frames): the mechanism's size."""
    data = pin.Data(mech.model)
    pin.framesForwardKinematics(mech.model, data, q)
    if mech.has_legs:
        pts = [data.oMf[c.tip_frame].translation for c in mech.chains]
        pts += [data.oMi[c.base_joint.joint_id].translation for c in mech.chains]
    else:
        pts = [data.oMf[f].translation for cl in mech.closures for f in (cl.frame_a, cl.frame_b)]
        pts += [data.oMi[j.joint_id].translation for j in mech.joints]
    pts = np.array(pts).reshape(-1, 3)
    if not len(pts):
        return 1e-3
    return max(float(np.ptp(pts, axis=0).max()), 1e-3)


# ----------------------------------------------------------------------------- public


def seed_q(mech: Mechanism, pose: Pose | None = None) -> np.ndarray:
    """Neutral configuration with the joint seeds of the model file and of the pose."""
    q = pin.neutral(mech.model)
    for j in mech.joints:
        if j.role is not None and j.role.seed is not None:
            q[j.idx_q] = j.role.seed
    if pose is not None:
        for name, value in list(pose.seeds.items()) + list(pose.joints.items()):
            q[mech.model.idx_qs[mech.model.getJointId(name)]] = value
    return q


_HOME: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def home_configuration(mech: Mechanism) -> Configuration:
    """The assembled home pose of ``mech``, solved once: where every continuation starts."""
    if mech not in _HOME:
        _HOME[mech] = assemble_from_seeds(mech, mech.home_pose)
    return _HOME[mech]


def assemble_from_seeds(mech: Mechanism, pose: Pose | str | None) -> Configuration:
    """Solve ``pose`` directly from the seeds (used for the home pose)."""
    if pose is None and not mech.loops:
        pose = Pose({})  # a serial arm: its seeds (default zero) are a configuration
    if pose is None:
        raise PoseError(mech.files, None, "the model has no named pose to start assembly from; "
                        "add a <pm2e:pose> (or give one with home=)")
    if isinstance(pose, str):
        pose = named_pose(mech, pose)
    q = seed_q(mech, pose)
    if by_joints(mech, pose):
        _seed_bodies(mech, q, {}, from_base=True)
        return _forward(mech, pose, q, 1)
    _check_reach(mech, pose, q, _complete_targets(mech, pose, q))
    _seed_bodies(mech, q, _complete_targets(mech, pose, q))
    return _solve(mech, pose, q, steps=1)


def _check_reach(mech: Mechanism, pose: Pose, q: np.ndarray, targets: dict) -> None:
    problem = reach_problem(mech, q, targets)
    if problem:  # before any solve: a target 1e6 m away would take forever to approach
        raise PoseError(mech.files, pose.label, problem)


def by_joints(mech: Mechanism, pose: Pose) -> bool:
    """A pose of a parallel mechanism given by joint values alone (no end-effector placement):
    forward kinematics, the given joints held and everything else solved. A pose that gives neither
    (an import's home: the loops open as drawn) is the closed configuration nearest the joint seeds,
    nothing held (Gauss-Newton's least-norm steps from the seeds)."""
    return bool(mech.loops) and not pose.ee


def _forward(mech: Mechanism, pose: Pose, q: np.ndarray, steps: int, reference: dict | None = None) -> Configuration:
    """Forward kinematics: the joints of ``pose`` held at their values (reached from ``q`` along the
    straight path in joint space), every other chain joint and every body (end-effectors too)
    solved so that all loops close; the branch is the one continued from ``q``."""
    model = mech.model
    held = {model.idx_qs[model.getJointId(n)]: v for n, v in pose.joints.items()}
    held_v = {model.idx_vs[model.getJointId(n)] for n in pose.joints}
    unknown = [j.idx_v for j in solved_joints(mech) if j.idx_v not in held_v]
    for b in mech.bodies.values():
        if not b.is_base:
            start = model.idx_vs[b.joint_id]
            unknown += list(range(start, start + 6))
    unknown = np.array(sorted(unknown), dtype=int)
    closures = loop_closures(mech, targets=False)
    q0, res = q.copy(), 0.0
    for k in range(1, steps + 1):
        q_try = q.copy()
        for i, v in held.items():
            q_try[i] = q0[i] + (v - q0[i]) * k / steps
        q, res = gauss_newton(mech, q_try, {}, closures, unknown)
        if res > POSITION_TOL:
            break
    targets = {n: M for n, M in _ee_placements_from_q(mech, q).items()}
    cfg = _finish(mech, Pose(targets, pose.name, pose.joints), q, targets, closures, res, reference)
    return replace(cfg, posed_joints=tuple(pose.joints))


def _joint_steps(mech: Mechanism, q: np.ndarray, joints: dict) -> int:
    """Continuation steps for joint values: about 0.1 rad, or a tenth of the mechanism size, per step."""
    size = mechanism_size(mech, q)
    n = 1
    for name, v in joints.items():
        jid = mech.model.getJointId(name)
        d = abs(v - q[mech.model.idx_qs[jid]])
        revolute = mech.model.joints[jid].shortname().startswith("JointModelR")
        n = max(n, int(np.ceil(d / (0.1 if revolute else 0.1 * size))))
    return n


def _seed_bodies(mech: Mechanism, q: np.ndarray, targets: dict, from_base: bool = False) -> None:
    """Place the bodies that are not end-effectors (terminal links of a PM2E) from the joint
    seeds: follow the chains outwards from the base and the end-effectors, by forward
    kinematics, so that the first Newton step starts near a closed configuration."""
    model = mech.model
    set_end_effectors(mech, q, targets)
    known = {b.name for b in mech.bodies.values() if b.is_base or (b.end_effector is not None and not from_base)}
    data = pin.Data(model)
    progress = True
    if not mech.has_legs:
        _seed_bodies_by_welds(mech, q, known)
        return
    while progress and len(known) < len(mech.bodies):
        progress = False
        for c in mech.chains:
            if c.end_frame is None or (c.start in known) == (c.end in known):
                continue
            pin.framesForwardKinematics(model, data, q)
            in_body = model.frames[c.end_frame].placement  # the weld frame in its body's frame
            if c.start in known:  # body at the chain's end: M_end = M_tip * in_body^-1
                place_body(mech, q, c.end, data.oMf[c.tip_frame] * in_body.inverse())
                known.add(c.end)
            else:  # body at the chain's start: move it so that the tip meets the known weld frame
                start = mech.bodies[c.start]
                rel = data.oMi[start.joint_id].inverse() * data.oMf[c.tip_frame]
                place_body(mech, q, c.start, data.oMf[c.end_frame] * rel.inverse())
                known.add(c.start)
            progress = True


def _seed_bodies_by_welds(mech: Mechanism, q: np.ndarray, known: set) -> None:
    """A mechanism that is not legs: place each floating body that a weld closure fixes to a placed
    frame there (outwards from the base), so that assembly starts near the closure."""
    model = mech.model
    floating = {b.joint_id: b.name for b in mech.bodies.values() if not b.is_base}
    data = pin.Data(model)

    def placed(frame):
        return all(floating[j] in known for j in model.supports[model.frames[frame].parentJoint] if j in floating)

    progress = True
    while progress:
        progress = False
        for cl in mech.closures:
            if cl.kind not in ("weld", "planar"):
                continue
            for here, there in ((cl.frame_a, cl.frame_b), (cl.frame_b, cl.frame_a)):
                body = floating.get(model.frames[there].parentJoint)
                if body is None or body in known or not placed(here):
                    continue
                pin.framesForwardKinematics(model, data, q)
                place_body(mech, q, body, data.oMf[here] * model.frames[there].placement.inverse())
                known.add(body)
                progress = True


def assemble(mech: Mechanism, pose: Pose | str, start: Configuration | None = None,
             reference: dict | None = None) -> Configuration:
    """Assemble the mechanism at ``pose`` (a :class:`Pose` or a pose name).

    Starts from ``start`` if given (e.g. a nearby configuration), from the pose's own joint
    seeds if it has any, and otherwise from the home configuration, following the straight
    path in pose space. ``reference`` overrides the EE reference points (EE-frame
    coordinates), e.g. to keep a reference point fixed on the body while perturbing.
    """
    if isinstance(pose, str):
        pose = named_pose(mech, pose)
    if by_joints(mech, pose):  # forward kinematics from the joint values
        if start is None:
            start = home_configuration(mech)
        return _forward(mech, pose, start.q, _joint_steps(mech, start.q, pose.joints), reference)
    if start is None and pose.joints:
        if reference is None:
            return assemble_from_seeds(mech, pose)
        q = seed_q(mech, pose)
        _check_reach(mech, pose, q, _complete_targets(mech, pose, q))
        return _solve(mech, pose, q, 1, reference)
    if start is None:
        start = home_configuration(mech)
    targets = _complete_targets(mech, pose, start.q)
    pose = Pose(targets, pose.name, pose.joints)
    _check_reach(mech, pose, start.q, targets)
    steps = _path_steps(start.ee, targets, mechanism_size(mech, start.q))
    return _solve(mech, pose, start.q, steps, reference, start.ee)


def _complete_targets(mech, pose: Pose, q) -> dict:
    missing = [n for n in mech.end_effectors if n not in pose.ee]
    if not missing:
        return dict(pose.ee)
    # an EE without a placement: forward kinematics of its chain from the seeds (serial arm)
    from_q = _ee_placements_from_q(mech, q)
    out = dict(pose.ee)
    for n in missing:
        if mech.body_of_ee(mech.end_effectors[n]) is not None:
            raise PoseError(mech.files, pose.label, f"gives no placement for end-effector '{n}'")
        out[n] = from_q[n]
    return out


def _solve(mech, pose: Pose, q0, steps, reference=None, start_ee=None) -> Configuration:
    closures = loop_closures(mech)
    unknown = unknown_velocities(mech)
    targets = _complete_targets(mech, pose, q0)
    q = q0.copy()
    if start_ee is None:
        q, res = gauss_newton(mech, q, targets, closures, unknown)
    else:
        q, res = _continuation(mech, q, start_ee, targets, closures, unknown, steps)
    return _finish(mech, pose, q, targets, closures, res, reference)


def _continuation(mech, q, start_ee, targets, closures, unknown, steps):
    s, res = 0.0, 0.0
    ds = 1.0 / steps
    while s < 1.0 - 1e-12:
        s_next = min(1.0, s + ds)
        q_next, res = gauss_newton(mech, q, _interpolate(start_ee, targets, s_next), closures, unknown)
        if res < POSITION_TOL:
            q, s = q_next, s_next
            ds = min(ds * 2, 1.0 / steps)
        elif ds > 1.0 / (steps * 64):
            ds /= 2
        else:
            return q_next, res
    return q, res


def also_open(others: list) -> str:
    """The other loops left open where the assembly stopped, largest first (at most three): which loop
    is named first depends on where the solve stops when several cannot close."""
    open_ = [(cl, e) for cl, e in others if np.abs(e[list(cl.rows)]).max() > POSITION_TOL]
    if not open_:
        return ""
    def size(cl, e) -> str:  # apart in position, and in rotation where the closure holds one
        turned = np.linalg.norm(e[3:]) if any(r >= 3 for r in cl.rows) else 0.0
        return f"{np.linalg.norm(e[:3]):.3g} m" + (f" and {turned:.3g} rad" if turned > ROTATION_TOL else "")
    shown = ", ".join(f"'{cl.name}' {size(cl, e)}" for cl, e in open_[:3])
    more = f" (and {len(open_) - 3} more loops)" if len(open_) > 3 else ""
    return f"; also open where the assembly stopped: {shown}{more}"


def _finish(mech, pose, q, targets, closures, res, reference) -> Configuration:
    model = mech.model
    data = pin.Data(model)
    set_end_effectors(mech, q, targets)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    errs = [checked_error(cl, e) for cl, e in zip(closures, closure_errors(mech, data, closures, targets))]
    pos = max((np.linalg.norm(e[:3]) for e in errs), default=0.0)
    rot = max((np.linalg.norm(e[3:]) for e in errs), default=0.0)
    enforced = max((np.abs(e[list(cl.rows)]).max() for cl, e in zip(closures, errs)), default=0.0)
    if enforced > POSITION_TOL or not np.isfinite(enforced):
        ranked = sorted(zip(closures, errs), key=lambda ce: -np.abs(ce[1][list(ce[0].rows)]).max())
        worst = ranked[0]
        raise PoseError(mech.files, pose.label, f"unreachable: loop '{worst[0].name}' cannot close: its frames"
                        f"{frames_text(mech, worst[0])} stay {np.linalg.norm(worst[1][:3]):.3g} m apart "
                        f"({residual_text(*worst)}){also_open(ranked[1:])}")
    if mech.couplings:
        g = np.abs(coupling_equations(mech, q)[0])
        if not g.max() <= POSITION_TOL:
            c = mech.couplings[int(np.nanargmax(g))]
            raise PoseError(mech.files, pose.label, f"unreachable: joint coupling '{c.name}' "
                            f"({c.joint} = poly({c.to})) cannot hold: off by {g.max():.3g}")
    if pos > POSITION_TOL or rot > ROTATION_TOL:
        cl, e = max(zip(closures, errs), key=lambda ce: np.abs(ce[1]).max())
        raise ModelError(mech.files, f"loop '{cl.name}'",
                         f"is planar but closes only in x, y, rz: out-of-plane error {np.abs(e).max():.3g} "
                         "(check that the chain and the end-effector lie in the same plane)")
    if mech.has_legs:  # the legs closed at their chain ends: the frames the file names must meet too
        _check_named_frames(mech, data, pose)
    q = _wrap_and_check_limits(mech, q, pose)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    ee = {n: targets[n].copy() for n in mech.end_effectors}
    if not mech.has_legs:  # an end-effector that is a link of the tree is where the links put it
        for n, e in mech.end_effectors.items():
            if e.link not in mech.bodies:
                ee[n] = data.oMf[model.getFrameId(e.link, pin.BODY)].copy()
    ref_local = {}
    for n, e in mech.end_effectors.items():
        if reference is not None and n in reference:
            ref_local[n] = np.asarray(reference[n], dtype=float)
        elif e.reference_world is not None:
            ref_local[n] = ee[n].actInv(np.asarray(e.reference_world, dtype=float))
        else:
            ref_local[n] = np.asarray(e.reference, dtype=float)
    return Configuration(q, ee, ref_local, float(pos), float(rot), pose.name, data)


def _check_named_frames(mech: Mechanism, data: pin.Data, pose: Pose) -> None:
    """Each loop's two frames, as Pinocchio places them at the assembled configuration (``data``), meet
    as the loop says: a check of the chains against the file, never a different mechanism."""
    named = named_closures(mech)
    for cl, e in zip(named, closure_errors(mech, data, named, {})):
        e = checked_error(cl, e)
        if np.abs(e[:3]).max() > 1e3 * POSITION_TOL or np.abs(e[3:]).max() > 1e3 * ROTATION_TOL:
            a, b = (mech.model.frames[f].name for f in (cl.tip, cl.to))
            raise ModelError(mech.files, f"loop '{cl.name}'", f"frames '{a}' and '{b}' are "
                             f"{np.linalg.norm(e[:3]):.3g} m and {np.linalg.norm(e[3:]):.3g} rad apart where the "
                             f"assembly closed the chain ({pose.label}): the chain does not end on the frames the "
                             "file names")

def _wrap_and_check_limits(mech, q, pose) -> np.ndarray:
    q = q.copy()
    chain_of = {j.name: c.name for c in mech.chains for j in c.joints}
    for j in solved_joints(mech):
        lo, hi = mech.limits(j.joint_id)
        v = q[j.idx_q]
        if j.kind == "revolute":
            rest = j.role.rest if (j.role.elastic and j.role.rest is not None) else 0.0
            v = wrap_angle(v, lo, hi, rest)
            q[j.idx_q] = v
        if v < lo - 1e-9 or v > hi + 1e-9:
            unit = "rad" if j.kind == "revolute" else "m"
            of = f" of chain '{chain_of[j.name]}'" if j.name in chain_of else ""
            raise PoseError(mech.files, pose.label,
                            f"unreachable: joint '{j.name}'{of} would be at {v:.6g} {unit}, "
                            f"outside its limits [{lo:.6g}, {hi:.6g}]")
    return q
