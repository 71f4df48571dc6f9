"""Joint space of a chain: joint torques and the stiffness of its elastic coordinates.

    tau = -k (q - q0)                                          (Eq. 2.27, sign of Eq. 4.2)
    K_qe,i^-1 = K_qe,k,i^-1 + J_e,i^-1 C_s,i J_e,i^-T           (Eqs. 2.36-2.39, 2.58)

The elastic coordinates of a chain are its real joints with a non-zero stiffness and its
virtual joints (the constrained directions, Eq. 2.17).
"""
from __future__ import annotations

import numpy as np

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import ChainScrews
from ..model.mechanism import Mechanism
from ..model.topology import Chain
from .options import DEFAULT_OPTIONS, AnalysisOptions
from .structural import chain_compliance


def spring_torques(cfg: Configuration, chain: Chain) -> np.ndarray:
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
    tau[:screws.connectivity] = spring_torques(cfg, screws.chain)
    return tau


def kinematic_compliance(screws: ChainScrews) -> np.ndarray:
    """K_qe,k,i^-1: 1/k of the elastic real joints, 0 for the virtual (locked) joints (Eq. 2.58)."""
    real = [1.0 / j.role.stiffness for j in screws.chain.joints if j.role.elastic]
    return np.diag(real + [0.0] * (len(screws.rows) - screws.connectivity))


def elastic_joint_stiffness(mech: Mechanism, cfg: Configuration, screws: ChainScrews,
                            options: AnalysisOptions = DEFAULT_OPTIONS) -> np.ndarray:
    """K_qe,i: the chain's stiffness in elastic joint space, with ``options``' structural
    compliance and torsion rule (:class:`~pm2e_pin.statics.options.AnalysisOptions`).

    ``structural=False``: the joint stiffnesses, and zero in the virtual joints (Eq. 3.18:
    the constrained directions carry nothing). ``structural=True``: the inverse of the
    kinematic compliance plus the chain's structural compliance mapped to elastic joint space,
    K_qe,i^-1 = K_qe,k,i^-1 + J_e,i^-1 C_s,i J_e,i^-T (Eqs. 2.36-2.39), inverted numerically.
    """
    chain, structural = screws.chain, options.structural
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
    Cs = chain_compliance(mech.model, cfg.data, elements, screws.reference, options.torsion)[np.ix_(rows, rows)]
    Je = screws.elastic_inverse_jacobian
    Cq = kinematic_compliance(screws) + Je @ Cs @ Je.T  # Eq. 2.39
    try:
        return np.linalg.inv(Cq)
    except np.linalg.LinAlgError:
        raise StiffnessError(mech.files, f"chain '{chain.name}'", "its compliance in elastic joint space is "
                             "singular: some constrained direction has no structural compliance") from None
