"""The frames in which K and the wrenches of any mechanism are expressed (Eqs. 5.69, 6.26).

Per end-effector: ``ee`` its reference point with world axes (the default), ``world`` the point
coinciding with the world origin (the thesis's K^O), ``measurement`` the model's measurement frame
(``<pm2e:measurement>``, its own axes). A matrix at the world origin maps to the frames by the
congruence Ad^T K Ad (Eq. 6.26, the points held fixed in space); a reference point fixed on the body
adds the moment-arm term.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..kinematics.screws import adjoint_to, skew
from ..labelled import analysis_rows
from ..model.mechanism import Mechanism

FRAMES = ("ee", "measurement", "world")


def frame_points(mech: Mechanism, cfg: Configuration, frame: str) -> list[pin.SE3]:
    """Per end-effector, the frame (world placement) K and the wrenches are expressed in.

    ``world``: the points coinciding with O, world axes (the thesis's K^O). ``ee``: the EE
    reference points, world axes. ``measurement``: the measurement frames of the model
    (Eq. 5.69, 6.26; Mechanism IV: 42.6 mm above the EE frames), their own axes.
    """
    out = []
    for name, ee in mech.end_effectors.items():
        if frame == "world":
            out.append(pin.SE3.Identity())
        elif frame == "ee":
            out.append(pin.SE3(np.eye(3), cfg.reference_point(name)))
        else:
            if ee.measurement is None:
                raise StiffnessError(mech.files, ee.where, "has no <pm2e:measurement> frame")
            xyz, rpy = ee.measurement
            out.append(cfg.ee[name] * pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)))
    return out


def frame_adjoint(mech: Mechanism, frames: list[pin.SE3], point: np.ndarray | None = None) -> np.ndarray:
    """Block-diagonal Ad of Eq. 6.26: twists in the frames -> twists at ``point`` (default: the
    origin), world axes, one block per end-effector."""
    rows = list(analysis_rows(mech.planar))
    dim = len(rows)
    point = np.zeros(3) if point is None else point
    Ad = np.zeros((len(frames) * dim, len(frames) * dim))
    for i, M in enumerate(frames):
        Ad[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] = adjoint_to(M, point)[np.ix_(rows, rows)]
    return Ad


def moment_arm_term(mech: Mechanism, frames: list[pin.SE3], W_origin: np.ndarray) -> np.ndarray:
    """The change of a wrench's moment as its body-fixed reference point moves with the body:
    -skew(f) in the rotation rows and translation columns of each end-effector, in the frame's
    axes. Zero for the thesis's mapping (Eq. 6.26 holds the points fixed in space)."""
    rows = list(analysis_rows(mech.planar))
    dim = len(rows)
    out = np.zeros((len(frames) * dim, len(frames) * dim))
    for i, M in enumerate(frames):
        w = np.zeros(6)
        w[rows] = W_origin[i * dim:(i + 1) * dim]
        R = M.rotation
        block = np.zeros((6, 6))
        block[:3, 3:] = R.T @ (-skew(w[3:])) @ R
        out[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] = block[np.ix_(rows, rows)]
    return out
