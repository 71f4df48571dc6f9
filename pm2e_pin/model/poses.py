"""End-effector poses: named poses of the model file and poses typed on the command line.

A pose gives the placement of every end-effector frame in the world: position ``x y z``
(m) and orientation as URDF roll-pitch-yaw (rad, ``R = Rz(yaw) Ry(pitch) Rx(roll)``).
Planar mechanisms take ``x``, ``y`` and ``rz``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import PoseError

SPATIAL_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")
PLANAR_KEYS = ("x", "y", "rz")


@dataclass(frozen=True)
class Pose:
    """Placements of the end-effectors (world frame), an optional name and joint seeds."""

    ee: dict  # ee name -> pin.SE3
    name: str | None = None
    joints: dict = field(default_factory=dict)  # joint name -> value: seeds for assembly
    seeds: dict = field(default_factory=dict)  # joint name -> value: a starting guess only (a pose by joints)

    @property
    def label(self) -> str:
        return f"pose '{self.name}'" if self.name else "the given pose"


def placement(xyz, rpy) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*map(float, rpy)), np.array(xyz, dtype=float))


def named_pose(mech, name: str) -> Pose:
    """The named pose ``name`` of the mechanism; an unknown name raises :class:`PoseError`."""
    if name not in mech.poses:
        known = ", ".join(mech.poses) or "none"
        raise PoseError(mech.files, f"pose '{name}'", f"unknown pose name (known: {known})")
    p = mech.poses[name]
    return Pose({ee: placement(xyz, rpy) for ee, (xyz, rpy) in p.ee.items()}, name, dict(p.joints), dict(p.seeds))


def parse_pose_text(text: str, planar: bool, where: str = "--ee") -> pin.SE3:
    """``x=0.18,y=0.147,rz=0`` (planar) or ``x=..,y=..,z=..,roll=..,pitch=..,yaw=..`` (spatial).

    Omitted coordinates are zero; unknown or repeated names are errors.
    """
    keys = PLANAR_KEYS if planar else SPATIAL_KEYS
    values = parse_assignments(text, keys, where, "coordinate", PoseError)
    if planar:
        return placement((values.get("x", 0.0), values.get("y", 0.0), 0.0), (0.0, 0.0, values.get("rz", 0.0)))
    return placement([values.get(k, 0.0) for k in ("x", "y", "z")],
                     [values.get(k, 0.0) for k in ("roll", "pitch", "yaw")])


def parse_assignments(text: str, keys, where: str, what: str, error=PoseError) -> dict[str, float]:
    """``name=value,...`` with names from ``keys`` into a dict of finite floats.

    Unknown or repeated names and values that are not finite numbers raise ``error``.
    """
    values: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise error(None, where, f"'{item}' is not name=value (names: {', '.join(keys)})")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in keys:
            raise error(None, where, f"unknown {what} '{k}' (names: {', '.join(keys)})")
        if k in values:
            raise error(None, where, f"{what} '{k}' given twice")
        try:
            values[k] = float(v)
        except ValueError:
            raise error(None, where, f"'{v}' is not a number") from None
        if not np.isfinite(values[k]):
            raise error(None, where, f"'{v}' is not finite")
    return values


def pose_dict(M: pin.SE3, planar: bool) -> dict:
    """The pose as named coordinates (the inverse of :func:`parse_pose_text`)."""
    rpy = pin.rpy.matrixToRpy(M.rotation)
    x, y, z = (float(v) for v in M.translation)
    if planar:
        return {"x": x, "y": y, "rz": float(rpy[2])}
    return {"x": x, "y": y, "z": z, "roll": float(rpy[0]), "pitch": float(rpy[1]), "yaw": float(rpy[2])}


def pose_text(M: pin.SE3, planar: bool) -> str:
    return ",".join(f"{k}={v:.6g}" for k, v in pose_dict(M, planar).items())


def displaced(M: pin.SE3, twist: np.ndarray, point: np.ndarray) -> pin.SE3:
    """``M`` moved by a finite twist ``[dphi; dp]`` taken at the world point ``point``.

    The body rotates by ``exp(dphi)`` about ``point`` and ``point`` translates by ``dp``;
    the derivative at zero is the twist, so this is the chart used for finite differences.
    """
    R = pin.exp3(np.asarray(twist[:3], dtype=float))
    p = np.asarray(point, dtype=float)
    move = pin.SE3(R, p + np.asarray(twist[3:], dtype=float) - R @ p)
    return move * M
