"""Loads besides the joint springs: a wrench on each end-effector, gravity, given joint torques.

    --load fx=..,fy=..,fz=..,mx=..,my=..,mz=..     (a PM2E: --ee1-load, --ee2-load)
    --gravity 0,0,-9.81                            (planar models: an in-plane vector, gx,gy)
    --torques NAME=VALUE,...

A wrench acts on its end-effector at the reference point, world axes, and keeps its value as the
end-effector moves (a dead load: its force is conservative, its moment is not). Gravity acts on
every link with a URDF ``<inertial>`` (Pinocchio's inertias: mass and centre of mass). A given
torque acts on its joint, in the sense of the joint's axis (N m for a revolute joint, N for a
prismatic one). Every value is SI and must be finite.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import LoadError, StiffnessError
from ..labelled import SPATIAL_AXES, axes_for
from ..model.mechanism import Mechanism
from ..model.poses import parse_assignments
from .deflection import WRENCH_NAMES, parse_wrench


@dataclass(frozen=True)
class Loads:
    """What acts on the mechanism besides its springs.

    ``wrenches``: end-effector name -> wrench [m; f] (6, thesis order, N m and N) at its reference
    point, world axes; ``gravity``: acceleration (3, m/s^2, world) or None; ``torques``: joint
    name -> torque (N m or N).
    """

    wrenches: dict = field(default_factory=dict)
    gravity: np.ndarray | None = None
    torques: dict = field(default_factory=dict)

    def __post_init__(self):  # lists and tuples from Python become arrays (the values are checked by check_loads)
        object.__setattr__(self, "wrenches", {ee: np.asarray(w, dtype=float) for ee, w in self.wrenches.items()})
        if self.gravity is not None:
            object.__setattr__(self, "gravity", np.asarray(self.gravity, dtype=float))
        object.__setattr__(self, "torques", {j: float(v) for j, v in self.torques.items()})

    def __bool__(self) -> bool:
        return bool(self.wrenches) or self.gravity is not None or bool(self.torques)

    def __eq__(self, other) -> bool:
        """The same sources with the same values (the arrays compared whole, not element by element)."""
        if not isinstance(other, Loads):
            return NotImplemented
        same_gravity = (self.gravity is None) == (other.gravity is None) and (
            self.gravity is None or np.array_equal(self.gravity, other.gravity))
        return (self.wrenches.keys() == other.wrenches.keys() and same_gravity and self.torques == other.torques
                and all(np.array_equal(w, other.wrenches[ee]) for ee, w in self.wrenches.items()))

    def describe(self, planar: bool | None = None) -> dict:
        """Each source as given, for output (JSON ``loads``): with ``planar`` known, every component
        of the analysis (``mz fx fy`` or all six, zeros too) and gravity in the plane as 2 numbers;
        without, the non-zero components."""
        out = {}
        names = ("mx", "my", "mz", "fx", "fy", "fz")
        shown = None if planar is None else {n for n in names if WRENCH_NAMES[n] in axes_for(planar)}
        if self.wrenches:
            out["wrenches"] = {ee: {a: float(v) for a, v in zip(names, w) if (v if shown is None else a in shown)}
                               for ee, w in self.wrenches.items()}
        if self.gravity is not None:
            out["gravity"] = [float(v) for v in (self.gravity[:2] if planar else self.gravity)]
        if self.torques:
            out["torques"] = {k: float(v) for k, v in self.torques.items()}
        return out


NO_LOADS = Loads()

HOLD_TEXT = {"actuators": "the actuated joints hold the pose (their torques: what statics demands)",
             "fixture": "the end-effectors are clamped at the pose"}


def loads_text(loads: Loads | dict, hold: str | None = None) -> str:
    """One line for output: each load source as given (a :class:`Loads` or its ``describe()``, as a
    map keeps it), each value with its unit, and who holds the pose against them (``hold``):
    ``ee: fx=1 N, mz=0.1 N m; gravity 0,0,-9.81 m/s^2``."""
    d = loads.describe() if isinstance(loads, Loads) else loads
    parts = []
    for ee, w in d.get("wrenches", {}).items():
        parts.append(f"{ee}: " + (", ".join(f"{k}={v:g} {'N m' if k.startswith('m') else 'N'}" for k, v in w.items())
                                  or "0 N"))
    if d.get("gravity") is not None:
        parts.append("gravity " + ",".join(f"{v:g}" for v in d["gravity"]) + " m/s^2")
    if d.get("torques"):
        parts.append("torques " + ", ".join(f"{k}={v:g}" for k, v in d["torques"].items())
                     + " (N m; N on a prismatic joint)")
    return "; ".join((parts or ["no external load"]) + ([HOLD_TEXT[hold]] if hold else []))


def weight_rate(f: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Gamma: the change of the wrench [c x f; f] at the origin of a force f at a point c as the point
    moves with a twist V = [w; v] (world origin): d(c x f) = (v + w x c) x f = [f]x[c]x w - [f]x v.
    Batched: f, c (... x 3) give ... x 6 x 6."""
    from ..kinematics.batched_screws import skew
    f, c = np.asarray(f, dtype=float), np.asarray(c, dtype=float)
    F = skew(f)
    out = np.zeros(f.shape[:-1] + (6, 6))
    out[..., :3, :3] = F @ skew(c)
    out[..., :3, 3:] = -F
    return out


def body_weight(mech: Mechanism, data, body, gravity) -> tuple | None:
    """(weight wrench at the origin, force, centre of mass) of a floating body (``data``: its
    placements), or None without gravity or mass."""
    if gravity is None or body.joint_id <= 0:
        return None
    inertia = mech.model.inertias[body.joint_id]
    if inertia.mass <= 0:
        return None
    c = data.oMi[body.joint_id].act(inertia.lever)
    f = inertia.mass * np.asarray(gravity, dtype=float)
    return np.concatenate((np.cross(c, f), f)), f, c

#: who holds the pose against the loads: the mechanism's actuated joints (servos), or a clamp on the
#: end-effectors (the thesis's measurements)
HOLDS = ("actuators", "fixture")


def check_hold(hold: str) -> None:
    """Raise :class:`StiffnessError` for who holds the pose, if it is not one of :data:`HOLDS`."""
    if hold not in HOLDS:
        raise StiffnessError(None, "hold", f"'{hold}' is not one of {', '.join(HOLDS)}")


def parse_wrench_text(mech: Mechanism, text: str, where: str) -> np.ndarray:
    """``fx=..,mz=..`` into a 6-vector [m; f] (thesis order); planar models take fx, fy, mz."""
    w = parse_wrench(mech, text, where, error=LoadError)
    out = np.zeros(6)
    out[[SPATIAL_AXES.index(a) for a in w.axes]] = w.values
    return out


def parse_gravity(mech: Mechanism, text: str, where: str = "--gravity") -> np.ndarray:
    """``0,0,-9.81`` (spatial) or ``0,-9.81`` (planar: in the plane of the analysis)."""
    parts = [p.strip() for p in text.split(",")]
    n = 2 if mech.planar else 3
    if len(parts) != n:
        raise LoadError(None, where, f"'{text}' must be {n} numbers (m/s^2, world axes"
                        f"{', in the plane' if mech.planar else ''}), e.g. {'0,-9.81' if mech.planar else '0,0,-9.81'}")
    try:
        g = np.array([float(p) for p in parts])
    except ValueError:
        raise LoadError(None, where, f"'{text}' is not {n} numbers") from None
    if not np.all(np.isfinite(g)):
        raise LoadError(None, where, f"'{text}' is not finite")
    return np.append(g, 0.0) if mech.planar else g


def parse_torques(mech: Mechanism, text: str, where: str = "--torques") -> dict:
    """``NAME=VALUE,...`` over the joints of the chains."""
    joints = [j.name for c in mech.chains for j in c.joints]
    return parse_assignments(text, joints, where, "joint", LoadError)


def loads_from_text(mech: Mechanism, load: str | None = None, ee_loads: tuple = (), gravity: str | None = None,
                    torques: str | None = None) -> Loads:
    """The loads of the command line (``--load`` or ``--ee1-load``/``--ee2-load``, ``--gravity``,
    ``--torques``), checked against the model."""
    names = list(mech.end_effectors)
    wrenches = {}
    given = [t for t in ee_loads if t]
    if load and given:
        raise LoadError(None, "--load", "give --load, or --ee1-load/--ee2-load, not both")
    if load:
        if len(names) != 1:
            raise LoadError(mech.files, "--load", f"the model has {len(names)} end-effectors: give --ee1-load and "
                            "--ee2-load")
        wrenches[names[0]] = parse_wrench_text(mech, load, "--load")
    for k, text in enumerate(ee_loads):
        if not text:
            continue
        if len(names) != 2:
            raise LoadError(mech.files, f"--ee{k + 1}-load", f"needs a model with two end-effectors (this one has "
                            f"{len(names)}): use --load")
        wrenches[names[k]] = parse_wrench_text(mech, text, f"--ee{k + 1}-load")
    g = parse_gravity(mech, gravity) if gravity else None
    if g is not None:
        check_inertials(mech)
    return Loads(wrenches, g, parse_torques(mech, torques) if torques else {})


def check_loads(mech: Mechanism, loads: Loads) -> None:
    """Loads given from Python: known end-effectors and joints, finite values, inertials for gravity."""
    for ee, w in loads.wrenches.items():
        if ee not in mech.end_effectors:
            known = ", ".join(mech.end_effectors)
            raise LoadError(mech.files, "loads", f"unknown end-effector '{ee}' (known: {known})")
        if np.shape(w) != (6,) or not np.all(np.isfinite(w)):
            raise LoadError(mech.files, "loads", f"the wrench on '{ee}' must be 6 finite numbers [m; f]")
    joints = {j.name for c in mech.chains for j in c.joints}
    for name, v in loads.torques.items():
        if name not in joints:
            raise LoadError(mech.files, "loads", f"unknown joint '{name}' (not a joint of a chain)")
        if not np.isfinite(v):
            raise LoadError(mech.files, "loads", f"the torque on '{name}' is not finite")
    if loads.gravity is not None:
        if np.shape(loads.gravity) != (3,) or not np.all(np.isfinite(loads.gravity)):
            raise LoadError(mech.files, "loads", "gravity must be 3 finite numbers (m/s^2)")
        if mech.planar and abs(loads.gravity[2]) > 0:
            raise LoadError(mech.files, "loads", "gravity must lie in the plane of a planar model (gz = 0)")
        check_inertials(mech)


def moving_links(mech: Mechanism) -> list[tuple[str, int]]:
    """(link, Pinocchio joint) of every moving body: the chains' links and the floating bodies."""
    tree = mech.source.tree
    out = [(tree.joints[j.name].child, j.joint_id) for c in mech.chains for j in c.joints]
    out += [(b.name, b.joint_id) for b in mech.bodies.values() if not b.is_base]
    return out


def check_inertials(mech: Mechanism) -> None:
    """Gravity needs masses: refuse a model none of whose moving links has an ``<inertial>``."""
    massless = [name for name, jid in moving_links(mech) if mech.model.inertias[jid].mass <= 0]
    if len(massless) == len(moving_links(mech)):
        shown = ", ".join(massless[:8]) + (f" and {len(massless) - 8} more" if len(massless) > 8 else "")
        raise LoadError(mech.files, "--gravity", f"no moving link has an <inertial> (mass): {shown}; add "
                        "<inertial> elements to the URDF links")
