"""Compliance where stiffness is infinite: C = dx/dw of the end-effectors, from the elastic model.

An end-effector with fewer freedoms than the analysis space (a point of a Delta, the foot of a
leg whose rotation is tied to its translation, the pad of a gripper driven through one motor) has
no finite K, but a finite compliance C: the twists its reference point takes (world axes, rad and
m) per wrench added on it there (N m and N). C is taken at the elastic model's equilibrium with the
end-effectors free, each held by the wrench that keeps it at the pose (so that a preloaded mechanism
stays where it is, as a dead load at the reference point, which is K's convention): where K is
finite, C = K^-1 (tests/statics/test_compliance.py); its rank is the end-effectors' mobility. A
configuration posed by joint values (``--joints``: a gripper's motors) has nothing holding its
end-effectors: the springs settle, the posed joints' servos at those values, and C is taken there.

``exact`` takes the load terms into account (the preload turning the twists, the weights, the dead
loads), ``none`` its elastic part only. K on the freedoms is C's inverse on its range: with F an
orthonormal basis of the freedoms' twists (lengths scaled by the mechanism's size, so that rotations
and translations compare), the stiffness of the coordinates s of dx = F s.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration, attached, detached
from ..labelled import LabelledMatrix, ee_axes
from ..model.mechanism import Mechanism
from .deflection import length_scaling
from .elastic import elastic_model, rest_array, rest_values, rigid_states
from .large_deflection import holding_wrenches
from .limits import limit_notes
from .newton import equilibrium
from .options import AnalysisOptions
from .tangent import equilibrium_configuration, held_equilibrium

RANK_TOL = 1e-9  # an eigenvalue of C (unit-scaled) below this, relative to the largest, is no freedom


@dataclass(frozen=True)
class ComplianceResult:
    """C and what it was computed from, labelled like K (``rx ... z``, several end-effectors ``e1.``)."""

    C: LabelledMatrix  # twist per wrench at the reference points, world axes (rad/N m, m/N, ...)
    freedoms: LabelledMatrix  # columns: an orthonormal basis (scaled lengths) of the freedoms' twists
    K_freedoms: LabelledMatrix  # the stiffness of the freedoms' coordinates s (dx = F s): (F^T C^+ F)
    loading: str
    configuration: Configuration  # where C is taken: the settled equilibrium
    notes: tuple = ()
    settled: float = 0.0  # m: how far the end-effectors settled from the posed configuration (0: C at the pose)

    def __post_init__(self):  # a result keeps no per-pose Pinocchio Data (with_kinematics gives it again)
        object.__setattr__(self, "configuration", detached(self.configuration))

    @property
    def rank(self) -> int:
        return self.freedoms.values.shape[1]


def compliance(mech: Mechanism, cfg: Configuration, options: AnalysisOptions, rest: dict | None = None,
               notes: tuple = ()) -> ComplianceResult:
    """C of the end-effectors at ``cfg`` (see the module docstring) with ``options``
    (:class:`~pm2e_pin.statics.options.AnalysisOptions`): its loading ``exact`` or ``none``, the
    elastic model of its structural compliance and torsion rule, its loads."""
    loading, loads = options.loading, options.loads
    if loading not in ("exact", "none"):
        raise StiffnessError(None, "--compliance", f"is taken with loading exact or none, not {loading}")
    cfg = attached(mech, cfg)
    em = elastic_model(mech, options)
    settles = bool(cfg.posed_joints)  # posed by its joints: nothing holds the end-effectors, the mechanism settles
    if settles:  # the posed joints' servos have their set points at the posed values
        rest = dict(rest or rest_values(mech, cfg))
        rest.update({n: cfg.joint_value(mech, n) for n in cfg.posed_joints if n in rest})
        start, rest_y, dead = rigid_states(em, [cfg]), rest_array(em, [rest]), loads
    else:  # held where the pose puts them (with fewer freedoms too: the wrench along them)
        held = held_equilibrium(mech, cfg, options, rest, strict=False)
        hold = holding_wrenches(mech, held, cfg)  # what keeps each end-effector at the pose
        dead = replace(loads, wrenches={n: hold[n] + np.asarray(loads.wrenches.get(n, np.zeros(6)), dtype=float)
                                        for n in mech.end_effectors})
        start, rest_y = held.state, held.rest
    free = equilibrium(em, start, rest_y, dead, cfg.reference_local, free_ees=True,
                       what="the equilibrium with the end-effectors free")
    C = free.compliance(load_terms=loading == "exact")[0]
    notes = notes + limit_notes(mech, free)
    if free.idle:
        notes = notes + (f"held, as they turn freely without moving an end-effector: {', '.join(free.idle)}",)
    at = equilibrium_configuration(mech, free, cfg)
    if check_bounded(mech, em, C, at, loading):
        notes = notes + ("the equilibrium is unstable under the wrench that holds the end-effectors (C has a negative "
                         "eigenvalue)",)
    moved = max(float(np.linalg.norm(at.reference_point(n) - cfg.reference_point(n))) for n in mech.end_effectors)
    if moved > 1e-9 and settles:
        notes = notes + (f"posed by its joints ({', '.join(cfg.posed_joints)}) with the end-effectors free: the "
                         f"springs settled the end-effectors {moved:.3g} m; C is taken there",)
    elif moved > 1e-9:
        notes = notes + (f"with the end-effectors free the equilibrium settled {moved:.3g} m from the pose (the "
                         "holding wrench cannot hold it in the directions the closures leave statically "
                         "indeterminate); C is taken there",)
    return replace(labelled_compliance(mech, C, loading, at, notes), settled=moved if moved > 1e-9 else 0.0)


#: a compliance this many times the softest spring's (lengths scaled) is a motion nothing resists
UNBOUNDED = 1e12


def check_bounded(mech: Mechanism, em, C: np.ndarray, cfg: Configuration, loading: str) -> bool:
    """:class:`StiffnessError` where C is not finite or not bounded: an eigenvalue of its symmetric part
    (lengths scaled by the mechanism's size) UNBOUNDED times the compliance of the softest joint or
    element: a motion nothing resists (the springs' lines meeting at a point, without the load
    terms). A negative eigenvalue is an unstable equilibrium under the dead load (said in a note)."""
    axes = ee_axes(mech.planar, len(mech.end_effectors))
    Si = np.linalg.inv(length_scaling(mech, axes, cfg.q))
    Cs = Si @ C @ Si
    w = np.linalg.eigvalsh((Cs + Cs.T) / 2) if np.isfinite(Cs).all() else np.array([np.inf])
    L = float(length_scaling(mech, axes, cfg.q).max())
    springs = [s for s in np.diag(em.stiffness) if s > 0] or [1.0]
    softest = min(springs) * min(1.0, L * L)  # N m/rad, or N/m x L^2
    if not np.isfinite(w).all() or np.abs(w).max() * softest > UNBOUNDED:
        raise StiffnessError(mech.files, cfg.label, f"the compliance ({loading}) is not bounded: a motion of the "
                             "end-effectors that nothing resists" + (" without the load terms (try loading exact)"
                                                                     if loading == "none" else ""))
    return bool(w.min() < -1e-9 * np.abs(w).max())


def labelled_compliance(mech: Mechanism, C: np.ndarray, loading: str, cfg: Configuration,
                        notes: tuple = ()) -> ComplianceResult:
    """C labelled, its freedoms and K on them (see the module docstring)."""
    axes = ee_axes(mech.planar, len(mech.end_effectors))
    S = length_scaling(mech, axes, cfg.q)  # x = S x_s, w_s = S w: translations in the mechanism's size L, forces x L
    Si = np.linalg.inv(S)
    Cs = Si @ C @ Si  # x_s = C_s w_s, all in rad and N m
    sym = (Cs + Cs.T) / 2
    w, V = np.linalg.eigh(sym)
    keep = w > RANK_TOL * max(float(w.max(initial=0.0)), 0.0)
    F = S @ V[:, keep]  # the freedoms' twists, physical units (rad, m)
    K_f = np.linalg.inv(V[:, keep].T @ Cs @ V[:, keep]) if keep.any() else np.zeros((0, 0))
    names = tuple(f"s{i + 1}" for i in range(int(keep.sum())))
    return ComplianceResult(LabelledMatrix(C, axes, axes, "compliance"), LabelledMatrix(F, axes, names),
                            LabelledMatrix(K_f, names, names), loading, cfg, notes)


