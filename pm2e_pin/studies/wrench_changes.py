"""The wrench changes of a validation record: what the sensor measured and what a model predicts.

For one record (one sensor, one displacement at one pose, :mod:`.measurements`):

- the measured change in a comparison frame F fixed in space (Eqs. 3.22, 6.30): the reading after
  the displacement, mapped from the moved sensor frame B to F, minus the reading before, mapped
  from A to F (:func:`measured_change`);
- the predicted change -K dx (Eqs. 3.23, 6.1) with K of a variant (``none``, ``thesis``, ``exact``;
  ``-rigid``: without structural compliance) mapped to F (Eq. 6.26), or the ``differential`` change
  (Eq. 6.29) between the pose and the displaced pose re-assembled (:func:`predicted_change`);
- the static prediction of Eq. 5.62 in the sensor frame, minus the same at the zero pose
  (:func:`static_prediction`);
- whether a displacement is a motion the joints allow, and whether a wrench component does work on
  one (the pools of Sects. 5.7, 6.3).

:class:`Poses` computes each assembled pose, K and displaced configuration once for a data set.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import Pm2eError
from ..kinematics.assembly import Configuration, assemble
from ..model.mechanism import Mechanism
from ..model.poses import Pose, displaced
from ..statics.cartesian import stiffness
from ..statics.options import AnalysisOptions
from ..statics.frames import frame_adjoint, frame_points, moment_arm_term, twist_map, wrench_map
from . import differential as diff
from .measurements import MeasurementError, Record, sensor_frame

DOF_TOL = 1e-6  # relative residual below which a displacement is a motion the joints allow


def variant(name: str) -> AnalysisOptions:
    """The analysis options of a K model name: ``exact-rigid`` -> loading exact, without structural
    compliance (:class:`~pm2e_pin.statics.options.AnalysisOptions`)."""
    base, _, rigid = name.partition("-")
    return AnalysisOptions(loading=base, structural=not rigid)


class Unavailable(Exception):
    """A model has no prediction for a record (the displaced pose cannot be re-assembled)."""


class Poses:
    """Assembled poses, stiffness matrices and displaced configurations, computed once."""

    def __init__(self, mech: Mechanism, file: str | None):
        self.mech, self.file = mech, file
        self._cfg: dict = {}
        self._K: dict = {}
        self._after: dict = {}

    def cfg(self, record: Record, column: str = "pose", pose: Pose | None = None) -> Configuration:
        pose = pose or record.pose
        key = pose.name  # a pose name of the model, or the coordinates as written
        if key not in self._cfg:
            try:
                self._cfg[key] = assemble(self.mech, pose)
            except Pm2eError as exc:
                where = record.where(column) if record.line else f"{column}: pose '{pose.name}'"
                raise MeasurementError(self.file, where, exc.problem) from None
        return self._cfg[key]

    def result(self, cfg: Configuration, model: str):
        """The stiffness result of the K model named ``model`` (:func:`variant`) at ``cfg``, computed once."""
        key = (id(cfg), model)
        if key not in self._K:
            self._K[key] = stiffness(self.mech, cfg, variant(model))
        return self._K[key]

    def after(self, cfg: Configuration, twist: np.ndarray) -> Configuration:
        """The mechanism re-assembled at the displaced pose; :class:`Unavailable` if it cannot be."""
        key = (id(cfg), twist.tobytes())
        if key not in self._after:
            try:
                self._after[key] = assemble(self.mech, displaced_pose(self.mech, cfg, twist), start=cfg,
                                            reference=cfg.reference_local)
            except Pm2eError as exc:
                self._after[key] = exc
        got = self._after[key]
        if isinstance(got, Exception):
            raise Unavailable(f"the displaced pose cannot be re-assembled: {got.problem}")
        return got


def ee_index(mech: Mechanism, ee: str) -> int:
    return list(mech.end_effectors).index(ee)


def displaced_placements(mech: Mechanism, cfg: Configuration, twist: np.ndarray) -> dict:
    """The end-effector placements moved by their displacement twists (at the reference points,
    world axes, the finite chart of :func:`~pm2e_pin.model.poses.displaced`)."""
    rows = [2, 3, 4] if mech.planar else list(range(6))
    out = {}
    for i, name in enumerate(mech.end_effectors):
        t6 = np.zeros(6)
        t6[rows] = twist[i * mech.dim:(i + 1) * mech.dim]
        out[name] = displaced(cfg.ee[name], t6, cfg.reference_point(name))
    return out


def displaced_pose(mech: Mechanism, cfg: Configuration, twist: np.ndarray) -> Pose:
    return Pose(displaced_placements(mech, cfg, twist), cfg.pose_name)


def comparison_frame(mech: Mechanism, cfg: Configuration, record: Record, frame: str) -> pin.SE3:
    """F: the sensor frame before the displacement (``measurement``) or the reference point with
    world axes (``ee``); fixed in space."""
    if frame == "measurement":
        return sensor_frame(mech, cfg, record)
    return pin.SE3(np.eye(3), cfg.reference_point(record.ee))


def ee_block(mech: Mechanism, v: np.ndarray, i: int) -> np.ndarray:
    return v[i * mech.dim:(i + 1) * mech.dim]


def map_with_gaps(X: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``X @ v`` where a missing entry of ``v`` (NaN) makes missing only the rows that depend on it."""
    gap = ~np.isfinite(v)
    out = X @ np.where(gap, 0.0, v)
    out[np.abs(X[:, gap]).sum(axis=1) > 1e-15] = np.nan
    return out


def measured_change(mech: Mechanism, cfg: Configuration, record: Record, F: pin.SE3) -> np.ndarray:
    """Eqs. 3.22, 6.30: Ad_{B->F}^T w_B - Ad_{A->F}^T w_A (NaN where a reading it needs is missing)."""
    A = sensor_frame(mech, cfg, record)
    B = sensor_frame(mech, cfg, record, displaced_placements(mech, cfg, record.displacement)[record.ee])
    return map_with_gaps(wrench_map(mech, [B], [F]), record.after) - map_with_gaps(wrench_map(mech, [A], [F]),
                                                                                  record.before)


def predicted_change(mech: Mechanism, poses: Poses, cfg: Configuration, record: Record, model: str,
                     F: pin.SE3, twist: np.ndarray | None = None) -> np.ndarray:
    """The change of the wrench on the record's end-effector in F that ``model`` predicts for the
    displacement ``twist`` (default: the record's)."""
    twist = record.displacement if twist is None else twist
    i = ee_index(mech, record.ee)
    P = frame_points(mech, cfg, "ee")
    if model == "differential":
        dW = diff.differential_wrench(mech, cfg, poses.after(cfg, twist), P).values  # at the fixed points P
    else:
        res = poses.result(cfg, model)
        K = res.K.values
        if res.loading == "exact":  # the reference points move with the end-effectors; P does not
            W_origin = np.linalg.solve(frame_adjoint(mech, P).T, res.wrench.values)
            K = K - moment_arm_term(mech, P, W_origin)
        dW = -K @ twist
    return wrench_map(mech, [P[i]], [F]) @ ee_block(mech, dW, i)


def is_dof(mech: Mechanism, cfg: Configuration, twist: np.ndarray, U: np.ndarray) -> bool:
    """Whether a displacement (at the reference points) is a motion the joints allow."""
    t = twist_map(mech, frame_points(mech, cfg, "ee"), frame_points(mech, cfg, "world")) @ twist
    norm = np.linalg.norm(t)
    return bool(norm == 0 or np.linalg.norm(t - U @ (U.T @ t)) < DOF_TOL * norm)


def does_work_on_dofs(mech: Mechanism, cfg: Configuration, i: int, F: pin.SE3, axis: int, U: np.ndarray) -> bool:
    """Whether the unit wrench along ``axis`` of end-effector i's frame F does work on a motion the
    joints allow (Table 5.2's DoF axes: Mechanism IV's f_x and f_z; f_y and the moments are
    constrained)."""
    w = np.zeros(mech.dim)
    w[axis] = 1.0
    w_origin = wrench_map(mech, [F], [pin.SE3.Identity()]) @ w
    full = np.zeros(U.shape[0])
    full[i * mech.dim:(i + 1) * mech.dim] = w_origin
    return bool(np.linalg.norm(U.T @ full) > DOF_TOL * np.linalg.norm(full))


def static_prediction(mech: Mechanism, poses: Poses, r: Record) -> np.ndarray:
    """Eq. 5.62 in the record's sensor frame at the pose, minus the same at the zero pose (the
    sensor subtracts its reading there)."""
    cfg = poses.cfg(r)
    i = ee_index(mech, r.ee)
    W = ee_block(mech, diff.wrenches_in(mech, cfg, frames_with(mech, cfg, i, sensor_frame(mech, cfg, r))).values, i)
    if r.zero_pose is not None:
        z = poses.cfg(r, "zero_pose", r.zero_pose)
        W = W - ee_block(mech, diff.wrenches_in(mech, z, frames_with(mech, z, i, sensor_frame(mech, z, r))).values, i)
    return W


def frames_with(mech: Mechanism, cfg: Configuration, i: int, F: pin.SE3) -> list[pin.SE3]:
    """The reference points' frames with end-effector i's replaced by F."""
    frames = frame_points(mech, cfg, "ee")
    frames[i] = F
    return frames
