"""Measurement data: the file format of ``pm2e validate`` and ``pm2e simulate-measurements``.

One record per measurement and sensor, as a CSV file with a header (lines starting with ``#``
before it are comments) or as JSON lines (one object per line, the same names as keys). Every
physical column states its unit in brackets, ``dx.x [mm]``; values are converted to SI. A
record of a displacement measurement (Sects. 3.2.4-3.2.5, 6.3) has

    id, model             optional: a label, and the model it was measured on
    pose                  a named pose, or coordinates (PM: ``x=..,y=..,rz=..``; PM2E:
                          ``ee1: x=..,y=..; ee2: x=..,y=..``)
    ee                    the end-effector whose sensor this is (optional for a PM)
    displacement          ``imposed`` (default) or ``measured``
    dx.<axis> [unit]      the displacement twist of every end-effector at its reference point,
                          world axes (``dx.rz dx.x dx.y``, or ``dx.e1.x`` ... for a PM2E), a
                          finite displacement: rotate by exp(dphi) about the point, then translate
    h_s, theta [unit]     optional: the sensor frame, h_s from the reference point along the
                          end-effector frame's z axis, turned by theta about it (Ch. 3's frames A
                          and B, Ch. 5-6's M_1, M_2); without them, the model's <pm2e:measurement>
    before.<axis>, after.<axis> [unit]
                          the sensor's readings before and after the displacement in its own
                          frame, which moves with the end-effector (rz x y, or rx ry rz x y z): the
                          wrench the mechanism applies on the end-effector; an empty cell (JSON
                          null) is a component the sensor did not record
    eps_dphi, eps_dp, eps_m, eps_f [unit]
                          the positioning and sensor resolutions (Eqs. 3.20-3.21), all > 0
    source, note          optional free text (``source`` says where the data comes from)

A record of a static measurement (Sect. 5.6, ``pm2e validate --static``) has ``w.<axis>`` (the
reading at the pose) instead of the displacement and the two readings, and optionally
``zero_pose``: the pose at which the sensor was zeroed.

Every problem is a :class:`MeasurementError` that names the file, the line and the column. A
file is UTF-8 text (a byte order mark is skipped) of at most MAX_DATA_BYTES (16 MiB, checked
while it is read: ``/dev/zero`` is not read to the end); a number is written in decimal digits
(``1.5e-3``; not ``1_000``, not ``inf``) and stays finite in SI units; a JSON lines record is one
flat object of numbers, strings and nulls.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import PoseError
from ..files import read_bytes, write_atomic
from ..labelled import axes_for, is_rotational
from ..model.mechanism import Mechanism
from ..model.poses import Pose, named_pose, parse_pose_text, pose_text
from .measurement_rows import MeasurementError, csv_rows, file_text, json_rows


UNITS = {
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "µm": 1e-6},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180},
    "force": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "moment": {"N m": 1.0, "Nm": 1.0, "N*m": 1.0, "N.m": 1.0, "N mm": 1e-3, "Nmm": 1e-3, "N*mm": 1e-3,
               "mN m": 1e-3, "mNm": 1e-3},
}
SI = {"length": "m", "angle": "rad", "force": "N", "moment": "N m"}
RESOLUTION_KINDS = {"eps_dphi": "angle", "eps_dp": "length", "eps_m": "moment", "eps_f": "force"}
TEXT = ("id", "model", "pose", "ee", "displacement", "zero_pose", "source", "note")
DISPLACEMENT_KINDS = ("imposed", "measured")
HEADER = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[([^\[\]]*)\])?\s*$")
#: a number as a data file writes it: decimal digits, an optional exponent (ASCII only)
NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
NOT_FINITE = ("nan", "inf", "infinity")
MAX_DATA_BYTES = 16 << 20  # a data file's size at most (tens of thousands of records)


@dataclass(frozen=True)
class Record:
    """One measurement of one sensor, in SI units (NaN: a component not recorded)."""

    line: int
    id: str
    pose: Pose
    ee: str
    eps: dict  # eps_dphi, eps_dp, eps_m, eps_f
    displacement: np.ndarray | None = None  # dynamic: all end-effectors' twists, batched (analysis axes)
    kind: str = "imposed"  # imposed | measured | static
    sensor: tuple | None = None  # (h_s, theta), or None: the model's measurement frame
    before: np.ndarray | None = None  # dynamic: the sensor's readings (its axes)
    after: np.ndarray | None = None
    wrench: np.ndarray | None = None  # static: the reading at the pose
    zero_pose: Pose | None = None
    source: str = ""
    columns: dict = field(default_factory=dict, compare=False)  # name -> the header text, for messages

    def where(self, column: str | None = None) -> str:
        text = f"line {self.line}"
        if column is not None:
            text += f", column '{self.columns.get(column, column)}'"
        return text

    @property
    def recorded(self) -> np.ndarray:
        """The components both readings have (static: the one reading)."""
        if self.wrench is not None:
            return np.isfinite(self.wrench)
        return np.isfinite(self.before) & np.isfinite(self.after)


@dataclass(frozen=True)
class MeasurementData:
    path: str
    records: tuple
    static: bool
    comments: tuple = ()


# ----------------------------------------------------------------------------- columns


def sensor_axes(mech: Mechanism) -> tuple[str, ...]:
    """The axes of one sensor: ``rz x y`` (planar) or ``rx ry rz x y z``."""
    return axes_for(mech.planar)


def displacement_axes(mech: Mechanism) -> tuple[str, ...]:
    """The axes of the displacement twist: the analysis axes (``e1.`` ``e2.`` for a PM2E)."""
    if mech.is_pm2e:
        return axes_for(mech.planar, "e1.") + axes_for(mech.planar, "e2.")
    return axes_for(mech.planar)


def _kind_of_axis(axis: str, wrench: bool) -> str:
    if is_rotational(axis):
        return "moment" if wrench else "angle"
    return "force" if wrench else "length"


def quantity_columns(mech: Mechanism, static: bool) -> dict:
    """Column name -> (quantity kind, required) of the physical columns."""
    cols = {}
    if not static:
        cols.update({f"dx.{a}": (_kind_of_axis(a, False), True) for a in displacement_axes(mech)})
        for which in ("before", "after"):
            cols.update({f"{which}.{a}": (_kind_of_axis(a, True), True) for a in sensor_axes(mech)})
    else:
        cols.update({f"w.{a}": (_kind_of_axis(a, True), True) for a in sensor_axes(mech)})
    cols["h_s"] = ("length", False)
    cols["theta"] = ("angle", False)
    cols.update({k: (kind, True) for k, kind in RESOLUTION_KINDS.items()})
    return cols


def text_columns(mech: Mechanism, static: bool) -> dict:
    """Column name -> required, of the text columns."""
    out = {"id": False, "model": False, "pose": True, "ee": mech.is_pm2e, "source": False, "note": False}
    out["zero_pose" if static else "displacement"] = False
    return out


def parse_unit(text: str | None, kind: str, file: str, where: str) -> float:
    """The factor to SI of a unit of quantity ``kind`` (``mm`` -> 1e-3)."""
    if text is None or not text.strip():
        raise MeasurementError(file, where, f"no unit: write the {kind}'s unit in brackets, e.g. "
                               f"'[{SI[kind]}]' (units: {', '.join(UNITS[kind])})")
    unit = " ".join(text.split())
    if unit not in UNITS[kind]:
        raise MeasurementError(file, where, f"unit '{unit}' is not a {kind} unit (units: {', '.join(UNITS[kind])})")
    return UNITS[kind][unit]


# ----------------------------------------------------------------------------- reading


def read_measurements(path: str | os.PathLike, mech: Mechanism, static: bool = False) -> MeasurementData:
    """Read a measurement file (``.csv``, or ``.jsonl`` / ``.ndjson``: JSON lines) for ``mech``."""
    path = Path(path)
    file = str(path)
    text = file_text(read_bytes(path, "measurement file", MeasurementError, MAX_DATA_BYTES), file)
    rows, comments = (json_rows(text, file) if path.suffix.lower() in (".jsonl", ".ndjson", ".json")
                      else csv_rows(text, file))
    records = tuple(_record(mech, file, line, row, static) for line, row in rows)
    if not records:
        raise MeasurementError(file, None, "has no records")
    return MeasurementData(file, records, static, tuple(comments))


def _number(text: str, file: str, where: str) -> float:
    """A cell's number: decimal digits (``1_000``, full-width digits and ``inf`` are refused)."""
    if text.lower().lstrip("+-") in NOT_FINITE:
        raise MeasurementError(file, where, f"'{text}' is not finite")
    if not NUMBER.fullmatch(text):
        raise MeasurementError(file, where, f"'{_short(text)}' is not a number")
    value = float(text)
    if not math.isfinite(value):
        raise MeasurementError(file, where, f"'{_short(text)}' overflows a float (beyond {np.finfo(float).max:.3g})")
    return value


def _short(text: str, width: int = 40) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def _record(mech: Mechanism, file: str, line: int, row: dict, static: bool) -> Record:
    quantities, texts = quantity_columns(mech, static), text_columns(mech, static)
    names, columns = {}, {}
    for header in row:
        m = HEADER.match(header)
        name, unit = (m.group(1), m.group(2)) if m else (header, None)
        if name in names:
            raise MeasurementError(file, f"line {line}, column '{header}'", f"'{name}' given twice")
        if name not in quantities and name not in texts:
            if not static and (name.startswith("w.") or name == "zero_pose"):
                raise MeasurementError(file, f"line {line}, column '{header}'", "a static record (w.* columns, "
                                       "zero_pose): validate it with --static")
            if static and (name.split(".")[0] in ("dx", "before", "after") or name == "displacement"):
                raise MeasurementError(file, f"line {line}, column '{header}'", "a displacement record: validate "
                                       "it without --static")
            raise MeasurementError(file, f"line {line}, column '{header}'", f"unknown column '{name}' for "
                                   f"{'a static' if static else 'a displacement'} record of {mech.name} (columns: "
                                   f"{', '.join(list(texts) + list(quantities))}; docs/validation.md)")
        if name in texts and unit is not None:
            raise MeasurementError(file, f"line {line}, column '{header}'", f"'{name}' is text and takes no unit")
        names[name] = (header, unit)
        columns[name] = header
    missing = [n for n, req in texts.items() if req and n not in names]
    missing += [n for n, (_, req) in quantities.items() if req and n not in names]
    if missing:
        raise MeasurementError(file, f"line {line}", "missing column" + ("s " if len(missing) > 1 else " ") +
                               ", ".join(f"'{n}'" for n in missing))
    if ("h_s" in names) != ("theta" in names):
        raise MeasurementError(file, f"line {line}", "give both 'h_s' and 'theta' (the sensor frame), or neither "
                               "(the model's <pm2e:measurement> frame)")

    def where(name):
        return f"line {line}, column '{columns[name]}'"

    def value(name, kind, allow_empty=False):
        header, unit = names[name]
        factor = parse_unit(unit, kind, file, where(name))
        raw = row[header]
        if isinstance(raw, str):
            if not raw.strip():
                if allow_empty:
                    return math.nan
                raise MeasurementError(file, where(name), "empty")
            raw = _number(raw.strip(), file, where(name))
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise MeasurementError(file, where(name), f"{raw!r} is not a number")
        if not math.isfinite(raw * factor):
            raise MeasurementError(file, where(name), f"'{raw:g} {unit}' overflows a float in SI units")
        return float(raw) * factor

    def text(name, default=""):
        if name not in names:
            return default
        raw = row[names[name][0]]
        return str(raw).strip()

    model = text("model")
    if model and model not in (mech.name, Path(mech.file).stem, Path(mech.file).name):
        raise MeasurementError(file, where("model"), f"the record is for model '{model}', not '{mech.name}'")
    ee = text("ee") or (mech.end_effector.name if not mech.is_pm2e else "")
    if ee not in mech.end_effectors:
        raise MeasurementError(file, where("ee") if "ee" in names else f"line {line}",
                               f"the model has no end-effector '{ee}' (end-effectors: {', '.join(mech.end_effectors)})")
    eps = {}
    for k, kind in RESOLUTION_KINDS.items():
        eps[k] = value(k, kind)
        if not eps[k] > 0:
            raise MeasurementError(file, where(k), f"a resolution must be positive, not {eps[k]:g}")
    sensor = (value("h_s", "length"), value("theta", "angle")) if "h_s" in names else None
    if sensor is None and mech.end_effectors[ee].measurement is None:
        raise MeasurementError(file, f"line {line}", f"no 'h_s' and 'theta' columns (the sensor frame), and "
                               f"end-effector '{ee}' of the model has no <pm2e:measurement> frame")
    pose = parse_pose_cell(mech, text("pose"), file, where("pose"))
    common = dict(line=line, id=text("id") or str(line), pose=pose, ee=ee, eps=eps, sensor=sensor,
                  source=text("source"), columns=columns)
    if static:
        zero = text("zero_pose")
        return Record(kind="static", wrench=np.array([value(f"w.{a}", _kind_of_axis(a, True), True)
                                                      for a in sensor_axes(mech)]),
                      zero_pose=parse_pose_cell(mech, zero, file, where("zero_pose")) if zero else None, **common)
    kind = text("displacement", "imposed") or "imposed"
    if kind not in DISPLACEMENT_KINDS:
        raise MeasurementError(file, where("displacement"), f"'{kind}' is not one of {', '.join(DISPLACEMENT_KINDS)}")
    dx = np.array([value(f"dx.{a}", _kind_of_axis(a, False)) for a in displacement_axes(mech)])
    readings = {w: np.array([value(f"{w}.{a}", _kind_of_axis(a, True), True) for a in sensor_axes(mech)])
                for w in ("before", "after")}
    return Record(displacement=dx, kind=kind, before=readings["before"], after=readings["after"], **common)


def parse_pose_cell(mech: Mechanism, text: str, file: str, where: str) -> Pose:
    """A pose name of the model, or coordinates: ``x=..,y=..`` (PM) or ``ee1: x=..; ee2: x=..``."""
    if not text:
        raise MeasurementError(file, where, "empty (a pose name or coordinates)")
    if text in mech.poses:
        return named_pose(mech, text)
    try:
        if "=" not in text:
            named_pose(mech, text)  # raises: unknown pose name, listing the known ones
        if not mech.is_pm2e:
            return Pose({mech.end_effector.name: parse_pose_text(text, mech.planar, where)}, text)
        placements = {}
        for part in filter(None, (p.strip() for p in text.split(";"))):
            name, sep, coords = part.partition(":")
            if not sep or name.strip() not in mech.end_effectors:
                raise PoseError(None, where, f"'{part}' is not END_EFFECTOR: COORDINATES (end-effectors: "
                                f"{', '.join(mech.end_effectors)})")
            placements[name.strip()] = parse_pose_text(coords, mech.planar, where)
        if set(placements) != set(mech.end_effectors):
            raise PoseError(None, where, f"give the pose of every end-effector ({', '.join(mech.end_effectors)})")
        return Pose(placements, text)
    except PoseError as exc:
        raise MeasurementError(file, where, exc.problem) from None


def pose_cell(mech: Mechanism, pose: Pose) -> str:
    """The pose as a cell: its name if it is a named pose of the model, else coordinates."""
    if pose.name in mech.poses:
        return pose.name
    if not mech.is_pm2e:
        return pose_text(pose.ee[mech.end_effector.name], mech.planar)
    return "; ".join(f"{n}: {pose_text(pose.ee[n], mech.planar)}" for n in mech.end_effectors)


# ----------------------------------------------------------------------------- the sensor frame


def sensor_frame(mech: Mechanism, cfg, record: Record, placement: pin.SE3 | None = None) -> pin.SE3:
    """The world placement of the record's sensor frame with the end-effector at ``placement``
    (default: the pose of ``cfg``): the (h_s, theta) of the record, else the model's
    <pm2e:measurement> frame; either way it moves with the end-effector."""
    M = cfg.ee[record.ee] if placement is None else placement
    if record.sensor is None:
        xyz, rpy = mech.end_effectors[record.ee].measurement
        return M * pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz, dtype=float))
    h_s, theta = record.sensor
    local = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, theta), cfg.reference_local[record.ee] + np.array([0, 0, h_s]))
    return M * local


# ----------------------------------------------------------------------------- writing


def header_of(mech: Mechanism, static: bool, sensor: bool) -> list[str]:
    """The CSV header (SI units) the simulation writes."""
    cols = ["id", "model", "pose", "ee"] + (["zero_pose"] if static else ["displacement"])
    for name, (kind, required) in quantity_columns(mech, static).items():
        if required or sensor:
            cols.append(f"{name} [{SI[kind]}]")
    return cols + ["source"]


def write_measurements(path: str | os.PathLike, mech: Mechanism, rows: list[dict], static: bool = False,
                       comments: list[str] = (), sensor: bool = False) -> None:
    """Write records (dicts keyed by the bare column names, SI values, NaN for not recorded) as CSV
    or JSON lines (by the file's extension), whole or not at all."""
    path = Path(path)
    header = header_of(mech, static, sensor)
    bare = [HEADER.match(h).group(1) for h in header]
    if path.suffix.lower() in (".jsonl", ".ndjson", ".json"):
        lines = []
        for row in rows:
            obj = {h: _json_value(row.get(b, "")) for h, b in zip(header, bare)}
            lines.append(json.dumps(obj, allow_nan=False))
        write_atomic(path, "\n".join(lines) + "\n")
        return
    out = io.StringIO()
    for c in comments:
        out.write(f"# {c}\n")
    w = csv.writer(out, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([_csv_value(row.get(b, "")) for b in bare])
    write_atomic(path, out.getvalue())


def _clean(v: float) -> float:
    """No binary-fraction tails (502 * 0.01 = 5.0200000000000005) and no -0.0: 12 decimals (SI), or
    12 significant digits below 1e-6 (a resolution of 1e-15 N is not written as 0)."""
    v = float(v)
    return (float(f"{v:.12g}") if abs(v) < 1e-6 else round(v, 12)) + 0.0


def _csv_value(v) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(_clean(v))
    return str(v)


def _json_value(v):
    if isinstance(v, float):
        return None if not math.isfinite(v) else _clean(v)
    return v
