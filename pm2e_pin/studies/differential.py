"""Wrenches in any frame and their change between two poses, for a PM or a PM2E (Eq. 6.29).

The differential wrench calculation of Sect. 6.3.3: the wrench(es) the mechanism applies on its
end-effector(s) at the displaced pose minus those at the pose, both re-assembled, expressed in
frames fixed in space where the end-effectors were before the displacement (the measurement
frames M_1, M_2 of Eq. 6.29; for a PM the same with one end-effector). No stiffness enters: it
is the finite-displacement truth of the rigid model that a stiffness K linearises.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..kinematics.assembly import Configuration
from ..labelled import LabelledVector
from ..model.mechanism import Mechanism
from ..statics.cartesian import net_wrench
from ..statics.frames import frame_points, twist_map, wrench_map
from ..statics.pm2e import differential_wrench as pm2e_differential_wrench
from ..statics.pm2e import static_wrenches


def wrenches_at_origin(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The wrench(es) on the end-effector(s) about the world origin, world axes (Eqs. 2.20, 5.62)."""
    if mech.is_pm2e:
        return static_wrenches(mech, cfg, "world")
    W = net_wrench(mech, cfg)
    return LabelledVector(wrench_map(mech, frame_points(mech, cfg, "ee"), frame_points(mech, cfg, "world")) @ W.values,
                          W.axes)


def wrenches_in(mech: Mechanism, cfg: Configuration, frames: list[pin.SE3]) -> LabelledVector:
    """The wrench(es) on the end-effector(s) in ``frames`` (one world placement per end-effector)."""
    W = wrenches_at_origin(mech, cfg)
    return LabelledVector(wrench_map(mech, frame_points(mech, cfg, "world"), frames) @ W.values, W.axes)


def differential_wrench(mech: Mechanism, before: Configuration, after: Configuration,
                        frames: list[pin.SE3]) -> LabelledVector:
    """Eq. 6.29: the change of the end-effector wrench(es) from ``before`` to ``after`` in
    ``frames`` (fixed in space; the measurement frames before the displacement)."""
    if mech.is_pm2e:
        dW = pm2e_differential_wrench(mech, before, after, "world")
    else:
        w0, w1 = wrenches_at_origin(mech, before), wrenches_at_origin(mech, after)
        dW = LabelledVector(w1.values - w0.values, w0.axes)
    return LabelledVector(wrench_map(mech, frame_points(mech, before, "world"), frames) @ dW.values, dW.axes)


def displacement_in(mech: Mechanism, cfg: Configuration, twist: np.ndarray, frames: list[pin.SE3]) -> np.ndarray:
    """A displacement twist given at the reference point(s), world axes, expressed in ``frames``."""
    return twist_map(mech, frame_points(mech, cfg, "ee"), frames) @ np.asarray(twist, dtype=float)
