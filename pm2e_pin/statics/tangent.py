"""``exact``: the tangent stiffness of the elastic model, and the loaded equilibrium it is taken at.

    K = -dW/dx at the equilibrium of the elastic model (:mod:`.elastic`) with the end-effector(s)
    held at the pose, W the wrench on each end-effector from the mechanism and the weight of the
    end-effector itself, x its twist at its reference point (world axes), the reference point
    fixed on the body.

It is computed in closed form (:func:`pm2e_pin.statics.equilibrium.origin_stiffnesses`: the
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

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import mobility
from ..labelled import LabelledMatrix, LabelledVector
from ..model.graph import mechanism_graph
from ..model.mechanism import Mechanism
from .elastic import body_weight, elastic_layout, rigid_state
from .equilibrium import (
    Solution,
    System,
    end_effector_blocks,
    origin_stiffnesses,
    origin_wrench,
    rest_values,
    solve,
    system,
)
from .frames import check_frame, frame_adjoint, frame_points, moment_arm_term
from .loads import NO_LOADS, Loads
from .pm2e_jacobian import pm2e_axes
from .result import StiffnessResult


def elastic_stiffness(mech: Mechanism, cfg: Configuration, structural: bool = True, torsion: str | None = None,
                      frame: str = "ee", loads: Loads = NO_LOADS, rest: dict | None = None,
                      notes: tuple = ()) -> StiffnessResult:
    """``exact``: K of the elastic model at its equilibrium with the end-effectors held at ``cfg``.

    ``rest``: the joints' rest values (default: the model's; a loaded equilibrium passes the
    actuators' moved set points). Loads on the end-effectors themselves act on the hold, not on
    the mechanism, and add nothing to K at the body-fixed reference point.
    """
    check_frame(frame)
    layout = elastic_layout(mech, structural, torsion)
    sys = system(layout)
    rest = rest_values(mech, cfg) if rest is None else rest
    sol = solve(sys, rigid_state(layout, cfg), rest, replace(loads, wrenches={}))
    return tangent_result(mech, sys, sol, frame, loads, notes)


def tangent_result(mech: Mechanism, sys: System, sol: Solution, frame: str = "ee", loads: Loads = NO_LOADS,
                   notes: tuple = ()) -> StiffnessResult:
    """The result of :func:`elastic_stiffness` from a solved equilibrium with the end-effectors
    held (``sys``): K_O = Y A^-1 B - Z condensed on them, mapped to ``frame`` (Eq. 6.26) with the
    moment-arm term of the body-fixed reference points."""
    layout = sys.layout
    interior = replace(loads, wrenches={}) if loads.wrenches else loads
    state, ev = sol.state, sol.evaluation
    K0, K0_el = origin_stiffnesses(sys, ev)
    W0 = origin_wrench(sys, ev)  # the chains and the end-effectors' own weights
    W0_chains = W0 - _ee_weights(sys, ev, interior)
    frames = frame_points(mech, state.cfg, frame)
    Ad = frame_adjoint(mech, frames)
    K = Ad.T @ K0 @ Ad + moment_arm_term(mech, frames, W0)
    K_el = Ad.T @ K0_el @ Ad
    axes = pm2e_axes(mech, mechanism_graph(mech))
    return StiffnessResult(LabelledMatrix(K, axes, axes), LabelledVector(Ad.T @ W0_chains, axes),
                           LabelledMatrix(K_el, axes, axes), LabelledMatrix(K - K_el, axes, axes), "exact", "ee",
                           replace(state.cfg, data=ev.data),  # its rigid kinematics at the state (as with_kinematics)
                           {}, layout.structural, layout.torsion, frame,
                           coordinate_torques(sys, ev), loads if loads else None, notes, state)


def _ee_weights(sys: System, ev, loads: Loads) -> np.ndarray:
    """The end-effectors' own weights at the origin, stacked like :func:`origin_wrench` (from the
    evaluation's kinematics)."""
    rows = list(sys.layout.rows)
    out = []
    for b in end_effector_blocks(sys):
        w = body_weight(sys.layout.mech, ev.data, sys.bodies[b], loads.gravity)
        out.append(np.zeros(len(rows)) if w is None else w[0][rows])
    return np.concatenate(out)


def coordinate_torques(sys: System, ev) -> dict:
    """Every real joint's torque at the state (N m or N): what acts on it besides the chain's wrench,
    i.e. Lambda_k . t_k (tau = J^T W of Eq. 2.10 with the weights downstream of k taken off), which a
    held joint's actuator supplies."""
    st = sys.stacking
    k = st.joint_coordinates
    return dict(zip(st.joint_coordinate, np.einsum("ik,ik->k", ev.Lam[:, k], ev.kin.twists[:, k]).tolist()))


# ----------------------------------------------------------------------------- holding a load


def actuated_coordinates(layout) -> frozenset:
    """(chain, coordinate) of every actuated joint of an :class:`~.elastic.ElasticLayout`."""
    return frozenset((cl.chain.name, k) for cl in layout.chains
                     for k, j in zip(cl.joint_coordinate, cl.chain.joints) if j.role.role == "actuated")


def loaded_equilibrium(mech: Mechanism, cfg: Configuration, loads: Loads, structural: bool = True,
                       torsion: str | None = None) -> tuple[Solution, dict, System]:
    """The mechanism holding ``loads`` at ``cfg``: the actuated joints kept at their values (servos
    holding position), every other coordinate, the free bodies and the end-effectors settling
    (the equilibrium equations of :mod:`.equilibrium` with the servo coordinates' balances
    replaced by dy = 0; their torques are then tau = Lambda_k . t_k, Eq. 2.10).

    Returns the solution, the rest values that make it an equilibrium of the springs (the
    actuators' set points moved by their torque over their stiffness) and the system. A mechanism
    without an actuated joint cannot hold an arbitrary load at a pose: :class:`StiffnessError`.
    """
    layout = elastic_layout(mech, structural, torsion)
    held = actuated_coordinates(layout)
    pose = cfg.label
    if not held:
        raise StiffnessError(mech.files, "loads", f"the mechanism has no actuated joint, so it cannot hold the load "
                             f"at {pose} (no equilibrium there); `pm2e deflect` finds where the load takes it")
    sys = system(layout, free_ees=True, held=held)
    rest = rest_values(mech, cfg)
    try:
        sol = solve(sys, rigid_state(layout, cfg), rest, loads, what=f"holding the load at {pose}")
    except StiffnessError as exc:
        raise StiffnessError(mech.files, "loads", f"the actuated joints cannot hold the load at {pose}: {exc.problem} "
                             "(a direction no actuator or structure resists, or constraint wrenches that are "
                             "statically indeterminate without structural compliance)") from None
    torques = coordinate_torques(sys, sol.evaluation)
    moved = dict(rest)
    for cl in layout.chains:
        for k, j in zip(cl.joint_coordinate, cl.chain.joints):
            if (cl.chain.name, k) in held:
                servo = torques[j.name] - loads.torques.get(j.name, 0.0)  # the given torque does its part
                moved[j.name] = float(sol.state.cfg.q[j.idx_q]) + servo / j.role.stiffness
    return sol, moved, sys


def holding_notes(mech: Mechanism, cfg: Configuration, sol: Solution, loading: str = "exact") -> tuple:
    """Who decided the actuators' torques (the elastic model, where statics alone cannot: redundant
    actuation, overconstrained legs) and what holding the load did to the pose: how far each
    end-effector's reference point settled (the structure deflecting, passive joints giving way),
    and where K is taken (``exact``: there; ``thesis``, ``none``: at the pose, their rigid legs)."""
    notes = []
    mob = mobility(mech, cfg)
    actuated = sum(1 for c in mech.chains for j in c.joints if j.role.role == "actuated")
    if actuated > mob.dof:
        notes.append(f"redundant actuation ({actuated} actuated joints for {mob.dof} degree{'s' * (mob.dof != 1)} of "
                     "freedom): statics alone leaves the actuators' torques indeterminate; the elastic model decides "
                     "them by compatibility (the servo, joint and structural stiffnesses)")
    if mob.overconstrained:
        notes.append(f"overconstrained legs ({mob.redundant} redundant constraints): the wrenches in the constrained "
                     "directions are statically indeterminate; the elastic model decides them by compatibility")
    for name in mech.end_effectors:
        d = float(np.linalg.norm(sol.state.cfg.reference_point(name) - cfg.reference_point(name)))
        if d > 1e-12:
            where = ("K is taken there" if loading == "exact" else f"{loading} keeps the pose's geometry (its rigid "
                     "legs) with the wrenches of that equilibrium")
            notes.append(f"holding the load, {name} settled {d:.3g} m from the pose in the elastic model; {where}")
    return tuple(notes)
