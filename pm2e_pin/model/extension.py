"""The pm2e extension as data: what the ``pm2e`` namespace (:data:`NS`) says about a mechanism.

A mechanism file is a URDF tree plus elements in the pm2e namespace (or a sidecar
``<pm2e:extension>``, ``docs/model-format.md``): loop closures, joint roles with stiffness and rest
value (Sect. 2.2.3), end-effectors and their reference points, structural elements (Eqs. 3.10-3.13),
twists of restriction, couplings, tendon springs, the planar flag and named poses. This module
holds them as immutable records; :mod:`.extension_xml` reads and writes them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NS = "https://pm2e-pin.github.io/ns/mechanism/1"
ROLES = ("actuated", "passive_compliant", "zero_stiffness", "locked")
LOOP_TYPES = ("weld", "planar", "ball", "point")
#: the closure types: what each makes coincide, and the pair it leaves free at the closure point
CLOSURE_TEXT = {"weld": "all six coordinates (6-D)", "planar": "x, y and rz (planar 3-D)",
                "ball": "the frames' origins, x y z (3-D point: a spherical pair)",
                "point": "the frames' origins in the plane, x y (2-D point: a revolute about z)"}
#: words of ``<pm2e:end_effector directions="...">`` besides axis names
DIRECTION_WORDS = ("translations", "rotations")


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class JointRole:
    """Role of one real joint (Sect. 2.2.3): actuated, passive compliant or zero stiffness; or locked
    (held rigid: a locked motor, a brake; it takes no stiffness or rest)."""

    name: str
    role: str
    stiffness: float | None = None  # N/m or N m/rad
    rest: float | None = None  # m or rad
    seed: float | None = None  # starting value for the first assembly
    where: str = ""

    @property
    def elastic(self) -> bool:
        """Has it a spring (an actuator's servo or a passive spring)? A zero-stiffness joint has none; a
        locked one is held rigid."""
        return self.role in ("actuated", "passive_compliant")


@dataclass(frozen=True)
class Loop:
    """A loop closure: frame ``link`` (end of a chain) coincides with frame ``to``."""

    name: str
    kind: str  # "weld" (6D), "planar" (x, y, rz), "ball" (x, y, z) or "point" (planar x, y)
    link: str
    to: str
    where: str = ""

    @property
    def pair_dofs(self) -> int:
        """Freedoms the closure leaves at its point: a spherical pair (ball, 3) or a revolute about z
        (point, 1); a weld or planar closure leaves none."""
        return {"ball": 3, "point": 1}.get(self.kind, 0)


@dataclass(frozen=True)
class Coupling:
    """A joint coupled to another, as MuJoCo's joint equality (``<equality><joint>``) couples them:

        q_joint = sum_k polycoef[k] * (q_to - to_ref)^k + joint_ref

    (k from 0; ``joint_ref``, ``to_ref``: the two joints' reference values, MuJoCo's qpos0). Without
    ``to`` the joint is held at ``polycoef[0] + joint_ref``."""

    name: str
    joint: str
    to: str | None
    polycoef: tuple  # 1 to 5 numbers, k = 0, 1, ...
    where: str = ""
    joint_ref: float = 0.0
    to_ref: float = 0.0

    def value(self, q_to, derivative: int = 0):
        """The coupled joint's value when ``to`` is at ``q_to`` (a number or an array), or its
        ``derivative``-th derivative along ``q_to`` (zero without ``to``)."""
        q_to = np.asarray(q_to, dtype=float)
        if self.to is None and derivative:
            out = np.zeros_like(q_to)
        else:
            d = q_to - self.to_ref if self.to is not None else np.zeros_like(q_to)
            coef = np.polynomial.polynomial.polyder(np.asarray(self.polycoef, dtype=float), derivative)
            out = np.polynomial.polynomial.polyval(d, coef) + (self.joint_ref if derivative == 0 else 0.0)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class TendonSpring:
    """A spring on a fixed tendon (a linear combination of joint values), energy
    ``1/2 stiffness (sum_i coef_i q_i - rest)^2``: a servo on the tendon (an actuator's stiffness) or
    the tendon's own spring. ``rest`` None: the tendon's length at the analysed pose (a servo whose
    reference is where the pose puts it: no preload)."""

    name: str
    terms: tuple  # ((joint, coef), ...)
    stiffness: float  # N/m or N m/rad per unit of the tendon's length
    rest: float | None = None
    where: str = ""

    def length(self, q: dict) -> float:
        """The tendon's length at joint values ``q`` (name -> value)."""
        return sum(coef * q[joint] for joint, coef in self.terms)


@dataclass(frozen=True)
class EndEffector:
    """An end-effector body and its reference point.

    ``reference`` is a point fixed on the EE body, in the EE link frame. When
    ``reference_world`` is given instead, the reference point is the EE point that
    coincides with that world point at the analysed pose (Sect. 4.2.1, App. E.2).
    """

    name: str
    link: str
    reference: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reference_world: tuple[float, float, float] | None = None
    where: str = ""
    measurement: tuple | None = None  # (xyz, rpy) of the measurement frame in the EE link frame
    directions: str | None = None  # the declared directions as written (resolved by resolve_directions)


@dataclass(frozen=True)
class NamedPose:
    """A named pose: EE placements (xyz, rpy in the world) and optional joint values."""

    name: str
    ee: dict = field(default_factory=dict)  # ee name -> (xyz, rpy)
    joints: dict = field(default_factory=dict)  # joint name -> value (seeds)
    where: str = ""
    seeds: dict = field(default_factory=dict)  # joint name -> value: where assembly starts, not held


TORSION_RULES = ("polar", "saint-venant")


@dataclass(frozen=True)
class Beam:
    """A rectangular beam link (Eq. 3.12): compliance of its frame's origin relative to its root.

    The frame sits on ``link`` at ``origin`` (xyz, rpy in the link frame): at the beam's
    distal end, x along the beam from its proximal end, the side ``b`` along y and ``h``
    along z. ``torsion`` is ``polar`` (the thesis's I_x = bh(b^2+h^2)/12) or
    ``saint-venant`` (the torsion constant of a rectangle).
    """

    name: str
    link: str
    xyz: tuple
    rpy: tuple
    length: float
    b: float
    h: float
    E: float
    G: float
    torsion: str
    where: str = ""
    chain: str | None = None  # for an element on a terminal link: the internal chain it belongs to


@dataclass(frozen=True)
class CrossFlexure:
    """A Trease cross-axis flexure realising revolute ``joint`` (Eqs. 3.10, 3.13).

    Its kinematic stiffness (Eq. 3.10) is the joint's stiffness; its structural compliance
    (the reciprocals of the stiffnesses Eq. 3.13 lists, zero about the joint axis) sits in
    the joint frame with y along the joint axis.
    """

    name: str
    joint: str
    w: float
    t: float
    L: float
    E: float
    G: float
    where: str = ""


@dataclass(frozen=True)
class ComplianceMatrix:
    """An explicit 6x6 compliance (thesis order, wrench [m; f] -> twist [dphi; dp], SI) in a
    frame on ``link``."""

    name: str
    link: str
    xyz: tuple
    rpy: tuple
    matrix: tuple  # 36 numbers, row-major
    where: str = ""
    chain: str | None = None


@dataclass(frozen=True)
class Restriction:
    """Twists of restriction of one chain, at the reference point in EE-frame axes (Eq. 2.3)."""

    chain: str
    twists: tuple  # of 6-tuples, thesis order [rx ry rz x y z]
    where: str = ""


@dataclass(frozen=True)
class Extension:
    """Everything the pm2e namespace says about a mechanism."""

    planar: bool = False
    home: str | None = None
    end_effectors: tuple[EndEffector, ...] = ()
    loops: tuple[Loop, ...] = ()
    joints: dict = field(default_factory=dict)  # name -> JointRole
    poses: dict = field(default_factory=dict)  # name -> NamedPose (file order)
    description: str = ""
    beams: tuple = ()
    flexures: tuple = ()
    compliances: tuple = ()
    restrictions: tuple = ()
    couplings: tuple = ()  # Coupling
    tendons: tuple = ()  # TendonSpring

    @property
    def structural_elements(self) -> tuple:
        return self.beams + self.flexures + self.compliances
