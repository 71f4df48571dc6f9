"""Cartesian stiffness of a parallel (or serial) manipulator with one end-effector, Eq. 2.43.

    K = (-dJ_e^-T/dq tau_e) J^-1 + J_e^-T K_qe J_e^-1                        (Eq. 2.43)

Summed over the chains: the elastic part J_e,i^-T K_qe,i J_e,i^-1 (:mod:`.joint_space`) and the
loading part J_i^-T G_i J_i^-1 (:mod:`.loading`), at the end-effector reference point, or mapped
to another frame (the measurement frame, the world origin) by the congruence of Eq. 6.26
(:mod:`.frames`), as for a PM2E.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import chain_screws
from ..labelled import LabelledMatrix, LabelledVector
from ..model.mechanism import Mechanism
from .frames import check_frame, frame_adjoint, frame_points, moment_arm_term, twist_map
from .joint_space import chain_torques, elastic_joint_stiffness
from .loading import EXACT, THESIS, THESIS_BASE_ARM, chain_loading_term, check_options


@dataclass(frozen=True)
class StiffnessResult:
    """K and what it was computed from. ``K = loading_part + elastic_part``."""

    K: LabelledMatrix
    wrench: LabelledVector  # net wrench the chains apply on the EE, J_e^-T tau_e (Eq. 2.20)
    elastic_part: LabelledMatrix  # J_e^-T K_qe J_e^-1 (Eq. 2.59)
    loading_part: LabelledMatrix  # the Jacobian-derivative term
    loading: str
    moment_arm: str
    configuration: Configuration
    chain_wrenches: dict  # chain name -> LabelledVector
    structural: bool = True
    torsion: str | None = None
    frame: str = "ee"  # the frame K and the wrenches are in (frames.py)

    @property
    def axes(self) -> tuple[str, ...]:
        return self.K.rows


def pm_stiffness(mech: Mechanism, cfg: Configuration, loading: str = "thesis", moment_arm: str = "ee",
                 structural: bool = True, torsion: str | None = None, frame: str = "ee") -> StiffnessResult:
    """Cartesian stiffness matrix K of a parallel (or serial) manipulator at ``cfg`` (Eq. 2.43).

    Twists and wrenches are at the end-effector reference point, world axes (``frame="ee"``),
    or in the measurement frame (``measurement``) or at the point coinciding with the world
    origin (``world``), mapped as for a PM2E (Eq. 6.26, :func:`in_frame`). ``structural``
    selects the structural compliance of links and flexures (Eqs. 2.36-2.39; off: Eq. 3.18);
    ``torsion`` (``polar`` or ``saint-venant``) overrides the beams' torsion rule. Returns K,
    the net wrench of the chains and the two terms of Eq. 2.43, all labelled.
    """
    check_options(loading, moment_arm, torsion)
    check_frame(frame)
    mech.check_parallel()
    ee = mech.end_effector.name
    rule = {"thesis": THESIS_BASE_ARM if moment_arm == "base" else THESIS, "exact": EXACT}.get(loading)
    n = mech.dim
    elastic, load, wrench = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    chain_wrenches = {}
    for chain in mech.chains:
        screws = chain_screws(mech, cfg, chain, ee)
        tau = chain_torques(cfg, screws)
        Je = screws.elastic_inverse_jacobian
        elastic += Je.T @ elastic_joint_stiffness(mech, cfg, screws, structural, torsion) @ Je  # Eq. 2.59
        W = screws.inverse_jacobian.T @ tau  # Eq. 2.12 (= J_e,i^-T tau_e,i, Eq. 2.15)
        wrench += W
        chain_wrenches[chain.name] = LabelledVector(W, mech.axes)
        if rule is not None:
            load += chain_loading_term(mech, cfg, screws, tau, rule)
    axes = mech.axes
    result = StiffnessResult(
        K=LabelledMatrix(load + elastic, axes, axes),
        wrench=LabelledVector(wrench, axes),
        elastic_part=LabelledMatrix(elastic, axes, axes),
        loading_part=LabelledMatrix(load, axes, axes),
        loading=loading, moment_arm=moment_arm, configuration=cfg, chain_wrenches=chain_wrenches,
        structural=structural, torsion=torsion)
    return result if frame == "ee" else in_frame(mech, result, frame)


def in_frame(mech: Mechanism, result: StiffnessResult, frame: str) -> StiffnessResult:
    """``result`` (at the reference point, world axes) in ``frame``: K_F = X^T K X and W_F = X^T W
    with X the map of twists in the frame to twists at the reference point (Eq. 6.26). The
    ``exact`` loading term's reference point moves with the end-effector, so its moment-arm
    term (:func:`~pm2e_pin.statics.frames.moment_arm_term`) is taken off at the reference point
    and put back at the frame's point, as the PM2E analysis does."""
    cfg = result.configuration
    ee = frame_points(mech, cfg, "ee")
    to = frame_points(mech, cfg, frame)
    X = twist_map(mech, to, ee)
    W_origin = np.linalg.solve(frame_adjoint(mech, ee).T, result.wrench.values)
    load = result.loading_part.values
    if result.loading == "exact":
        load = X.T @ (load - moment_arm_term(mech, ee, W_origin)) @ X + moment_arm_term(mech, to, W_origin)
    else:
        load = X.T @ load @ X
    elastic = X.T @ result.elastic_part.values @ X
    axes = mech.axes
    return replace(result, K=LabelledMatrix(load + elastic, axes, axes),
                   wrench=LabelledVector(X.T @ result.wrench.values, axes),
                   elastic_part=LabelledMatrix(elastic, axes, axes), loading_part=LabelledMatrix(load, axes, axes),
                   chain_wrenches={n: LabelledVector(X.T @ w.values, axes) for n, w in result.chain_wrenches.items()},
                   frame=frame)


def pm_net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The net wrench the chains apply on the end-effector at its reference point (Eq. 2.20)."""
    ee = mech.end_effector.name
    total = np.zeros(mech.dim)
    for chain in mech.chains:
        screws = chain_screws(mech, cfg, chain, ee)
        total += screws.inverse_jacobian.T @ chain_torques(cfg, screws)
    return LabelledVector(total, mech.axes)
