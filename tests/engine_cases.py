"""The regression fixture of the analysis engine (``tests/fixtures/engine/``): which models, poses
and cases it holds, and how a pose and a case are computed again.

Shared by ``scripts/make_engine_fixture.py``, which wrote the fixture with the code of the day
before the engine was rewritten, and ``tests/statics/test_engine_fixture.py``, which recomputes
every case with the code of now and compares. Only the package's public API is used here
(``load_mechanism``, ``assemble``, ``stiffness``, ``Loads``), so that the fixture outlives the
engine it was made by.

A case is a loading variant (``thesis``, ``exact``, ``none``), the loads (none; a wrench on every
end-effector; gravity on a copy of the model with masses), who holds the pose against them
(``actuators``, the default, or ``fixture``) and whether structural compliance is on (a model
whose K is refused with it, chains with constrained directions and no structural element, also
gets every case without it: the only way it has numbers).
"""
from __future__ import annotations

import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from conftest import MODELS, ROOT
from support import with_inertials

import pm2e_pin
from pm2e_pin.cli.common import parse_joint_stiffness
from pm2e_pin.errors import Pm2eError
from pm2e_pin.model.poses import Pose

FIXTURE = ROOT / "tests" / "fixtures" / "engine"
INDEX = FIXTURE / "index.json"

VARIANTS = ("thesis", "exact", "none")
LOADS = ("none", "wrench", "gravity")
HOLDS = ("actuators", "fixture")

#: options a model needs to load: Gepetto's URDF says nothing of its motors' stiffness (the README's example)
JOINT_STIFFNESS = {"three_rps_gepetto/robot.urdf": "leg1_p=5000,leg2_p=5000,leg3_p=5000"}


# ----------------------------------------------------------------------------- the models


@dataclass(frozen=True)
class BundledModel:
    """A model file of ``models/`` (``path`` relative to it) and how it is loaded."""

    path: str

    @property
    def name(self) -> str:
        """The fixture's name of the model: ``three_rps.mjcf``, ``three_rps_gepetto-robot``."""
        return re.sub(r"\.(urdf|xml)$", "", self.path).replace("/", "-")

    def load(self, models: Path = MODELS):
        text = JOINT_STIFFNESS.get(self.path)
        return pm2e_pin.load_mechanism(models / self.path,
                                       joint_stiffness=parse_joint_stiffness(text) if text else None)

    def load_heavy(self, folder: Path):
        """The model with masses on its links, for gravity (:func:`heavy_copy`)."""
        return self.load(heavy_copy(folder))


def bundled_models() -> list[BundledModel]:
    """Every model file the package ships: the URDFs, MJCF files and sidecars of ``models/`` and
    the URDFs of its folders (Gepetto's format)."""
    files = [p for p in MODELS.iterdir() if p.suffix in (".urdf", ".xml")]
    files += list(MODELS.glob("*/*.urdf"))
    return [BundledModel(p.relative_to(MODELS).as_posix()) for p in sorted(files)]


def heavy_copy(folder: Path) -> Path:
    """A copy of ``models/`` under ``folder`` in which every URDF link but the base has an inertial
    (:func:`support.with_inertials`, deterministic); the other files are copied as they are, so
    that the sidecars name the copies of their models. Returns the folder of the copy. A model
    outside ``models/`` (the UR10 of example-robot-data) keeps its own masses; the MJCF importer
    reads none (its gravity cases are refused)."""
    out = folder / "heavy"
    if out.exists():
        return out
    for src in sorted(MODELS.rglob("*")):
        dst = out / src.relative_to(MODELS)
        if src.is_dir():
            dst.mkdir(parents=True, exist_ok=True)
        elif src.suffix == ".urdf":
            dst.parent.mkdir(parents=True, exist_ok=True)
            with_inertials(src, dst.parent)
        else:
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(src, dst)
    return out


# ----------------------------------------------------------------------------- the cases


@dataclass(frozen=True)
class Case:
    """What is computed at a pose: ``pm2e_pin.stiffness(mech, cfg, variant, structural=..., loads=...,
    hold=...)`` with the loads named by ``load`` (:func:`loads_of`)."""

    variant: str
    load: str = "none"
    hold: str = "actuators"
    structural: bool = True

    @property
    def key(self) -> str:
        """``thesis/none``, ``exact/wrench/fixture``, ``none/gravity/actuators/no-structural``."""
        parts = [self.variant, self.load] + ([self.hold] if self.load != "none" else [])
        return "/".join(parts + ([] if self.structural else ["no-structural"]))

    @classmethod
    def from_key(cls, key: str) -> "Case":
        parts = key.split("/")
        structural = parts[-1] != "no-structural"
        parts = parts if structural else parts[:-1]
        return cls(parts[0], parts[1], parts[2] if len(parts) > 2 else "actuators", structural)


def cases_of(structural: tuple = (True,)) -> list[Case]:
    """Every case, with structural compliance on and/or off (``structural``)."""
    out = []
    for on in structural:
        for variant in VARIANTS:
            out.append(Case(variant, "none", "actuators", on))
            out += [Case(variant, load, hold, on) for load in LOADS[1:] for hold in HOLDS]
    return out


def loads_of(mech, case: Case, wrench: np.ndarray, gravity: np.ndarray):
    """The loads of ``case``: ``wrench`` on every end-effector, or ``gravity``."""
    if case.load == "wrench":
        return pm2e_pin.Loads({ee: wrench for ee in mech.end_effectors})
    if case.load == "gravity":
        return pm2e_pin.Loads(gravity=gravity)
    return None


def compute(mech, cfg, case: Case, loads) -> dict | str:
    """The case at ``cfg``: the result's arrays (K, its elastic part, the wrench on all axes: a
    model that declares directions gives its K as a block of these; ``q_case`` the joint values of
    the result's configuration), or the class name of the error that refuses it."""
    try:
        r = pm2e_pin.stiffness(mech, cfg, case.variant, structural=case.structural, loads=loads, hold=case.hold)
    except Pm2eError as exc:
        return type(exc).__name__
    full = getattr(r, "full", r)
    return {"K": full.K.values, "rows": tuple(full.K.rows), "wrench": full.wrench.values,
            "elastic": full.elastic_part.values, "q_case": np.asarray(r.configuration.q, dtype=float),
            "declared": tuple(r.K.rows), "K_declared": r.K.values}


# ----------------------------------------------------------------------------- the poses


def placements(mech, cfg) -> np.ndarray:
    """The end-effector placements of ``cfg`` (model order) as n_ee x 4 x 4."""
    return np.array([cfg.ee[ee].homogeneous for ee in mech.end_effectors])


def assemble(mech, base: str, ee: np.ndarray | None, starts: dict):
    """A recorded pose: the named pose ``base`` (``ee`` None), or the end-effector placements
    ``ee`` (n_ee x 4 x 4) reached from it. ``starts`` caches the named poses' configurations."""
    if base not in starts:
        starts[base] = pm2e_pin.assemble(mech, base)
    if ee is None:
        return starts[base]
    pose = Pose({name: pin.SE3(M[:3, :3].copy(), M[:3, 3].copy()) for name, M in zip(mech.end_effectors, ee)})
    return pm2e_pin.assemble(mech, pose, start=starts[base])


def joint_difference(mech, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """q - q_ref in the tangent space (quaternions by their rotation), revolute joints wrapped to
    (-pi, pi]: the same configuration written with another turn or quaternion sign gives zero."""
    model = mech.model
    d = pin.difference(model, q_ref, q)
    for joint in model.joints[1:]:
        if joint.nv == 1 and joint.shortname().startswith("JointModelR"):
            d[joint.idx_v] = (d[joint.idx_v] + np.pi) % (2 * np.pi) - np.pi
    return d


# ----------------------------------------------------------------------------- the comparison

TOLERANCE = 1e-10  # of max |K| (K and its elastic part), of max |wrench|, in rad or m (q)


class Fixture:
    """One model's fixture: its index entry and arrays; ``case(p, c)`` the recorded outcome of case
    ``c`` at pose ``p``, as :func:`compute` gives it (a dict of arrays, or the refusal's class)."""

    def __init__(self, name: str, index: dict):
        self.entry = index["models"][name]
        self.refusals = index["refusals"]
        with np.load(FIXTURE / self.entry["data"]) as data:
            self.arrays = {k: data[k] for k in data.files}
        self.decoded = {}
        self.cases = [Case.from_key(k) for k in self.entry["cases"]]
        self.names = self.entry["named_poses"]
        self.bases = self.names + self.entry["random_bases"]

    def array(self, key: str) -> np.ndarray:
        """An array of the model's file (``K.3``: K of case 3 at every pose), decoded: one stored as
        its bits XOR those of another array (the index's ``xor``) XORed back."""
        if key not in self.decoded:
            stored, ref = self.arrays[key], self.entry["xor"].get(key)
            self.decoded[key] = stored if ref is None else \
                (stored.view(np.int64) ^ self.array(ref).view(np.int64)).view(np.float64)
        return self.decoded[key]

    def pose(self, p: int) -> tuple[str, np.ndarray | None]:
        """(the named pose, the placements or None) of pose ``p``: the named poses come first."""
        return self.bases[p], None if p < len(self.names) else self.array("ee")[p]

    def case(self, p: int, c: int) -> dict | str:
        """Case ``c`` at pose ``p``: the class name of the error that refused it, or its arrays."""
        k = self.arrays["refused"][p, c]
        if k >= 0:
            return self.refusals[k]
        out = {what: self.array(f"{what}.{c}")[p] for what in ("K", "elastic", "wrench", "q_case")}
        return dict(out, rows=tuple(self.entry["rows"]))


def deviations(mech, got: dict, fix: dict, force_scale: float) -> dict:
    """How far a computed case is from the fixture's: K and its elastic part relative to their
    max |.|, the wrench to its max |.| or, for a wrench about zero, to the model's ``force_scale``
    (the force that deflects it by its size), the configuration's joint values in rad or m, and K
    on the declared directions (the result's K of a model that declares them) relative to the
    block of the fixture's K."""
    def relative(a, b, floor=0.0):
        return float(np.abs(a - b).max() / max(np.abs(b).max(), floor, np.finfo(float).tiny))
    keep = [fix["rows"].index(a) for a in got["declared"]]
    return {"K": relative(got["K"], fix["K"]), "elastic": relative(got["elastic"], fix["elastic"]),
            "wrench": relative(got["wrench"], fix["wrench"], force_scale),
            "q": float(np.abs(joint_difference(mech, got["q_case"], fix["q_case"])).max()),
            "declared K": relative(got["K_declared"], fix["K"][np.ix_(keep, keep)])}
