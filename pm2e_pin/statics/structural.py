"""Structural compliance mapped to a point at a configuration (Eqs. 2.36-2.39).

The elements of :mod:`pm2e_pin.model.elements` sit in frames on their bodies;
:func:`chain_compliance` maps every element of a chain to a point with the adjoint and sums
them (Eq. 2.37): the chain's compliance with all its joints locked.
:mod:`pm2e_pin.statics.joint_space` maps it to elastic joint space (Eq. 2.38) and adds the
joints' kinematic compliance (Eq. 2.36).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..kinematics.screws import adjoint_to
from ..model.elements import StructuralElement


def element_carrier(model: pin.Model, el: StructuralElement) -> tuple[bool, int]:
    """What the element's frame is fixed to: (True, frame id) for a frame on a link, (False, joint
    id) for the parent side of a flexure's joint; its frame is that one's placement times
    ``el.placement``."""
    if el.frame_id is not None:
        return True, el.frame_id
    return False, model.parents[el.joint_id]


def element_placement(model: pin.Model, data: pin.Data, el: StructuralElement) -> pin.SE3:
    """World placement of the element's compliance frame (kinematics must be up to date)."""
    frame, i = element_carrier(model, el)
    return (data.oMf[i] if frame else data.oMi[i]) * el.placement


def element_compliances(model: pin.Model, data: pin.Data, elements, r: np.ndarray,
                        torsion: str | None = None) -> list[np.ndarray]:
    """Each element's compliance mapped to the point r, world axes: Ad C_l Ad^T."""
    out = []
    for el in elements:
        Ad = adjoint_to(element_placement(model, data, el), r)
        out.append(Ad @ el.compliance(torsion) @ Ad.T)
    return out


def chain_compliance(model: pin.Model, data: pin.Data, elements, r: np.ndarray,
                     torsion: str | None = None) -> np.ndarray:
    """Eq. 2.37: sum of Ad C_l Ad^T over the chain's elements, at the reference point r."""
    return sum(element_compliances(model, data, elements, r, torsion), np.zeros((6, 6)))


def deformation_shares(compliances: list[np.ndarray], Wc: np.ndarray) -> list[np.ndarray]:
    """How a chain's constrained motion q_c splits over its elements in series (Eq. 5.46 per
    element): share_e = C'_e (sum C')^-1 with C'_e = W_c C_e W_c^T; the shares sum to I."""
    Cp = [Wc @ C @ Wc.T for C in compliances]
    inv_total = np.linalg.inv(sum(Cp))
    return [C @ inv_total for C in Cp]
