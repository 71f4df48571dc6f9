"""Validation against measurements: the workflow of Sects. 3.2.5, 3.3, 5.6-5.7 and 6.3-6.4.

For every record (one sensor, one displacement at one pose, :mod:`.measurements`) and every
model:

- the measured wrench change in the comparison frame F, fixed in space where the sensor frame
  was before the displacement (``measurement``, Eq. 6.30) or at the reference point with world
  axes (``ee``, the frame E of Eq. 3.22): the reading after, mapped from the moved sensor frame
  B to F, minus the reading before, mapped from A to F;
- the predicted change: -K dx (Eqs. 3.23, 6.1) with K of the variant (``none``, ``thesis``,
  ``exact``; ``-rigid``: without structural compliance), mapped to F (Eq. 6.26). The ``exact``
  K is the derivative about reference points that move with the end-effectors; F does not move,
  so its prediction adds the moment of the preload about the moved point, dp x f. ``differential``
  (Eq. 6.29): the wrench at the displaced pose, re-assembled, minus the wrench at the pose; where
  the joints cannot reach the displaced pose (a constrained direction of Mechanism IV) the record
  says so and has no differential value;
- the thresholds dm_thres, df_thres (Eqs. 3.24-3.25, 6.31-6.32, :mod:`.thresholds`) from the
  smallest diagonal entries of the thesis's K in F over the data's poses and the record's
  resolutions; a component whose measured change is below its threshold is removed (the
  filter, Sect. 3.2.5), one that was not recorded or is ignored is counted apart;
- the normalised error (Eqs. 3.26, 6.33) of every kept component, eps = (pred - meas) / meas,
  pooled along the degrees of freedom (the displacement is a motion the joints allow,
  :func:`pm2e_pin.kinematics.jacobians.mobility`) and the constrained directions;
- per model and pool: median, quartiles and notch, and the median size of the errors; the
  Wilcoxon rank-sum test of every pair on the errors (``p``: equal medians, the thesis's test)
  and on their sizes (``p_abs``: equally accurate); the models ranked by the median size of their
  errors; R^2 of the predicted against the measured changes around their linear trend
  (:mod:`.statistics`).

The record's changes are computed by :mod:`.wrench_changes`; this module filters, pools and
compares them. ``validate_static`` compares measured interaction wrenches with the static analysis (Eq. 5.62,
Sect. 5.7), pooled by whether the wrench component does work on the degrees of freedom.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import Pm2eError
from ..kinematics.jacobians import mobility
from ..labelled import LabelledMatrix, is_rotational
from ..model.mechanism import Mechanism
from ..statics.frames import frame_points, twist_map
from .measurements import MeasurementData, Record, sensor_axes, sensor_frame
from .statistics import BoxStats, box_stats, rank_sum_p, trend
from .thresholds import minimum_diagonal, thresholds
from .wrench_changes import (
    Poses,
    Unavailable,
    comparison_frame,
    does_work_on_dofs,
    ee_index,
    is_dof,
    measured_change,
    predicted_change,
    static_prediction,
)

LOADINGS = ("none", "thesis", "exact")
MODELS = ("none", "thesis", "exact", "differential")
POOLS = ("dof", "constrained")
COMPARISON_FRAMES = ("measurement", "ee")


def model_names(text: str | None, where: str = "--models") -> list[str]:
    """``none,thesis,exact,differential`` (and ``-rigid`` variants of the first three); ``where``
    names the option in messages."""
    if text is None:
        return list(MODELS)
    names = [t.strip() for t in text.split(",") if t.strip()]
    known = list(MODELS) + [f"{m}-rigid" for m in LOADINGS]
    for n in names:
        if n not in known:
            raise Pm2eError(None, where, f"unknown model '{n}' (models: {', '.join(known)})")
    if len(set(names)) != len(names) or not names:
        raise Pm2eError(None, where, "give each model once, at least one")
    return names


def check_power(draws: int, seed: int) -> None:
    """The options of :func:`power`: at least one draw, a seed >= 0."""
    if isinstance(draws, bool) or not isinstance(draws, (int, np.integer)) or draws < 1:
        raise Pm2eError(None, "--draws", f"{draws}: give at least 1 resampled data set per size")
    check_seed(seed)


def check_seed(seed: int, where: str = "--seed") -> None:
    """A seed of numpy's generator: a whole number >= 0."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise Pm2eError(None, where, f"{seed}: a seed is a whole number >= 0")


# ----------------------------------------------------------------------------- the report


@dataclass
class Element:
    """One wrench component of one record."""

    record: str
    line: int
    pose: str
    ee: str
    axis: str
    pool: str
    kind: str  # moment | force
    measured: float | None
    threshold: float
    status: str  # kept | below threshold | not recorded | ignored
    predicted: dict = field(default_factory=dict)  # model -> value or None

    @property
    def kept(self) -> bool:
        return self.status == "kept"

    def error(self, model: str) -> float | None:
        """Eqs. 3.26, 6.33: (pred - meas) / meas, for a kept component."""
        p = self.predicted.get(model)
        if not self.kept or p is None:
            return None
        return (p - self.measured) / self.measured


@dataclass
class Report:
    model: str
    data: str
    static: bool
    frame: str
    models: list
    elements: list
    unavailable: dict  # model -> list of {record, line, reason}
    minimum: object  # MinimumDiagonal
    threshold_stiffness: str
    thresholds: list  # distinct {eps..., moment, force, records}
    records: int
    pools: dict  # pool -> number of records
    ignored: tuple = ()
    comments: tuple = ()
    power: list | None = None

    def errors(self, model: str, pool: str) -> list[float]:
        return [e.error(model) for e in self.elements if e.pool == pool and e.error(model) is not None]

    def stats(self, model: str, pool: str) -> BoxStats:
        return box_stats(self.errors(model, pool))

    def tests(self) -> list[dict]:
        out = []
        for pool in POOLS:
            for k, a in enumerate(self.models):
                for b in self.models[k + 1:]:
                    ea, eb = self.errors(a, pool), self.errors(b, pool)
                    if ea and eb:
                        out.append({"a": a, "b": b, "pool": pool, "p": rank_sum_p(ea, eb),
                                    "p_abs": rank_sum_p(np.abs(ea), np.abs(eb)), "n_a": len(ea), "n_b": len(eb)})
        return out

    def trend_sets(self) -> dict:
        """(kind, pool) -> elements that are recorded and not ignored."""
        out = {}
        for e in self.elements:
            if e.status in ("kept", "below threshold"):
                out.setdefault(f"{e.kind}.{e.pool}", []).append(e)
        return out

    def r2(self) -> dict:
        out = {}
        for model in self.models:
            sets = {}
            for name, els in sorted(self.trend_sets().items()):
                pairs = [(e.measured, e.predicted[model]) for e in els if e.predicted.get(model) is not None]
                sets[name] = trend(*zip(*pairs)).as_json() if pairs else trend([], []).as_json()
            out[model] = sets
        return out

    def ranking(self) -> dict:
        """Per pool, the models by the median size of their errors, median |eps| (most accurate first)."""
        out = {}
        for pool in POOLS:
            size = {m: self.stats(m, pool).median_abs for m in self.models}
            out[pool] = sorted((m for m in self.models if size[m] is not None), key=lambda m: size[m])
        return out

    def filter_json(self) -> dict:
        counts = {s: sum(e.status == s for e in self.elements) for s in
                  ("kept", "below threshold", "not recorded", "ignored")}
        return {"stiffness": self.threshold_stiffness, "frame": self.frame,
                "k_phi_min": self.minimum.k_phi, "k_phi_min_at": self.minimum.where_phi,
                "k_p_min": self.minimum.k_p, "k_p_min_at": self.minimum.where_p,
                "thresholds": self.thresholds, "elements": len(self.elements), "kept": counts["kept"],
                "removed": counts["below threshold"], "not_recorded": counts["not recorded"],
                "ignored": counts["ignored"], "ignored_axes": list(self.ignored)}

    def as_json(self) -> dict:
        models = {}
        for m in self.models:
            models[m] = {pool: self.stats(m, pool).as_json() for pool in POOLS}
            models[m]["unavailable"] = self.unavailable.get(m, [])
        out = {
            "model": self.model, "data": self.data, "kind": "static" if self.static else "displacement",
            "frame": self.frame, "records": self.records, "pools": self.pools, "models": models,
            "tests": self.tests(), "r2": self.r2(), "filter": self.filter_json(), "ranking": self.ranking(),
            "elements": [{"record": e.record, "line": e.line, "pose": e.pose, "ee": e.ee, "axis": e.axis,
                          "pool": e.pool, "kind": e.kind, "measured": e.measured, "threshold": e.threshold,
                          "status": e.status, "predicted": e.predicted, "error": {m: e.error(m) for m in self.models}}
                         for e in self.elements],
        }
        if self.power is not None:
            out["power"] = self.power
        return out


# ----------------------------------------------------------------------------- validate


def check_ignore(mech: Mechanism, ignore) -> None:
    axes = sensor_axes(mech)
    unknown = [a for a in ignore if a not in axes]
    if unknown:
        raise Pm2eError(None, "--ignore", f"unknown axis '{unknown[0]}' (axes: {', '.join(axes)})")


def sensor_minimum(mech: Mechanism, poses: Poses, sensed: list, threshold_stiffness: str):
    """k_phi,min and k_p,min (Eqs. 3.24-3.25) over ``(record, cfg, F)``: the diagonal of the record's
    end-effector's block of K (the ``threshold_stiffness`` variant), mapped to its frame F."""
    axes = sensor_axes(mech)
    Ks = []
    for r, cfg, F in sensed:
        i = ee_index(mech, r.ee)
        K = poses.result(cfg, threshold_stiffness).K.values[i * mech.dim:(i + 1) * mech.dim,
                                                            i * mech.dim:(i + 1) * mech.dim]
        X = twist_map(mech, [F], [frame_points(mech, cfg, "ee")[i]])
        Ks.append((f"{r.pose.name} {r.ee}", LabelledMatrix(X.T @ K @ X, axes, axes)))
    return minimum_diagonal(Ks)


class Filter:
    """The thresholds of each record's resolutions (Eqs. 3.24-3.25) and the status of each
    component (Sect. 3.2.5), gathered into the report's elements."""

    def __init__(self, mech: Mechanism, low, ignore):
        self.mech, self.low, self.ignore = mech, low, tuple(ignore)
        self.elements: list = []
        self.distinct: dict = {}
        self.pools = {p: 0 for p in POOLS}

    def add(self, r: Record, measured: np.ndarray, predictions: dict, pools) -> None:
        """``pools``: the record's pool, or one per component (static)."""
        dm, df = thresholds(self.low.k_phi, self.low.k_p, r.eps)
        key = tuple(sorted(r.eps.items()))
        self.distinct.setdefault(key, {**r.eps, "moment": dm, "force": df, "records": 0})["records"] += 1
        for k, axis in enumerate(sensor_axes(self.mech)):
            pool = pools if isinstance(pools, str) else pools[k]
            kind = "moment" if is_rotational(axis) else "force"
            thres = dm if kind == "moment" else df
            m = float(measured[k])
            status = ("ignored" if axis in self.ignore else "not recorded" if not math.isfinite(m)
                      else "kept" if abs(m) >= thres else "below threshold")
            self.elements.append(Element(r.id, r.line, r.pose.name, r.ee, axis, pool, kind,
                                         m if math.isfinite(m) else None, thres, status,
                                         {n: None if p is None else float(p[k]) for n, p in predictions.items()}))
        for pool in ([pools] if isinstance(pools, str) else pools):
            self.pools[pool] += 1


def validate(mech: Mechanism, data: MeasurementData, models=MODELS, frame: str = "measurement",
             threshold_stiffness: str = "thesis", ignore=()) -> Report:
    """The validation of Sects. 3.2.5 and 6.3.4 (see the module docstring)."""
    if data.static:
        raise Pm2eError(data.path, None, "holds static records: use validate_static (pm2e validate --static)")
    if frame not in COMPARISON_FRAMES:
        raise Pm2eError(None, "--frame", f"'{frame}' is not one of {', '.join(COMPARISON_FRAMES)}")
    check_ignore(mech, ignore)
    poses = Poses(mech, data.path)
    sensed = [(r, cfg, comparison_frame(mech, cfg, r, frame)) for r, cfg in ((r, poses.cfg(r)) for r in data.records)]
    low = sensor_minimum(mech, poses, sensed, threshold_stiffness)
    out, unavailable, mobilities = Filter(mech, low, ignore), {}, {}
    for r, cfg, F in sensed:
        if id(cfg) not in mobilities:
            mobilities[id(cfg)] = mobility(mech, cfg).twists
        predictions = {}
        for m in models:
            try:
                predictions[m] = predicted_change(mech, poses, cfg, r, m, F)
            except Unavailable as exc:
                predictions[m] = None
                unavailable.setdefault(m, []).append({"record": r.id, "line": r.line, "reason": str(exc)})
        pool = "dof" if is_dof(mech, cfg, r.displacement, mobilities[id(cfg)]) else "constrained"
        out.add(r, measured_change(mech, cfg, r, F), predictions, pool)
    return Report(mech.files, data.path, False, frame, list(models), out.elements, unavailable, low,
                  threshold_stiffness, list(out.distinct.values()), len(data.records), out.pools, tuple(ignore),
                  data.comments)


def validate_static(mech: Mechanism, data: MeasurementData, threshold_stiffness: str = "thesis",
                    ignore=()) -> Report:
    """Sect. 5.7: measured interaction wrenches against the static analysis (Eq. 5.62) in the
    sensor frames; the thresholds as Eqs. 3.24-3.25 (a reading minus the zero reading, and the
    wrench a positioning error can cause)."""
    if not data.static:
        raise Pm2eError(data.path, None, "holds displacement records: use validate (pm2e validate without --static)")
    check_ignore(mech, ignore)
    poses = Poses(mech, data.path)
    sensed = [(r, cfg, sensor_frame(mech, cfg, r)) for r, cfg in ((r, poses.cfg(r)) for r in data.records)]
    low = sensor_minimum(mech, poses, sensed, threshold_stiffness)
    out = Filter(mech, low, ignore)
    for r, cfg, F in sensed:
        U = mobility(mech, cfg).twists
        i = ee_index(mech, r.ee)
        pools = ["dof" if does_work_on_dofs(mech, cfg, i, F, k, U) else "constrained" for k in range(mech.dim)]
        out.add(r, r.wrench, {"static": static_prediction(mech, poses, r)}, pools)
    return Report(mech.files, data.path, True, "measurement", ["static"], out.elements, {}, low, threshold_stiffness,
                  list(out.distinct.values()), len(data.records), out.pools, tuple(ignore), data.comments)


# ----------------------------------------------------------------------------- power


def power(report: Report, alpha: float = 0.05, target: float = 0.8, draws: int = 200, seed: int = 0,
          sizes=(2, 4, 8, 16, 32, 64, 128, 256)) -> list[dict]:
    """How many records it takes to tell two models apart: for each pair and pool, the fraction of
    data sets of N records, drawn with replacement from the report's records, whose rank-sum test
    of the errors' sizes (p_abs) gives p < ``alpha`` (the power), and the smallest N whose power reaches ``target``. The
    records here stand for the experiment planned; simulated ones (pm2e simulate-measurements)
    assume their true model."""
    check_power(draws, seed)
    rng = np.random.default_rng(seed)
    records = sorted({e.line for e in report.elements})  # a record is a line of the data file
    per_pose = len(records) / max(1, len({e.pose for e in report.elements}))
    out = []
    by_record = {(m, p, r): [] for m in report.models for p in POOLS for r in records}
    for e in report.elements:
        for m in report.models:
            err = e.error(m)
            if err is not None:
                by_record[m, e.pool, e.line].append(err)
    for pool in POOLS:
        for k, a in enumerate(report.models):
            for b in report.models[k + 1:]:
                usable = [r for r in records if by_record[a, pool, r] and by_record[b, pool, r]]
                if len(usable) < 2:
                    continue
                curve = {}
                for n in sizes:
                    hits = 0
                    for _ in range(draws):
                        pick = [usable[j] for j in rng.integers(0, len(usable), n)]
                        p = rank_sum_p(np.abs([x for r in pick for x in by_record[a, pool, r]]),
                                       np.abs([x for r in pick for x in by_record[b, pool, r]]))
                        hits += p is not None and p < alpha
                    curve[str(n)] = hits / draws
                needed = next((n for n in sizes if curve[str(n)] >= target), None)
                out.append({"a": a, "b": b, "pool": pool, "alpha": alpha, "target": target, "draws": draws,
                            "records_available": len(usable), "power": curve, "records_needed": needed,
                            "records_per_pose": per_pose})
    return out
