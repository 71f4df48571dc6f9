"""``pm2e check``: validate model files and compare them with their expectation files.

For every model: the XML and the pm2e extension are well formed and consistent with the tree,
the tree loads in Pinocchio and in yourdfpy and its chains are identified (check ``model``).
At every named pose (checks ``assembly``, ``mobility analysis``,
``stiffness``, ``unloaded K``): the
mechanism assembles with a loop residual below the tolerance; its mobility and overconstraint
are computed; K is computable with the file's loading, and the chains' twist matrices are not
near-singular (their condition numbers are flagged above a threshold); K without the loading
term is symmetric positive semi-definite. Then every expectation of the pose is compared
(one check per quantity, :mod:`pm2e_pin.expectations`).

Each check gives one :class:`Outcome`; the text summary, the JSON, the JUnit XML
(:mod:`pm2e_pin.junit`) and the pytest plugin (:mod:`pm2e_pin.pytest_plugin`) all report
these. One model's problems never stop the others from being checked.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import ModelError, Pm2eError, PoseError, SingularityError, StiffnessError, printable
from ..files import already_written, check_outputs, write_atomic
from ..formats import load_mechanism
from ..kinematics.assembly import assemble
from ..kinematics.jacobians import chain_length, chain_screws, condition_number, mobility
from ..labelled import LabelledMatrix, LabelledVector, is_rotational, twist_unit, unit_of, wrench_unit
from ..model.mechanism import Mechanism
from ..statics.cartesian import stiffness
from ..statics.deflection import deflection
from ..statics.pm2e_jacobian import pm2e_jacobian
from .expectations import BLOCKS, ExpectationError, ExpectationFile, Quantity, empty_file, read_expectations, signed_off
from .outcome import FAIL, PASS, SKIP, ModelReport, Outcome

MODEL_SUFFIXES = (".urdf", ".xml")
EXPECTATION_SUFFIX = ".expect.toml"
#: per-pose checks and the steps each needs to have succeeded
POSE_CHECKS = {"assembly": (), "mobility analysis": ("assembly",), "stiffness": ("assembly",),
               "unloaded K": ("stiffness",)}
#: the step whose result each quantity is measured from
SOURCE = {"mobility": "mobility analysis", "overconstraint": "mobility analysis", "singular": "assembly"}
SYMMETRY_TOL = 1e-9  # relative to the largest |K| entry, for the unloaded K
ROUND_OFF = 1e-10  # relative to the largest value of a kind: what round-off may reach (--update)


def expectation_path(model) -> Path:
    """The expectation file beside a model: ``m.urdf`` -> ``m.expect.toml``,
    ``ur10.pm2e.xml`` -> ``ur10.pm2e.expect.toml``."""
    return Path(model).with_suffix(EXPECTATION_SUFFIX)


def problem_text(exc: BaseException, model: str, pose: str | None = None) -> str:
    """An error as one line, without the parts the outcome line already names."""
    if not isinstance(exc, Pm2eError):
        return _one_line(f"internal error ({type(exc).__name__}: {exc}); please report it")
    parts = [printable(exc.file) if exc.file and model not in exc.file else None,
             None if exc.element == f"pose '{pose}'" else exc.element, exc.problem]
    return _one_line(": ".join(p for p in parts if p))


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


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


def _stiffness(mech: Mechanism, cfg, settings: dict) -> Stiffness:
    conditions = _conditions(mech, cfg)
    return Stiffness(stiffness(mech, cfg, settings["loading"], structural=settings["structural"]), conditions)


def _unloaded_eigenvalues(mech: Mechanism, cfg, settings: dict) -> np.ndarray:
    """Eigenvalues of K with ``loading="none"``; raises unless it is symmetric PSD."""
    K = stiffness(mech, cfg, "none", structural=settings["structural"]).K.values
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


# ----------------------------------------------------------------------------- checking


def check_model(model, expect=None, update: bool = False, label: str | None = None) -> ModelReport:
    """Check one model file against ``expect`` (default: the expectation file beside it, if any).

    ``update``: write the current values into the expectation file (``expect`` or the one
    beside the model), keeping its settings and the form of its entries, then check against it.
    ``label`` names the model in the outcomes (default: the path as given).
    """
    path = Path(expect) if expect is not None else expectation_path(model)
    used = expect is not None or path.exists() or path.is_symlink()  # a directory there is an error, not absent
    report = ModelReport(label or str(model), str(path) if used or update else None)
    expectations, problem = _read_expectation_file(path, used, update)
    mech = _load(report, str(model))
    if problem is not None:
        report.add(None, "expectation file", FAIL, problem_text(problem, report.model))
    if mech is None or (problem is not None and update):  # never overwrite a file that cannot be read
        return report
    if update and dropped_poses(mech, expectations):  # nor drop a table of the user's
        report.add(None, "expectation file", FAIL, str(refusal_to_drop(mech, expectations, path)))
        return report
    settings = expectations.settings
    analyses = [analyse_pose(mech, p, expectations.for_pose(p).settings, settings["residual_tol"])
                for p in mech.poses]
    if update:
        expectations = _write_update(report, mech, expectations, analyses, path)
    _check_expectation_file(report, mech, expectations)
    for a in analyses:
        report.outcomes += pose_outcomes(report.model, a, expectations, settings["near_singular"])
    return report


def _read_expectation_file(path: Path, used: bool, update: bool) -> tuple[ExpectationFile, ExpectationError | None]:
    if not used or (update and not path.is_file()):
        return empty_file(), None
    try:
        return read_expectations(path), None
    except ExpectationError as exc:
        return empty_file(), exc


def _load(report: ModelReport, model: str) -> Mechanism | None:
    t0 = time.perf_counter()
    try:
        mech = load_mechanism(model)
        _load_in_yourdfpy(mech)
    except Exception as exc:  # noqa: BLE001 - a bug must not stop the other models either
        report.add(None, "model", FAIL, problem_text(exc, report.model), seconds=time.perf_counter() - t0)
        return None
    kind = "planar" if mech.planar else "spatial"
    chains = f"{len(mech.chains)} chain(s) ({', '.join(c.name for c in mech.chains)})"
    warning = "" if mech.poses else "no named pose: nothing is checked at a pose"
    report.add(None, "model", PASS, f"{mech.name}: {kind}, {chains}, end-effector(s) {', '.join(mech.end_effectors)}, "
               f"{len(mech.poses)} named pose(s); loads in Pinocchio and yourdfpy",
               warning=warning, seconds=time.perf_counter() - t0)
    return mech


def _load_in_yourdfpy(mech: Mechanism) -> None:
    """A native file loads in yourdfpy as it is; an imported one (MJCF, Gepetto, xacro) as the tree it became."""
    import yourdfpy
    if mech.source.imported:
        import io
        try:
            robot = yourdfpy.URDF.load(io.StringIO(mech.source.urdf_xml), build_scene_graph=False, load_meshes=False)
        except Exception as exc:  # noqa: BLE001 - yourdfpy's own exceptions vary
            raise ModelError(mech.file, None, f"yourdfpy cannot load the imported tree ({type(exc).__name__}: {exc})") \
                from None
        return
    try:
        robot = yourdfpy.URDF.load(mech.file, build_scene_graph=False, load_meshes=False)
        valid = robot.validate()
    except Exception as exc:  # noqa: BLE001 - yourdfpy's own exceptions vary
        raise ModelError(mech.file, None, f"yourdfpy cannot load it ({type(exc).__name__}: {exc})") from None
    if not valid:
        raise ModelError(mech.file, None, "yourdfpy loads it but does not validate it")


def _check_expectation_file(report: ModelReport, mech: Mechanism, ef: ExpectationFile) -> None:
    if ef.path is None:
        return
    unknown = [p for p in ef.poses if p not in mech.poses]
    if unknown:
        report.add(None, "expectation file", FAIL, f"{ef.path}: pose(s) {', '.join(unknown)} are not named poses "
                   f"of the model (named poses: {', '.join(mech.poses)})")
        return
    n = sum(len(p.expectations) for p in ef.poses.values())
    if n == 0:
        how = (f"write them with `{update_command(report.model, ef.path)}`, review the file and commit it"
               if mech.poses else "the model has no named pose to check: add a <pm2e:pose>")
        report.add(None, "expectation file", FAIL, f"{ef.path}: no expectations, so nothing would be checked; {how}")
        return
    report.add(None, "expectation file", PASS, f"{ef.path}: {n} expectations at {len(ef.poses)} poses")


def dropped_poses(mech: Mechanism, ef: ExpectationFile) -> list[str]:
    """The poses of an expectation file that the model does not name: --update would drop their tables."""
    return [p for p in ef.poses if p not in mech.poses]


def refusal_to_drop(mech: Mechanism, ef: ExpectationFile, path) -> Pm2eError:
    """Why --update does not rewrite an expectation file with tables of poses the model does not name."""
    dropped = dropped_poses(mech, ef)
    tables = ", ".join(f"[pose.{p}]" for p in dropped)
    named = f"named poses: {', '.join(mech.poses)}" if mech.poses else "it names no pose"
    return Pm2eError(str(path), tables, f"{'is not a named pose' if len(dropped) == 1 else 'are not named poses'} "
                     f"of {mech.files} ({named}): --update would drop {'its table' if len(dropped) == 1 else 'them'}, "
                     "so nothing was written (rename or remove the table)")


def refuse_to_drop_poses(models, expect) -> None:
    """``pm2e check --update``: refuse, before any file is written, an expectation file with a table of a
    pose its model does not name (a file or model that cannot be read is left to check_model to report)."""
    for model in models:
        path = Path(expect) if expect is not None else expectation_path(model)
        if not path.is_file():
            continue
        try:
            ef, mech = read_expectations(path), load_mechanism(str(model))
        except Exception:  # noqa: BLE001 - check_model reports it, as one failing check
            continue
        if dropped_poses(mech, ef):
            raise refusal_to_drop(mech, ef, path)


def update_command(model: str, expect: str) -> str:
    """The command that writes the expectation file ``expect`` of ``model``."""
    option = "" if Path(expect) == expectation_path(model) else f" --expect {expect}"
    return f"pm2e check {model}{option} --update"


def pose_outcomes(model: str, a: PoseAnalysis, ef: ExpectationFile, near_singular: float) -> list[Outcome]:
    expected = ef.for_pose(a.pose).expectations
    expects_singular = any(e.quantity.kind == "singular" and e.value is True for e in expected)
    out = [_step_outcome(model, a, step, expects_singular, near_singular) for step in POSE_CHECKS]
    return out + [_expectation_outcome(model, a, e) for e in expected]


def _step_outcome(model: str, a: PoseAnalysis, step: str, expects_singular: bool, near_singular: float) -> Outcome:
    seconds = a.seconds.get(step, 0.0)
    if step in a.errors:
        text = problem_text(a.errors[step], model, a.pose)
        if step == "stiffness" and expects_singular and a.singular:
            return Outcome(model, a.pose, step, PASS, f"singular, as expected ({text})", seconds=seconds)
        return Outcome(model, a.pose, step, FAIL, text, seconds=seconds)
    if step not in a.results:
        why = "the pose is singular" if a.singular else f"needs {', '.join(POSE_CHECKS[step])}"
        return Outcome(model, a.pose, step, SKIP, f"not checked ({why})")
    detail, warning = _step_summary(step, a.results[step], a.settings, near_singular)
    return Outcome(model, a.pose, step, PASS, detail, warning=warning, seconds=seconds)


def _step_summary(step: str, result, settings: dict, near_singular: float) -> tuple[str, str]:
    if step == "assembly":
        return f"residual {result.residual:.2g} m, {result.residual_rotation:.2g} rad", ""
    if step == "mobility analysis":
        over = f", overconstraint {result.redundant} of {result.constraints} constraints" if result.redundant else ""
        return f"mobility {result.dof}{over}", ""
    if step == "unloaded K":
        return "unloaded K symmetric PSD", ""
    options = settings["loading"] + ("" if settings["structural"] else ", no structural compliance")
    constrained = getattr(result.result, "constrained", ())
    if constrained:
        options += f"; on {' '.join(result.result.K.rows)}, {' '.join(constrained)} constrained"
    if not result.conditions:
        return f"K ({options})", ""
    chain, cond = max(result.conditions.items(), key=lambda kv: kv[1])
    warning = (f"near-singular: chain '{chain}' has condition number {cond:.3g} (threshold {near_singular:g})"
               if cond > near_singular else "")
    return f"K ({options}), condition number {cond:.3g} (chain '{chain}')", warning


def _expectation_outcome(model: str, a: PoseAnalysis, e) -> Outcome:
    q = e.quantity
    source = SOURCE.get(q.kind, "stiffness")
    if source not in a.results:
        return Outcome(model, a.pose, q.key, SKIP, f"not checked (needs {source})")
    try:
        actual = measure(a, q)
    except Exception as exc:  # noqa: BLE001 - a Pm2eError, or a bug reported as one line
        return Outcome(model, a.pose, q.key, FAIL, problem_text(exc, model, a.pose))
    u = unit(q)
    values = {"expected": e.value, "min": e.minimum, "max": e.maximum, "actual": actual, "unit": u}
    if not all(math.isfinite(x) for x in _elements(actual)):
        return Outcome(model, a.pose, q.key, FAIL, f"the value is not finite ({_fmt(actual)}): not compared",
                       values=values)
    if isinstance(e.value, float):
        values["tolerance"] = e.tolerance(e.value)
    if e.problem(actual) is None:
        return Outcome(model, a.pose, q.key, PASS, _with_unit(_fmt(actual), u), values=values)
    detail = f"expected {_expected_text(e, u)}, actual {_with_unit(_fmt(actual), u)}{_tolerance_text(e, u)}"
    return Outcome(model, a.pose, q.key, FAIL, detail, values=values)


def _fmt(v) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v) if isinstance(v, int) else f"{v:.10g}"


def _with_unit(text: str, u: str) -> str:
    return f"{text} {u}" if u else text


def _expected_text(e, u: str) -> str:
    if e.value is not None:
        return _with_unit(_fmt(e.value), u)
    bounds = [f">= {_with_unit(_fmt(e.minimum), u)}" if e.minimum is not None else "",
              f"<= {_with_unit(_fmt(e.maximum), u)}" if e.maximum is not None else ""]
    return " and ".join(b for b in bounds if b)


def _tolerance_text(e, u: str) -> str:
    if isinstance(e.value, float):
        return f", tolerance {_with_unit(f'{e.tolerance(e.value):.3g}', u)} (rtol {e.rtol:g}, atol {e.atol:g})"
    if isinstance(e.value, tuple):
        return f", tolerance per element max(atol {e.atol:g}, rtol {e.rtol:g} |value|)"
    return ""


# ----------------------------------------------------------------------------- --update


def signed_values(a: PoseAnalysis) -> dict | None:
    """Quantity key -> current value at the pose, for sign-off (None: the pose did not compute)."""
    if a.singular:
        return {"singular": True}
    if "stiffness" not in a.results or a.errors.get("mobility analysis"):
        return None
    axes = a.results["stiffness"].result.K.rows
    values = {}
    for q in all_quantities(axes, bool(a.settings["load"])):
        if SOURCE.get(q.kind, "stiffness") not in a.results:
            continue  # e.g. the mobility of a model kind that has no mobility analysis
        try:
            values[q.key] = measure(a, q)
        except Pm2eError:
            continue  # e.g. a deflection where K is singular: not written
    return _signed_entries(values, a.settings)


def _signed_entries(values: dict, settings: dict) -> dict:
    """The entries ``--update`` writes. A value whose tolerance max(atol, rtol |v|) lies below the
    round-off of its kind (ROUND_OFF of the largest |value| of K, of the wrench, of the deflection,
    or of one list) is written with that round-off as its own atol, and as 0.0 if it is no larger,
    so that the file also passes where the last digits come out differently."""
    def family(key):
        return key if isinstance(values[key], list) else key.split("[")[0]
    scale = {}
    for key, v in values.items():
        scale[family(key)] = max([scale.get(family(key), 0.0)] + [abs(x) for x in _elements(v)])
    out = {}
    for key, v in values.items():
        elements = _elements(v)
        noise = ROUND_OFF * scale[family(key)]
        if not elements or noise <= max(settings["atol"], settings["rtol"] * min(abs(x) for x in elements)):
            out[key] = v
            continue
        atol = _round_up(noise)
        clean = [0.0 if abs(x) <= atol else x for x in elements]
        out[key] = {"value": clean if isinstance(v, list) else clean[0], "atol": atol}
    return out


def _elements(v) -> list:
    """The real numbers of a value (none for integers and booleans)."""
    if isinstance(v, (bool, int)):
        return []
    return list(v) if isinstance(v, list) else [v]


def _round_up(x: float) -> float:
    """``x`` rounded up to one significant digit (2.46e-8 -> 3e-8)."""
    e = math.floor(math.log10(x))
    return math.ceil(x / 10 ** e) * 10.0 ** e


def _write_update(report: ModelReport, mech: Mechanism, old: ExpectationFile, analyses, path: Path):
    """Write the signed-off values (atomically: the old file stays whole until the new one is
    complete). A pose that does not compute keeps its old table unchanged."""
    values = {a.pose: signed_values(a) for a in analyses}
    failed = [p for p, v in values.items() if v is None]
    kept = [p for p in failed if p in old.poses]
    header = [f"pm2e check expectations for {Path(report.model).name} ({mech.name}).",
              f"Written by `pm2e check --update` (pm2e-pin {__version__}): the values computed now, for sign-off.",
              "Review the differences, then commit. Format: docs/ci-checks.md."]
    header += [f"Pose '{p}' did not assemble or K was not computable: its table "
               + ("is kept from the previous file, unchanged." if p in kept else "is not written.") for p in failed]
    try:
        write_atomic(path, signed_off(old, values, header), "expectation file")
    except Pm2eError as exc:
        report.add(None, "expectation file", FAIL, problem_text(exc, report.model))
        return old
    report.written = str(path)
    report.kept = kept
    report.expectation_file = str(path)
    return read_expectations(path)  # what a later check reads: the writer must round-trip


# ----------------------------------------------------------------------------- output


def summary_lines(report: ModelReport) -> list[str]:
    """One line per model and pose. A failing check has a line of its own; the same problem at
    several poses (e.g. a model kind the analysis does not cover) is one line naming them all."""
    lines = [_tagged(o.status, o.line, o.warning) for o in report.outcomes if o.pose is None]
    poses = list(dict.fromkeys(o.pose for o in report.outcomes if o.pose is not None))
    failures = [o for o in report.outcomes if o.status == FAIL and o.pose is not None]
    shown = set()
    for pose in poses:
        outcomes = [o for o in report.outcomes if o.pose == pose]
        if not any(o.status == FAIL for o in outcomes):
            lines.append(_pose_line(report.model, pose, outcomes))
        for o in (o for o in outcomes if o.status == FAIL and (o.check, o.detail) not in shown):
            shown.add((o.check, o.detail))
            same = [f"'{x.pose}'" for x in failures if (x.check, x.detail) == (o.check, o.detail)]
            where = f"pose {same[0]}" if len(same) == 1 else f"poses {', '.join(same)}"
            lines.append(f"FAIL  {report.model}: {where}: {o.check}: {o.detail}")
    if report.written:
        kept = (f" (pose{'s' if len(report.kept) > 1 else ''} {', '.join(repr(p) for p in report.kept)} did not "
                "compute: kept unchanged)" if report.kept else "")
        lines.append(f"wrote {report.written}{kept}")
    return lines


def _tagged(status: str, text: str, warning: str = "") -> str:
    if status == FAIL:
        return f"FAIL  {text}"
    return f"warn  {text}; {warning}" if warning else f"ok    {text}"


def _pose_line(model: str, pose: str, outcomes: list) -> str:
    parts = [o.detail if o.status == PASS else f"{o.check} not checked" for o in outcomes if o.check in POSE_CHECKS]
    n = sum(1 for o in outcomes if o.check not in POSE_CHECKS)
    parts.append(f"{n} expectation{'' if n == 1 else 's'} met" if n else "no expectations")
    warnings = "; ".join(o.warning for o in outcomes if o.warning)
    return _tagged(PASS, f"{model}: pose '{pose}': " + "; ".join(parts), warnings)


def totals_line(reports: list) -> str:
    counts = {s: sum(o.status == s for r in reports for o in r.outcomes) for s in (PASS, FAIL, SKIP)}
    failing = sum(not r.ok for r in reports)
    return (f"pm2e check: {len(reports)} model(s), {failing} failing; {counts[PASS]} checks passed, "
            f"{counts[FAIL]} failed, {counts[SKIP]} not checked")


def report_json(reports: list) -> dict:
    def outcome(o: Outcome) -> dict:
        d = asdict(o)
        del d["model"]
        return d
    return {"ok": all(r.ok for r in reports),
            "models": [{"model": r.model, "ok": r.ok, "expectation_file": r.expectation_file, "written": r.written,
                        "kept": r.kept, "checks": [outcome(o) for o in r.outcomes]} for r in reports]}


def add_check_arguments(p) -> None:
    p.add_argument("models", nargs="+", metavar="MODEL",
                   help="model files: URDFs with pm2e elements, or <pm2e:extension> sidecars")
    p.add_argument("--expect", metavar="FILE", help="the expectation file (TOML) of the one MODEL; default: "
                   "MODEL.expect.toml beside each model, where there is one")
    p.add_argument("--update", action="store_true", help="write the current values into the expectation file "
                   "(keeping its settings, tolerances and bounds) for sign-off, then check against it")
    p.add_argument("--junit-xml", metavar="OUT.xml",
                   help="also write JUnit XML: one test case per model x pose x check")
    p.add_argument("--json", action="store_true", help="one JSON object instead of the summary")


def run_check(args) -> int:
    """``pm2e check``: 0 if every check of every model passed, 1 otherwise."""
    from .junit import write_junit_xml
    if args.expect and len(args.models) > 1:
        raise Pm2eError(None, "--expect", "names the expectation file of one model; for several models, put "
                        "MODEL.expect.toml beside each")
    if args.junit_xml:
        check_outputs([("--junit-xml", args.junit_xml)], [("a model file", m) for m in args.models] +
                      [("an expectation file", str(Path(args.expect) if args.expect else expectation_path(m)))
                       for m in args.models])
    if args.update:
        refuse_to_drop_poses(args.models, args.expect)
    reports = [_checked(m, args.expect, args.update) for m in args.models]
    junit_problem = None
    if args.junit_xml:
        try:
            write_junit_xml(reports, args.junit_xml)
        except Pm2eError as exc:
            junit_problem = exc
    if args.json:
        print(json.dumps(json_safe(report_json(reports)), indent=2, allow_nan=False))
    else:
        for r in reports:
            print("\n".join(summary_lines(r)))
        print(totals_line(reports))
    if junit_problem is not None:  # the summary above is complete; the report could not be written
        raise already_written(junit_problem, [r.written for r in reports if r.written])
    return 0 if all(r.ok for r in reports) else 1


def _checked(model, expect, update) -> ModelReport:
    """check_model, with a bug reported as one failing check instead of stopping the others."""
    try:
        return check_model(model, expect, update)
    except Exception as exc:  # noqa: BLE001 - one model's problem (or a bug) must not stop the others
        report = ModelReport(str(model), expect)
        report.add(None, "model", FAIL, problem_text(exc, report.model))
        return report


def json_safe(value):
    """Plain JSON values (RFC 8259): numpy numbers as Python ones, and a number that is not
    finite as null (the outcome that holds it has failed and says so in its detail)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
