"""The loading term of Eq. 2.43 and its variants (the Jacobian-derivative term).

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
    wrench give (:mod:`pm2e_pin.finite_difference`). ``thesis`` and ``exact`` differ only in the
    rotational block, by sum_i [(F_i . a_i) I - a_i F_i^T] (docs/loading-term.md).
``none``
    No loading term, Eq. 2.59.

``moment_arm="base"`` (with ``thesis``) differentiates at the chain's base point B_i (its
first joint, fixed in space) instead of A_i: the spring's moment arm b_i of Griffis and
Duffy, the inconsistent model of Sect. 4.2.3 that gives the asymmetric Eqs. 4.33 / 4.35. It
changes each chain's moment rows (the moments of its force about B_i instead of A_i), in their
rotation and translation columns.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import ChainScrews
from ..kinematics.screws import brackets, cross, serial_loading_form, serial_twist_derivatives, skew, twists_at
from ..model.elements import chain_items
from ..model.extension import TORSION_RULES
from ..model.mechanism import Mechanism
from .structural import deformation_shares, element_compliances

LOADINGS = ("thesis", "exact", "none")
MOMENT_ARMS = ("ee", "base")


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
    for k in range(len(screws.chain.joints), C):  # a ball or point closure's pair: after every element
        dTp[:, k, :] = brackets(upstream, S[:, k:k + 1])[:, 0, :]
    dP = np.zeros((3, n - C)) if rule.anchor == "fixed" else Tc6[3:]  # the tip moves by the virtual twist
    dTp = _with_anchor_motion(twists_at(dTp, r), S[:3], dP)[rows]
    if mode == "complement":
        dTc = complement_derivative(twists_at(S, r)[rows], screws.restriction, dTp)
    else:  # turning: the twists of restriction ride on the tip, which moves with the whole deformation
        Tc0 = twists_at(Tc6, -r)
        dTc = _with_anchor_motion(twists_at(brackets(Tc0, Tc0), r), Tc6[:3], dP)[rows]
    return np.concatenate((dTp, dTc), axis=1)


def check_options(loading: str, moment_arm: str, torsion: str | None = None) -> None:
    """Raise :class:`StiffnessError` for an unknown loading variant, moment arm or torsion rule."""
    if torsion is not None and torsion not in TORSION_RULES:
        raise StiffnessError(None, "torsion", f"'{torsion}' is not one of {', '.join(TORSION_RULES)}")
    if loading not in LOADINGS:
        raise StiffnessError(None, "loading", f"'{loading}' is not one of {', '.join(LOADINGS)}")
    if moment_arm not in MOMENT_ARMS:
        raise StiffnessError(None, "moment arm", f"'{moment_arm}' is not one of {', '.join(MOMENT_ARMS)}")
    if moment_arm == "base" and loading != "thesis":
        raise StiffnessError(None, "moment arm", "the base-point moment arm applies to the thesis loading term "
                             "only (Sect. 4.2.3)")
