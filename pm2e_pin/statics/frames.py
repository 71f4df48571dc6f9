"""The frames K and the wrenches are expressed in, for any number of end-effectors (Eq. 6.26).

``ee``: each end-effector's reference point with world axes (the analysis frame of the
package); ``measurement``: the model's ``<pm2e:measurement>`` frames, their own axes (the
sensor frames: Ch. 3's frame A, rotated with the end-effector by theta, Fig. 3.7; Ch. 5-6's
M_1, M_2 at h_s above the end-effector reference frames, Eqs. 5.69, 6.27-6.28); ``world``: the
points that coincide with the origin O, world axes (the thesis's K^O).

A change of frame is the congruence of Eq. 6.26, K_F = X^T K X with X the block-diagonal map
of twists in the frames F to twists at the reference points; it holds the frames fixed in
space. A stiffness whose reference points move with the end-effectors (``exact``) also changes
by the moment of the preload about the moved point: :func:`moment_arm_term`.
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
ORIGIN = np.zeros(3)


def check_frame(frame: str) -> None:
    if frame not in FRAMES:
        raise StiffnessError(None, "frame", f"'{frame}' is not one of {', '.join(FRAMES)}")


def measurement_frame(mech: Mechanism, cfg: Configuration, ee: str) -> pin.SE3:
    """The world placement of end-effector ``ee``'s ``<pm2e:measurement>`` frame (it moves with the EE)."""
    e = mech.end_effectors[ee]
    if e.measurement is None:
        raise StiffnessError(mech.files, e.where, "has no <pm2e:measurement> frame")
    xyz, rpy = e.measurement
    return cfg.ee[ee] * pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz, dtype=float))


def frame_points(mech: Mechanism, cfg: Configuration, frame: str) -> list[pin.SE3]:
    """Per end-effector (model order), the frame (world placement) K and the wrenches are expressed in.

    ``world``: the points coinciding with O, world axes (the thesis's K^O). ``ee``: the EE
    reference points, world axes. ``measurement``: the measurement frames of the model
    (Eqs. 5.69, 6.26; Mechanism IV: 42.6 mm above the EE frames; Mechanism I: the EE frame,
    which turns with the platform as the sensor frame A of Fig. 3.7), their own axes.
    """
    check_frame(frame)
    if frame == "world":
        return [pin.SE3.Identity() for _ in mech.end_effectors]
    if frame == "ee":
        return [pin.SE3(np.eye(3), cfg.reference_point(name)) for name in mech.end_effectors]
    return [measurement_frame(mech, cfg, name) for name in mech.end_effectors]


def frame_adjoint(mech: Mechanism, frames: list[pin.SE3], point: np.ndarray | None = None) -> np.ndarray:
    """Block-diagonal Ad of Eq. 6.26: twists in the frames -> twists at ``point`` (default: the
    origin), world axes (one block per end-effector, analysis rows)."""
    rows = list(analysis_rows(mech.planar))
    dim = len(rows)
    point = ORIGIN if point is None else np.asarray(point, dtype=float)
    Ad = np.zeros((dim * len(frames), dim * len(frames)))
    for i, M in enumerate(frames):
        Ad[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] = adjoint_to(M, point)[np.ix_(rows, rows)]
    return Ad


def twist_map(mech: Mechanism, source: list[pin.SE3], target: list[pin.SE3]) -> np.ndarray:
    """Block-diagonal map of twists expressed in the frames ``source`` to the same twists
    expressed in the frames ``target`` (both fixed in space). Wrenches go the other way by the
    transpose: ``w_source = twist_map(source, target).T @ w_target``."""
    return np.linalg.solve(frame_adjoint(mech, target), frame_adjoint(mech, source))


def wrench_map(mech: Mechanism, source: list[pin.SE3], target: list[pin.SE3]) -> np.ndarray:
    """Block-diagonal map of wrenches expressed in the frames ``source`` to the same wrenches
    expressed in the frames ``target`` (moment about the target's origin, its axes)."""
    return twist_map(mech, target, source).T


def moment_arm_term(mech: Mechanism, frames: list[pin.SE3], W_origin: np.ndarray) -> np.ndarray:
    """The change of a wrench's moment as its body-fixed reference point moves with the body:
    -skew(f) in the rotation rows and translation columns of each end-effector, in the frame's
    axes (``W_origin``: the wrenches at the origin, world axes). Zero for the thesis's mapping
    (Eq. 6.26 holds the points fixed in space)."""
    rows = list(analysis_rows(mech.planar))
    dim = len(rows)
    out = np.zeros((dim * len(frames), dim * len(frames)))
    for i, M in enumerate(frames):
        w = np.zeros(6)
        w[rows] = W_origin[i * dim:(i + 1) * dim]
        R = M.rotation
        block = np.zeros((6, 6))
        block[:3, 3:] = R.T @ (-skew(w[3:])) @ R
        out[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] = block[np.ix_(rows, rows)]
    return out
