"""One named pose of a model under check: the steps (assembly, mobility analysis, stiffness with
the file's settings, the unloaded K: symmetric positive semi-definite) and the quantities an
expectation file may name (``docs/ci-checks.md``), measured from their results with their units.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import PoseError, SingularityError, StiffnessError
from ..kinematics.assembly import assemble
from ..kinematics.jacobians import chain_length, chain_screws, condition_number, mobility
from ..labelled import LabelledMatrix, LabelledVector, is_rotational, twist_unit, unit_of, wrench_unit
from ..model.mechanism import Mechanism
from ..statics.cartesian import stiffness
from ..statics.options import AnalysisOptions
from ..statics.deflection import deflection
from ..statics.pm2e_jacobian import pm2e_jacobian
from .expectations import BLOCKS, ExpectationError, Quantity


#: per-pose checks and the steps each needs to have succeeded
POSE_CHECKS = {"assembly": (), "mobility analysis": ("assembly",), "stiffness": ("assembly",),
               "unloaded K": ("stiffness",)}
#: the step whose result each quantity is measured from
SOURCE = {"mobility": "mobility analysis", "overconstraint": "mobility analysis", "singular": "assembly"}
SYMMETRY_TOL = 1e-9  # relative to the largest |K| entry, for the unloaded K

# ----------------------------------------------------------------------------- analysis


@dataclass(frozen=True)
class Stiffness:
    result: object  # StiffnessResult
    conditions: dict  # chain name -> condition number of its twist matrix


@dataclass
class PoseAnalysis:
    """What was computed at one pose: a result or an error per step."""

    mech: Mechanism
    pose: str
    settings: dict
    results: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)

    def run(self, step: str, fn) -> None:
        if any(n not in self.results for n in POSE_CHECKS.get(step, ())):
            return
        t0 = time.perf_counter()
        try:
            self.results[step] = fn()
        except Exception as exc:  # noqa: BLE001 - one model's problem (or a bug) must not stop the others
            self.errors[step] = exc
        self.seconds[step] = time.perf_counter() - t0

    @property
    def singular(self) -> bool:
        return isinstance(self.errors.get("stiffness"), SingularityError)


def analyse_pose(mech: Mechanism, pose: str, settings: dict, residual_tol: float) -> PoseAnalysis:
    a = PoseAnalysis(mech, pose, settings)
    a.run("assembly", lambda: _assembled(mech, pose, residual_tol))
    a.run("mobility analysis", lambda: mobility(mech, a.results["assembly"]))
    a.run("stiffness", lambda: _stiffness(mech, a.results["assembly"], settings))
    a.run("unloaded K", lambda: _unloaded_eigenvalues(mech, a.results["assembly"], settings))
    return a


def _assembled(mech: Mechanism, pose: str, tol: float):
    cfg = assemble(mech, pose)
    if cfg.residual > tol or cfg.residual_rotation > tol:
        raise PoseError(mech.files, f"pose '{pose}'", f"loop residual {cfg.residual:.3g} m, "
                        f"{cfg.residual_rotation:.3g} rad is above the tolerance {tol:g}")
    return cfg


def _conditions(mech: Mechanism, cfg) -> dict:
    """Chain name -> condition number of its twist matrix, as the analysis forms it."""
    if not mech.is_pm2e:
        return {c.name: condition_number(mech, chain_screws(mech, cfg, c).twists, chain_length(cfg, c))
                for c in mech.chains}
    jac = pm2e_jacobian(mech, cfg)
    out = {name: condition_number(mech, s.twists, chain_length(cfg, s.chain)) for name, s in jac.legs.items()}
    e1, e2 = (cfg.ee[name].translation for name in mech.end_effectors)
    for ks in jac.ee_chains:  # at the scale of the end-effectors' distance, as pm2e.ee_chain_screws does
        out[ks.chain.name] = condition_number(mech, ks.twists, float(np.linalg.norm(e1 - e2)))
    return out


def options_of(settings: dict) -> AnalysisOptions:
    """The analysis of an expectation file's settings: its loading and structural compliance."""
    return AnalysisOptions(loading=settings["loading"], structural=settings["structural"])


def _stiffness(mech: Mechanism, cfg, settings: dict) -> Stiffness:
    conditions = _conditions(mech, cfg)
    return Stiffness(stiffness(mech, cfg, options_of(settings)), conditions)


def _unloaded_eigenvalues(mech: Mechanism, cfg, settings: dict) -> np.ndarray:
    """Eigenvalues of K with ``loading="none"``; raises unless it is symmetric PSD."""
    K = stiffness(mech, cfg, options_of(settings).replace(loading="none")).K.values
    scale = max(float(np.abs(K).max(initial=0.0)), np.finfo(float).tiny)
    asymmetry = float(np.abs(K - K.T).max(initial=0.0)) / scale
    if asymmetry > SYMMETRY_TOL:
        raise StiffnessError(None, None, f"the unloaded K is not symmetric (max |K - K^T| = {asymmetry:.3g} max |K|)")
    eig = np.linalg.eigvalsh((K + K.T) / 2)
    if eig.min(initial=0.0) < -SYMMETRY_TOL * scale:
        raise StiffnessError(None, None, f"the unloaded K is not positive semi-definite (eigenvalue {eig.min():.3g})")
    return eig


# ----------------------------------------------------------------------------- quantities


def block_eigenvalues(K: LabelledMatrix, block: str) -> list[float]:
    """Ascending eigenvalues of the symmetric part of K's rotation or translation diagonal block."""
    idx = [i for i, a in enumerate(K.rows) if is_rotational(a) == (block == "rotation")]
    if not idx:
        raise ExpectationError(None, None, f"K has no {block} axes (axes: {' '.join(K.rows)})")
    sub = K.values[np.ix_(idx, idx)]
    return [float(v) for v in np.linalg.eigvalsh((sub + sub.T) / 2)]


def deflection_under_load(mech: Mechanism, result, load: dict | None) -> LabelledVector:
    """The twist ``K^-1 w`` (rad, m at the reference point) of a small external wrench ``w``
    (:func:`pm2e_pin.deflection.deflection`); a singular K is a problem here, not a warning."""
    if not load:
        raise ExpectationError(None, None, "a deflection needs a load: add load = { AXIS = VALUE, ... } (N, N m) "
                               "to the pose's table or the top of the file")
    axes = result.K.rows
    _known_axes(load, axes)
    d = deflection(mech, result, LabelledVector(np.array([float(load.get(a, 0.0)) for a in axes]), axes))
    if d.pseudo_inverse:
        raise StiffnessError(None, None, f"no unique deflection: {d.warning}")
    return d.twist


def _known_axes(labels, axes) -> None:
    for a in labels:
        if a not in axes:
            raise ExpectationError(None, None, f"unknown axis '{a}' (axes: {' '.join(axes)})")


def measure(a: PoseAnalysis, q: Quantity):
    """The value of quantity ``q`` at the analysed pose (see docs/ci-checks.md)."""
    if q.kind == "singular":
        return a.singular
    if q.kind in ("mobility", "overconstraint"):
        m = a.results["mobility analysis"]
        return int(m.dof if q.kind == "mobility" else m.redundant)
    st = a.results["stiffness"]
    K = st.result.K
    if q.kind == "condition_number":
        return max(st.conditions.values())
    if q.kind == "min_rotational_stiffness":
        return block_eigenvalues(K, "rotation")[0]
    if q.kind == "min_translational_stiffness":
        return block_eigenvalues(K, "translation")[0]
    if q.kind == "eigenvalues":
        return block_eigenvalues(K, q.labels[0])
    _known_axes(q.labels, K.rows)
    if q.kind == "K":
        return K[q.labels]
    if q.kind == "wrench":
        return st.result.wrench[q.labels[0]]
    return deflection_under_load(a.mech, st.result, a.settings["load"])[q.labels[0]]


def unit(q: Quantity) -> str:
    if q.kind == "K":
        return unit_of(*q.labels)
    if q.kind == "wrench":
        return wrench_unit(q.labels[0])
    if q.kind == "deflection":
        return twist_unit(q.labels[0])
    if q.kind == "eigenvalues":
        return "N m/rad" if q.labels[0] == "rotation" else "N/m"
    return {"min_rotational_stiffness": "N m/rad", "min_translational_stiffness": "N/m"}.get(q.kind, "")


def all_quantities(axes: tuple[str, ...], with_load: bool) -> list[Quantity]:
    """Every quantity ``--update`` writes for a pose."""
    qs = [Quantity("mobility"), Quantity("overconstraint"), Quantity("condition_number")]
    qs += [Quantity("K", (r, c)) for r in axes for c in axes] + [Quantity("wrench", (a,)) for a in axes]
    qs += [Quantity("eigenvalues", (b,)) for b in BLOCKS]
    qs += [Quantity("min_rotational_stiffness"), Quantity("min_translational_stiffness")]
    return qs + ([Quantity("deflection", (a,)) for a in axes] if with_load else [])


def real_numbers(v) -> list:
    """The real numbers of a value (none for integers and booleans)."""
    if isinstance(v, (bool, int)):
        return []
    return list(v) if isinstance(v, list) else [v]
