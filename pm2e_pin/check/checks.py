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
from pathlib import Path


from ..errors import ModelError, Pm2eError
from ..files import already_written, check_outputs
from ..formats import load_mechanism
from ..model.mechanism import Mechanism
from .expectations import ExpectationError, ExpectationFile, empty_file, read_expectations
from .outcome import FAIL, PASS, SKIP, ModelReport, Outcome, problem_text
from .pose_analysis import POSE_CHECKS, SOURCE, PoseAnalysis, analyse_pose, measure, real_numbers, unit
from .summary import json_safe, report_json, summary_lines, totals_line
from .update import write_update


MODEL_SUFFIXES = (".urdf", ".xml")
EXPECTATION_SUFFIX = ".expect.toml"

def expectation_path(model) -> Path:
    """The expectation file beside a model: ``m.urdf`` -> ``m.expect.toml``,
    ``ur10.pm2e.xml`` -> ``ur10.pm2e.expect.toml``."""
    return Path(model).with_suffix(EXPECTATION_SUFFIX)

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
        expectations = write_update(report, mech, expectations, analyses, path)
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
    if not all(math.isfinite(x) for x in real_numbers(actual)):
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
