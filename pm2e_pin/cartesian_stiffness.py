"""Cartesian stiffness of a parallel manipulator, Eq. 2.43, with its loading variants.

    K = (-dJ_e^-T/dq tau_e) J^-1 + J_e^-T K_qe J_e^-1                        (Eq. 2.43)

The first term (the Jacobian-derivative or loading term) is summed per chain. With W_i =
J_i^-T tau_i the wrench chain i applies and T_i its twist matrix at the reference point,
dW_i/dq_k = -J_i^-T (dT_i/dq_k)^T W_i, so the chain's loading term is J_i^-T G_i J_i^-1
with G_i[j, k] = W_i . dt_j/dq_k. How dT_i/dq_k is formed is the ``loading`` choice:

``thesis``
    The thesis's rule (DESIGN.md, THESIS-NOTES.md): the twists are differentiated at the
    chain's attachment point A_i on the end-effector (the chain's last frame) and shifted to
    the reference point with the vector a_i held constant. This reproduces the published
    matrices (Eqs. 3.28, 3.29, 3.30, 4.32, 4.34).
``exact``
    The consistent derivative: the reference point is fixed on the end-effector body and
    moves with it. This is what central finite differences of the assembled equilibrium
    wrench give (:mod:`pm2e_pin.finite_difference`).
``none``
    No loading term, Eq. 2.59.

``moment_arm="base"`` (with ``thesis``) differentiates at the chain's base point B_i (its
first joint, fixed in space) instead of A_i: the spring's moment arm b_i of Griffis and
Duffy, the inconsistent model of Sect. 4.2.3 that gives the asymmetric Eqs. 4.33 / 4.35.
The two K differ only in the rotational block, by sum_i [(F_i . a_i) I - a_i F_i^T].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .assembly import Configuration
from .errors import StiffnessError
from .jacobians import ChainScrews, chain_screws
from .labelled import LabelledMatrix, LabelledVector
from .mechanism import Mechanism
from .model_format import TORSION_RULES
from .structural import chain_compliance, chain_items, deformation_shares, element_compliances
from .screws import brackets, cross, serial_loading_form, serial_twist_derivatives, skew, twists_at
from .topology import Chain

LOADINGS = ("thesis", "exact", "none")
MOMENT_ARMS = ("ee", "base")


# ----------------------------------------------------------------------------- joint space


def joint_torques(cfg: Configuration, chain: Chain) -> np.ndarray:
    """tau_i of the chain's real joints: tau = -k (q - q0) for springs, 0 for zero stiffness.

    Eq. 2.27 for linear springs, with the sign of Eqs. 4.2, 5.66, 6.15 (THESIS-NOTES.md: Eq.
    3.8 prints the opposite sign, with which no published loaded matrix comes out). A joint
    whose rest value is not given holds its current position (tau = 0).
    """
    tau = np.zeros(chain.connectivity)
    for k, j in enumerate(chain.joints):
        if j.role.elastic and j.role.rest is not None:
            tau[k] = -j.role.stiffness * (cfg.q[j.idx_q] - j.role.rest)
    return tau


def chain_torques(cfg: Configuration, screws: ChainScrews) -> np.ndarray:
    """tau_i of all the chain's joint coordinates, real then virtual (Eq. 2.14).

    The virtual joints carry no torque: tau_c = 0, the thesis's assumption that the legs are
    not loaded in their constrained directions (Sect. 2.3). The constraint wrenches of an
    overconstrained mechanism are statically indeterminate; the loading term ignores them.
    """
    tau = np.zeros(len(screws.rows))
    tau[:screws.connectivity] = joint_torques(cfg, screws.chain)
    return tau


def kinematic_compliance(screws: ChainScrews) -> np.ndarray:
    """K_qe,k,i^-1: 1/k of the elastic real joints, 0 for the virtual (locked) joints (Eq. 2.58)."""
    real = [1.0 / j.role.stiffness for j in screws.chain.joints if j.role.elastic]
    return np.diag(real + [0.0] * (len(screws.rows) - screws.connectivity))


def elastic_joint_stiffness(mech: Mechanism, cfg: Configuration, screws: ChainScrews, structural: bool = True,
                            torsion: str | None = None) -> np.ndarray:
    """K_qe,i: the chain's stiffness in elastic joint space.

    ``structural=False``: the joint stiffnesses, and zero in the virtual joints (Eq. 3.18:
    the constrained directions carry nothing). ``structural=True``: the inverse of the
    kinematic compliance plus the chain's structural compliance mapped to elastic joint space,
    K_qe,i^-1 = K_qe,k,i^-1 + J_e,i^-1 C_s,i J_e,i^-T (Eqs. 2.36-2.39), inverted numerically.
    """
    chain = screws.chain
    n_virtual = len(screws.rows) - screws.connectivity
    elements = mech.elements_of(chain) if structural else ()
    if not elements:
        if n_virtual and structural:
            raise StiffnessError(mech.files, f"chain '{chain.name}'",
                                 f"has {n_virtual} constrained direction(s) but no structural compliance "
                                 "(<pm2e:beam>, <pm2e:cross_flexure>, <pm2e:compliance>): its stiffness there "
                                 "is infinite; add the elements, or analyse without structural compliance "
                                 "(zero stiffness in the constrained directions, Eq. 3.18)")
        return np.diag([j.role.stiffness for j in chain.joints if j.role.elastic] + [0.0] * n_virtual)
    rows = list(screws.rows)
    Cs = chain_compliance(mech.model, cfg.data, elements, screws.reference, torsion)[np.ix_(rows, rows)]
    Je = screws.elastic_inverse_jacobian
    Cq = kinematic_compliance(screws) + Je @ Cs @ Je.T  # Eq. 2.39
    try:
        return np.linalg.inv(Cq)
    except np.linalg.LinAlgError:
        raise StiffnessError(mech.files, f"chain '{chain.name}'", "its compliance in elastic joint space is "
                             "singular: some constrained direction has no structural compliance") from None


# ----------------------------------------------------------------------------- loading term


@dataclass(frozen=True)
class DerivativeRule:
    """How the loading term differentiates a chain's twists (see the module docstring).

    ``anchor``: the point at which the twists are differentiated before they are shifted to
    the reference point by a constant vector: ``reference`` (the reference point, fixed on the
    end-effector), ``attachment`` (the chain's last frame, the thesis's a_i) or ``fixed`` (a
    point fixed in space). ``restriction``: ``constant`` holds the twists of restriction
    constant (as Eqs. 2.53-2.55 are); ``follow`` differentiates them as they are defined: twists
    given in the model file turn with the chain's last link (locked joints after its last real
    joint), those of the default rule stay the orthogonal complement of the twists of permission.
    """

    anchor: str
    restriction: str


THESIS = DerivativeRule("attachment", "constant")
THESIS_BASE_ARM = DerivativeRule("fixed", "constant")  # Sect. 4.2.3: the moment arm from the base point b_i
EXACT = DerivativeRule("reference", "follow")
SPATIAL = DerivativeRule("fixed", "follow")  # world-origin twists: the exact derivative in spatial form


def anchor_rates(screws: ChainScrews, rule: DerivativeRule, cfg: Configuration) -> np.ndarray:
    """Velocity of the rule's anchor point due to each real joint (3 x C)."""
    if rule.anchor == "fixed":
        return np.zeros((3, screws.connectivity))
    point = screws.reference if rule.anchor == "reference" else cfg.data.oMf[screws.chain.tip_frame].translation
    return twists_at(screws.spatial, point)[3:]


def twist_derivatives(S: np.ndarray, Tc: np.ndarray, rows: list, r: np.ndarray, dP: np.ndarray,
                      restriction: str) -> np.ndarray:
    """``dT[:, j, k]``: derivative of column j of a chain's twist matrix at point r (analysis rows)
    with respect to its real joint k (dim x n x C).

    S: world-origin twists of the real joints in chain order (6 x C); Tc: the twists of
    restriction at r (dim x (n - C)); dP: anchor rates (3 x C). Real twists:
    d t_j / d q_k = X(r) [S_k, S_j] (k before j) + [0; w_j x dP_k]. Twists of restriction by
    ``restriction``: ``constant`` (zero), ``turning`` (fixed on the chain's last link:
    X(r) [S_k, t_c] + [0; w_c x dP_k]) or ``complement`` (the orthogonal complement of the twists
    of permission, turned as little as possible: dTc = -Tp (Tp^T Tp)^-1 dTp^T Tc).
    """
    dTp = _with_anchor_motion(twists_at(serial_twist_derivatives(S), r), S[:3], dP)[rows]
    if not Tc.shape[1]:
        return dTp
    if restriction == "constant":
        dTc = np.zeros((len(rows), Tc.shape[1], S.shape[1]))
    elif restriction == "turning":
        Tc6 = np.zeros((6, Tc.shape[1]))
        Tc6[rows] = Tc
        dTc = _with_anchor_motion(twists_at(brackets(S, twists_at(Tc6, -r)), r), Tc6[:3], dP)[rows]
    else:
        dTc = complement_derivative(twists_at(S, r)[rows], Tc, dTp)
    return np.concatenate((dTp, dTc), axis=1)


def complement_derivative(Tp: np.ndarray, Tc: np.ndarray, dTp: np.ndarray) -> np.ndarray:
    """Derivative of an orthonormal basis Tc of the orthogonal complement of span(Tp), for the
    derivatives dTp[:, :, k] of Tp (the basis turned as little as possible)."""
    G = np.linalg.solve(Tp.T @ Tp, np.eye(Tp.shape[1]))
    return -np.einsum("ab,bc,jck,jd->adk", Tp, G, dTp, Tc)


def _with_anchor_motion(dT: np.ndarray, w: np.ndarray, dP: np.ndarray) -> np.ndarray:
    """Add [0; w_j x dP_k] to dT[:, j, k] (w: 3 x n rotation parts, dP: 3 x C anchor rates)."""
    dT[3:] += cross(w[:, :, None], dP[:, None, :])
    return dT


def restriction_mode(screws: ChainScrews, rule: DerivativeRule) -> str:
    if rule.restriction == "constant":
        return "constant"
    return "turning" if screws.restriction_rule == "model" else "complement"


def chain_loading_term(mech: Mechanism, cfg: Configuration, screws: ChainScrews, tau: np.ndarray,
                       rule: DerivativeRule) -> np.ndarray:
    """The chain's share of the first term of Eq. 2.43: J_i^-T G_i J_i^-1.

    ``G[j, k] = W_i . d t_j / d q_k`` over every column j of the twist matrix and every real
    joint k (the virtual coordinates do not move the screws), with W_i = J_i^-T tau_i.
    """
    dP = anchor_rates(screws, rule, cfg)
    mode = restriction_mode(screws, rule)
    Jinv, C = screws.inverse_jacobian, screws.connectivity
    W = Jinv.T @ tau
    rows, r, S = list(screws.rows), screws.reference, screws.spatial
    if mode == "constant" or not screws.restriction.shape[1]:
        # the real columns in closed form; those of the twists of restriction are zero (or absent)
        W6 = np.zeros(6)
        W6[rows] = W
        return Jinv[:C].T @ loading_form(S, W6, r, dP) @ Jinv[:C]
    G = np.einsum("ajk,a->jk", twist_derivatives(S, screws.restriction, rows, r, dP, mode), W)
    n_coords = C
    dTv = deformation_derivatives(mech, cfg, screws, rule, mode)
    if dTv is not None:
        G = np.hstack((G, np.einsum("ajk,a->jk", dTv, W)))
        n_coords = Jinv.shape[0]
    return Jinv.T @ G @ Jinv[:n_coords]


def loading_form(S: np.ndarray, W: np.ndarray, r: np.ndarray, dP: np.ndarray) -> np.ndarray:
    """``G[j, k] = W . d t_j / d q_k`` over the real joints of a chain (C x C), in closed form.

    W: the chain's wrench at r (6, thesis order); the derivative is that of
    :func:`twist_derivatives`: W . X(r) [S_k, S_j] (k before j) + f . (w_j x dP_k).
    """
    W0 = W.copy()
    W0[:3] += cross(r, W[3:])  # the same wrench about the world origin
    return serial_loading_form(S, W0) - S[:3].T @ skew(W[3:]) @ dP


def deformation_derivatives(mech: Mechanism, cfg: Configuration, screws: ChainScrews, rule: DerivativeRule,
                            mode: str) -> np.ndarray | None:
    """For ``exact``: derivatives of the chain's twists with respect to its virtual coordinates
    (dim x n x (n - C)), or None if it has none or no structural elements.

    The constrained motion of a chain is the deformation of its structural elements; it splits
    over them as springs in series (Eq. 5.46 per element) and moves every joint downstream of
    an element with it: d t_j / d q_c = X(r) [delta_j,c, S_j] + [0; w_j x dP_c], delta_j the
    deformation twist of the elements before joint j. (The thesis and the 'thesis' variant put
    all of it after the chain's last joint, where it moves nothing.)
    """
    elements = mech.elements_of(screws.chain)
    C, n = screws.connectivity, len(screws.rows)
    if n == C or not elements:
        return None
    rows, r = list(screws.rows), screws.reference
    Wc = screws.inverse_jacobian[C:]
    comps = [c[np.ix_(rows, rows)] for c in element_compliances(mech.model, cfg.data, elements, r)]
    Tc6 = np.zeros((6, n - C))
    Tc6[rows] = screws.restriction
    D = {el.name: twists_at(Tc6 @ share, -r) for el, share in zip(elements, deformation_shares(comps, Wc))}
    upstream = np.zeros((6, n - C))
    S = screws.spatial
    dTp = np.zeros((6, C, n - C))
    for kind, item in chain_items(mech.model, screws.chain, elements):
        if kind == "element":
            upstream = upstream + D[item.name]
        else:
            dTp[:, item, :] = brackets(upstream, S[:, item:item + 1])[:, 0, :]
    dP = np.zeros((3, n - C)) if rule.anchor == "fixed" else Tc6[3:]  # the tip moves by the virtual twist
    dTp = _with_anchor_motion(twists_at(dTp, r), S[:3], dP)[rows]
    if mode == "complement":
        dTc = complement_derivative(twists_at(S, r)[rows], screws.restriction, dTp)
    else:  # turning: the twists of restriction ride on the tip, which moves with the whole deformation
        Tc0 = twists_at(Tc6, -r)
        dTc = _with_anchor_motion(twists_at(brackets(Tc0, Tc0), r), Tc6[:3], dP)[rows]
    return np.concatenate((dTp, dTc), axis=1)


# ----------------------------------------------------------------------------- results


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

    @property
    def axes(self) -> tuple[str, ...]:
        return self.K.rows


def _check_options(loading: str, moment_arm: str, torsion: str | None = None) -> None:
    if torsion is not None and torsion not in TORSION_RULES:
        raise StiffnessError(None, "torsion", f"'{torsion}' is not one of {', '.join(TORSION_RULES)}")
    if loading not in LOADINGS:
        raise StiffnessError(None, "loading", f"'{loading}' is not one of {', '.join(LOADINGS)}")
    if moment_arm not in MOMENT_ARMS:
        raise StiffnessError(None, "moment arm", f"'{moment_arm}' is not one of {', '.join(MOMENT_ARMS)}")
    if moment_arm == "base" and loading != "thesis":
        raise StiffnessError(None, "moment arm", "the base-point moment arm applies to the thesis loading term "
                             "only (Sect. 4.2.3)")


def check_finite(mech: Mechanism, result):
    """``result`` (a PM's or a PM2E's) unchanged if its K and wrench are finite; otherwise a
    :class:`StiffnessError` naming the entry and the stiffest joint: numbers that overflow
    (a stiffness of 1e308, a unit slip) are refused, never returned as inf or NaN."""
    for what, m in (("K", result.K.values), ("the wrench", result.wrench.values),
                    ("K's elastic part J_e^-T K_qe J_e^-1 (Eq. 2.59)", result.elastic_part.values)):
        bad = np.argwhere(~np.isfinite(m))
        if len(bad) == 0:
            continue
        axes = result.K.rows
        entry = (f"{what}[{','.join(axes[i] for i in bad[0])}]" if m.ndim == 2 else f"{what}[{axes[bad[0][0]]}]")
        joints = [j for c in mech.chains for j in c.joints if j.role.stiffness is not None]
        stiffest = max(joints, key=lambda j: j.role.stiffness, default=None)
        hint = (f"; the stiffest joint is '{stiffest.name}' at {stiffest.role.stiffness:g} "
                f"{'N m/rad' if stiffest.kind == 'revolute' else 'N/m'} ({stiffest.role.where})" if stiffest else "")
        pose = f"pose '{result.configuration.pose_name}'" if result.configuration.pose_name else "the given pose"
        raise StiffnessError(mech.files, pose, f"{entry} is {m[tuple(bad[0])]}: the computation overflows the "
                             f"floating-point range{hint}")
    return result


def stiffness(mech: Mechanism, cfg: Configuration, loading: str = "thesis", moment_arm: str = "ee",
              structural: bool = True, torsion: str | None = None, frame: str = "ee") -> StiffnessResult:
    """Cartesian stiffness matrix K of a parallel (or serial) manipulator at ``cfg`` (Eq. 2.43).

    Twists and wrenches are at the end-effector reference point, world axes. ``structural``
    selects the structural compliance of links and flexures (Eqs. 2.36-2.39; off: Eq. 3.18);
    ``torsion`` (``polar`` or ``saint-venant``) overrides the beams' torsion rule. Returns K,
    the net wrench of the chains and the two terms of Eq. 2.43, all labelled. A model with two
    end-effectors gets the PM2E analysis (:func:`pm2e_pin.pm2e.pm2e_stiffness`, ``frame``
    ``ee``, ``measurement`` or ``world``).
    """
    if mech.is_pm2e:
        from .pm2e import pm2e_stiffness
        if moment_arm != "ee":
            raise StiffnessError(None, "moment arm", "the base-point moment arm is for single end-effector PMs")
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused by check_finite
            return check_finite(mech, pm2e_stiffness(mech, cfg, loading, structural, torsion, frame))
    with np.errstate(over="ignore", invalid="ignore"):
        return check_finite(mech, _pm_stiffness(mech, cfg, loading, moment_arm, structural, torsion, frame))


def _pm_stiffness(mech, cfg, loading, moment_arm, structural, torsion, frame) -> StiffnessResult:
    if frame != "ee":
        raise StiffnessError(None, "frame", f"frame '{frame}' needs a model with two end-effectors and "
                             "measurement frames; a PM's K is at its reference point")
    _check_options(loading, moment_arm, torsion)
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
    return StiffnessResult(
        K=LabelledMatrix(load + elastic, axes, axes),
        wrench=LabelledVector(wrench, axes),
        elastic_part=LabelledMatrix(elastic, axes, axes),
        loading_part=LabelledMatrix(load, axes, axes),
        loading=loading, moment_arm=moment_arm, configuration=cfg, chain_wrenches=chain_wrenches,
        structural=structural, torsion=torsion)


def net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The net wrench the chains apply on the end-effector at its reference point (Eq. 2.20);
    for a PM2E the wrenches on both end-effectors at their reference points (Eq. 5.62)."""
    if mech.is_pm2e:
        from .pm2e import static_wrenches
        return static_wrenches(mech, cfg, "ee")
    ee = mech.end_effector.name
    total = np.zeros(mech.dim)
    for chain in mech.chains:
        screws = chain_screws(mech, cfg, chain, ee)
        total += screws.inverse_jacobian.T @ chain_torques(cfg, screws)
    return LabelledVector(total, mech.axes)
