"""Translational and rotational stiffness ellipsoids of an end-effector.

For the translational (rotational) block of K at an end-effector's reference point, the
ellipsoid has a semi-axis along each eigenvector of the block's symmetric part, of length
the eigenvalue: the force (moment) per unit translation (rotation) in that direction with
the other coordinates held. Drawn, long axes are stiff directions. A planar analysis gives a
flat ellipse in the plane (``x y`` block) and a needle along z (``rz``). A negative
eigenvalue (possible with a loading term) is kept as ``values`` and drawn with its magnitude.

A parallel manipulator with two end-effectors has a 12x12 (planar 6x6) K on ``e1.* e2.*``: the
ellipsoids of one end-effector come from its diagonal 6x6 (3x3) block (axes ``e1.*`` with
``e1.*``), the stiffness of that end-effector with the other one held in place; the coupling
blocks (``e1.*`` with ``e2.*``) are not drawn.

Given the mechanism's size ``length``, eigenvalues below 1e-12 of K's largest entry (lengths
scaled by ``length``, so that N/m and N m/rad compare) are rounding noise and become 0: a free
direction (Mechanism III's end-effector rotations) shows as 0, not as 1e-15.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..labelled import LabelledMatrix, is_rotational

ROTATION_AXES = ("rx", "ry", "rz")
TRANSLATION_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class StiffnessEllipsoid:
    kind: str  # "translational" or "rotational"
    axes: np.ndarray  # 3x3, columns the unit directions (world), a right-handed rotation
    values: np.ndarray  # eigenvalues of the block's symmetric part (0 for directions outside the analysis)
    unit: str  # N/m or N m/rad
    present: bool = True  # False: K has none of the block's axes (constrained directions of a declared EE)

    @property
    def radii(self) -> np.ndarray:
        return np.abs(self.values)


def block_ellipsoid(K: LabelledMatrix, names: tuple[str, ...], kind: str, unit: str,
                    prefix: str = "", floor: float = 0.0) -> StiffnessEllipsoid:
    """The ellipsoid of the block of K on the axes ``names`` present in K (others get 0);
    eigenvalues of magnitude ``floor`` or less are 0."""
    present = [k for k, n in enumerate(names) if prefix + n in K.rows]
    idx = [K.rows.index(prefix + names[k]) for k in present]
    B = np.zeros((3, 3))
    B[np.ix_(present, present)] = K.values[np.ix_(idx, idx)]
    values, vectors = np.linalg.eigh((B + B.T) / 2)
    values[np.abs(values) <= floor] = 0.0
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] *= -1
    return StiffnessEllipsoid(kind, vectors, values, unit, bool(present))


def stiffness_ellipsoids(K: LabelledMatrix, prefix: str = "",
                         length: float | None = None) -> tuple[StiffnessEllipsoid, StiffnessEllipsoid]:
    """(translational, rotational) ellipsoids of one end-effector (axis prefix ``e1.``...),
    without rounding noise where the mechanism's size ``length`` (m) is given."""
    floor = {"translational": 0.0, "rotational": 0.0}
    if length is not None:
        s = np.array([1.0 if is_rotational(a) else length for a in K.rows])
        top = float(np.abs(K.values * np.outer(s, s)).max(initial=0.0))
        floor = {"translational": 1e-12 * top / length ** 2, "rotational": 1e-12 * top}
    return (block_ellipsoid(K, TRANSLATION_AXES, "translational", "N/m", prefix, floor["translational"]),
            block_ellipsoid(K, ROTATION_AXES, "rotational", "N m/rad", prefix, floor["rotational"]))
