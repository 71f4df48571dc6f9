"""``exact``: the tangent stiffness of the elastic model, and the loaded equilibrium it is taken at.

    K = -dW/dx at the equilibrium of the elastic model (:mod:`.elastic`) with the end-effector(s)
    held at the pose, W the wrench on each end-effector from the mechanism and the weight of the
    end-effector itself, x its twist at its reference point (world axes), the reference point
    fixed on the body.

It is computed in closed form (:meth:`pm2e_pin.statics.newton.Equilibrium.stiffness`: the
equilibrium's Jacobian condensed on the end-effectors' twists) and mapped to the frames of
Eq. 6.26; the moment-arm term accounts for the body-fixed reference points. Being the derivative
of a conservative wrench field (springs, elastic structure, weights, a dead force), it obeys the
symmetry law K - K^T = [[ [m]x, 0 ], [0, 0]] per end-effector, m the moment of W about the
reference point: its translational and mixed blocks are symmetric (tests/statics/test_tangent.py).

With loads (:mod:`.loads`), the pose is held by the mechanism itself (:func:`loaded_equilibrium`):
the actuated joints take the torques that statics demands (servos holding their positions, their
set points moved), every other coordinate and the end-effectors settle, and K is taken there.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration, with_kinematics
from ..labelled import LabelledMatrix, LabelledVector, ee_axes
from ..model.mechanism import Mechanism
from .deformed import end_effector_placements
from .elastic import elastic_model, rest_array, rest_values, rigid_states
from .frames import frame_adjoint, frame_points, moment_arm_term
from .limits import limit_notes
from .loads import NO_LOADS, Loads
from .mobility import mobility
from .newton import Equilibrium, equilibrium
from .options import DEFAULT_OPTIONS, AnalysisOptions
from .result import StiffnessResult


def held_equilibrium(mech: Mechanism, cfg: Configuration, options: AnalysisOptions = DEFAULT_OPTIONS,
                     rest: dict | None = None, geometric: bool = True, strict: bool = True) -> Equilibrium:
    """The elastic equilibrium with the end-effectors held at ``cfg`` (every other coordinate and free
    body settles), from the rigid assembly, of the elastic model of ``options``
    (:class:`~pm2e_pin.statics.options.AnalysisOptions`) under its loads; loads on the end-effectors
    themselves act on the hold (``strict`` False: end-effectors with fewer freedoms may be held, for
    their compliance)."""
    em = elastic_model(mech, options)
    rest = rest_values(mech, cfg) if rest is None else rest
    return equilibrium(em, rigid_states(em, [cfg]), rest_array(em, [rest]), replace(options.loads, wrenches={}),
                       cfg.reference_local, geometric=geometric, strict=strict)


def elastic_stiffness(mech: Mechanism, cfg: Configuration, options: AnalysisOptions = DEFAULT_OPTIONS,
                      rest: dict | None = None, notes: tuple = ()) -> StiffnessResult:
    """``exact``: K of the elastic model at its equilibrium with the end-effectors held at ``cfg``,
    with ``options``' structural compliance, torsion rule, frame (Eq. 6.26) and loads
    (:class:`~pm2e_pin.statics.options.AnalysisOptions`).

    ``rest``: the joints' rest values (default: the model's; a loaded equilibrium passes the
    actuators' moved set points). Loads on the end-effectors themselves act on the hold, not on
    the mechanism, and add nothing to K at the body-fixed reference point.
    """
    return tangent_result(mech, held_equilibrium(mech, cfg, options, rest), cfg, options.frame, options.loads,
                          notes)


def state_configuration(mech: Mechanism, em, state, like: Configuration, n: int = 0, placements=None,
                        kinematics: bool = True) -> Configuration:
    """Pose ``n`` of a batch of elastic states as a :class:`Configuration` like ``like`` (its reference
    points and name): the joint values and the end-effectors' placements (``placements``: N x ees x
    4 x 4, if known), with its Pinocchio kinematics where ``kinematics``."""
    placements = end_effector_placements(em, state.take([n]))[0] if placements is None else placements[n]
    ee = {name: pin.SE3(M) for name, M in zip(em.ee_nodes, placements)}
    cfg = replace(like, q=state.q[n].copy(), ee=ee, data=None)
    return with_kinematics(mech, cfg) if kinematics else cfg


def equilibrium_configuration(mech: Mechanism, eq: Equilibrium, like: Configuration, n: int = 0) -> Configuration:
    """Pose ``n`` of a solved equilibrium as a :class:`Configuration` like ``like`` (with its kinematics)."""
    return state_configuration(mech, eq.model, eq.state, like, n, eq.placements())


def tangent_result(mech: Mechanism, eq: Equilibrium, like: Configuration, frame: str = "ee", loads: Loads = NO_LOADS,
                   notes: tuple = ()) -> StiffnessResult:
    """The result of :func:`elastic_stiffness` from a solved equilibrium with the end-effectors held:
    K_O = Y A^-1 B - Z condensed on them, mapped to ``frame`` (Eq. 6.26) with the moment-arm term of
    the body-fixed reference points."""
    em = eq.model
    interior = replace(loads, wrenches={}) if loads.wrenches else loads
    K0, K0_el = (K[0] for K in eq.stiffness())
    W0 = eq.wrenches()[0]  # the chains and the end-effectors' own weights
    W0_chains = W0 - _ee_weights(mech, eq, interior)
    cfg = equilibrium_configuration(mech, eq, like)
    frames = frame_points(mech, cfg, frame)
    Ad = frame_adjoint(mech, frames)
    K = Ad.T @ K0 @ Ad + moment_arm_term(mech, frames, W0)
    K_el = Ad.T @ K0_el @ Ad
    axes = ee_axes(mech.planar, len(mech.end_effectors))
    return StiffnessResult(LabelledMatrix(K, axes, axes), LabelledVector(Ad.T @ W0_chains, axes),
                           LabelledMatrix(K_el, axes, axes), LabelledMatrix(K - K_el, axes, axes), "exact", "ee",
                           cfg, {}, em.structural, em.torsion, frame, eq.joint_torques()[0],
                           loads if loads else None, notes + limit_notes(mech, eq), eq)


def _ee_weights(mech: Mechanism, eq: Equilibrium, loads: Loads) -> np.ndarray:
    """The end-effectors' own weights at the origin, batched like :meth:`Equilibrium.wrenches`."""
    em = eq.model
    rows = list(em.rows)
    out = []
    for e, name in enumerate(em.ee_nodes):
        body = mech.bodies.get(mech.end_effectors[name].link)
        w = np.zeros(6)
        if loads.gravity is not None and body is not None and not body.is_base:
            inertia = mech.model.inertias[body.joint_id]
            if inertia.mass > 0:
                M = eq.placements()[0, e]
                c = M[:3, :3] @ inertia.lever + M[:3, 3]
                f = inertia.mass * np.asarray(loads.gravity, dtype=float)
                w = np.concatenate((np.cross(c, f), f))
        out.append(w[rows])
    return np.concatenate(out)


# ----------------------------------------------------------------------------- holding a load


def actuated_joints(mech: Mechanism) -> frozenset:
    """The names of the actuated joints."""
    return frozenset(j.name for j in mech.joints if j.role is not None and j.role.role == "actuated")


def loaded_equilibrium(mech: Mechanism, cfg: Configuration, options: AnalysisOptions) -> tuple[Equilibrium, dict]:
    """The mechanism holding ``options``' loads at ``cfg`` (the elastic model of its structural
    compliance and torsion rule, :class:`~pm2e_pin.statics.options.AnalysisOptions`): the actuated
    joints kept at their values (servos holding position), every other coordinate, the free bodies
    and the end-effectors settling (the equilibrium equations of :mod:`.equilibrium` with the servo
    coordinates' balances replaced by dy = 0; their torques are then tau = -t_k . Lambda_k, Eq. 2.10).

    Returns the equilibrium and the rest values that make it an equilibrium of the springs (the
    actuators' set points moved by their torque over their stiffness). A mechanism without an
    actuated joint cannot hold an arbitrary load at a pose: :class:`StiffnessError`.
    """
    em, loads = elastic_model(mech, options), options.loads
    held = actuated_joints(mech)
    pose = cfg.label
    if not held:
        raise StiffnessError(mech.files, "loads", f"the mechanism has no actuated joint, so it cannot hold the load "
                             f"at {pose} (no equilibrium there); `pm2e deflect` finds where the load takes it")
    rest = rest_values(mech, cfg)
    try:
        eq = equilibrium(em, rigid_states(em, [cfg]), rest_array(em, [rest]), loads, cfg.reference_local,
                         free_ees=True, held=held, what=f"holding the load at {pose}")
    except StiffnessError as exc:
        raise StiffnessError(mech.files, "loads", f"the actuated joints cannot hold the load at {pose}: {exc.problem} "
                             "(a direction no actuator or structure resists, or constraint wrenches that are "
                             "statically indeterminate without structural compliance)") from None
    torques = eq.joint_torques()[0]
    moved = dict(rest)
    for j in mech.joints:
        if j.name in held:
            servo = torques[j.name] - loads.torques.get(j.name, 0.0)  # the given torque does its part
            moved[j.name] = float(eq.state.q[0, j.idx_q]) + servo / j.role.stiffness
    return eq, moved


def holding_notes(mech: Mechanism, cfg: Configuration, eq: Equilibrium, loading: str = "exact") -> tuple:
    """Who decided the actuators' torques (the elastic model, where statics alone cannot: redundant
    actuation, overconstrained legs) and what holding the load did to the pose: how far each
    end-effector's reference point settled (the structure deflecting, passive joints giving way),
    and where K is taken (``exact``: there; ``thesis``, ``none``: at the pose, their rigid legs)."""
    notes = []
    mob = mobility(mech, cfg)
    actuated = len(actuated_joints(mech))
    if actuated > mob.dof:
        notes.append(f"redundant actuation ({actuated} actuated joints for {mob.dof} degree{'s' * (mob.dof != 1)} of "
                     "freedom): statics alone leaves the actuators' torques indeterminate; the elastic model decides "
                     "them by compatibility (the servo, joint and structural stiffnesses)")
    if mob.overconstrained:
        notes.append(f"overconstrained legs ({mob.redundant} redundant constraints): the wrenches in the constrained "
                     "directions are statically indeterminate; the elastic model decides them by compatibility")
    settled = equilibrium_configuration(mech, eq, cfg)
    for name in mech.end_effectors:
        d = float(np.linalg.norm(settled.reference_point(name) - cfg.reference_point(name)))
        if d > 1e-12:
            where = ("K is taken there" if loading == "exact" else f"{loading} keeps the pose's geometry (its rigid "
                     "legs) with the wrenches of that equilibrium")
            notes.append(f"holding the load, {name} settled {d:.3g} m from the pose in the elastic model; {where}")
    return tuple(notes)
