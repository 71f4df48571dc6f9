"""Expectation files of ``pm2e check``: the values a model was signed off with, in TOML.

    loading = "thesis"            # analysis settings and default tolerances for the whole file
    rtol = 1e-6
    atol = 1e-9

    [pose.I-a]                    # a named pose of the model
    mobility = 3
    "K[x,x]" = 245.97             # a value: checked with the file's tolerances
    "K[rz,rz]" = { value = 0.1755, rtol = 1e-3 }   # a value with its own tolerance
    min_translational_stiffness = { min = 150.0 }  # a requirement: a bound
    load = { y = -1.0 }           # the external wrench of the deflection quantities
    "deflection[y]" = -4.7e-3

``docs/ci-checks.md`` documents every key. This module reads and writes the format and
compares values; what each quantity measures is :mod:`pm2e_pin.check`'s business. Reading
uses tomllib (tomli before Python 3.11); writing (``pm2e check --update``) uses the small
writer at the end, which emits only the subset of TOML this format needs.
"""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field

from ..errors import Pm2eError
from ..files import read_text
from ..statics.loading import LOADINGS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: quantities with axis labels in brackets: ``K[x,y]``, ``wrench[rz]``, ``deflection[x]``,
#: ``eigenvalues[translation]``; the number of labels each takes
LABELLED = {"K": 2, "wrench": 1, "deflection": 1, "eigenvalues": 1}
SCALARS = ("mobility", "overconstraint", "condition_number", "min_rotational_stiffness",
           "min_translational_stiffness", "singular")
INTEGERS = ("mobility", "overconstraint")
BLOCKS = ("rotation", "translation")
#: analysis settings, file-wide or per pose
POSE_SETTINGS = ("loading", "structural", "rtol", "atol", "load")
#: checks of the whole file (not per pose)
FILE_SETTINGS = POSE_SETTINGS + ("residual_tol", "near_singular")
DEFAULTS = {"loading": "thesis", "structural": True, "rtol": 1e-6, "atol": 1e-9, "load": None,
            "residual_tol": 1e-9, "near_singular": 1e3}
_LABELLED_KEY = re.compile(r"^(\w+)\[([^\]]*)\]$")


class ExpectationError(Pm2eError):
    """An expectation file is malformed (``file: element: problem``)."""


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Quantity:
    """What an expectation measures: ``kind`` (``K``, ``mobility``, ...) and its axis labels."""

    kind: str
    labels: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        """The canonical key, as written in a file: ``K[x,y]``, ``mobility``."""
        return f"{self.kind}[{','.join(self.labels)}]" if self.labels else self.kind


def parse_quantity(key: str, file: str, where: str) -> Quantity:
    """``K[x, y]`` -> Quantity("K", ("x", "y")); an unknown key raises :class:`ExpectationError`."""
    if key in SCALARS:
        return Quantity(key)
    m = _LABELLED_KEY.match(key.replace(" ", ""))
    if m is None or m.group(1) not in LABELLED:
        known = ", ".join([f"{k}[...]" for k in LABELLED] + list(SCALARS) + list(POSE_SETTINGS))
        raise ExpectationError(file, where, f"unknown key '{key}' (known: {known})")
    kind, labels = m.group(1), tuple(m.group(2).split(","))
    if len(labels) != LABELLED[kind] or not all(labels):
        raise ExpectationError(file, where, f"'{key}': {kind} takes {LABELLED[kind]} axis label(s) in brackets")
    if kind == "eigenvalues" and labels[0] not in BLOCKS:
        raise ExpectationError(file, where, f"'{key}': the block is 'rotation' or 'translation'")
    return Quantity(kind, labels)


@dataclass(frozen=True)
class Expectation:
    """An expected value with its tolerance, or bounds, for one quantity at one pose.

    A value is met when ``|actual - value| <= max(atol, rtol |value|)`` (every element, for a
    list; integers and booleans exactly); bounds when ``minimum <= actual <= maximum``.
    """

    pose: str
    quantity: Quantity
    value: object = None  # float, int, bool or tuple of floats; None with bounds
    rtol: float = DEFAULTS["rtol"]
    atol: float = DEFAULTS["atol"]
    minimum: float | None = None
    maximum: float | None = None
    own: dict = field(default_factory=dict)  # tolerance or bounds written on the entry (kept by --update)

    def tolerance(self, value: float) -> float:
        return max(self.atol, self.rtol * abs(value))

    def problem(self, actual) -> str | None:
        """None if ``actual`` meets the expectation, else why not (without units)."""
        if self.value is None:
            values = actual if isinstance(actual, (list, tuple)) else [actual]
            low = self.minimum is not None and min(values) < self.minimum
            high = self.maximum is not None and max(values) > self.maximum
            return "out of bounds" if low or high else None
        if isinstance(self.value, tuple):
            if len(actual) != len(self.value):
                return f"{len(actual)} values, expected {len(self.value)}"
            bad = [i for i, (a, e) in enumerate(zip(actual, self.value)) if not abs(a - e) <= self.tolerance(e)]
            return f"element(s) {bad} differ" if bad else None
        if isinstance(self.value, (bool, int)):
            return None if actual == self.value else "differs"
        return None if abs(actual - self.value) <= self.tolerance(self.value) else "differs"


@dataclass(frozen=True)
class PoseExpectations:
    """The expectations of one pose and the settings its quantities are computed with."""

    name: str
    settings: dict  # the effective POSE_SETTINGS (file-wide values, overridden by the pose's)
    own_settings: dict  # the settings written in the pose's table (kept by --update)
    expectations: tuple[Expectation, ...]
    table: dict = field(default_factory=dict)  # the pose's table as read (kept by --update where it fails)


@dataclass(frozen=True)
class ExpectationFile:
    path: str | None
    settings: dict  # effective FILE_SETTINGS
    own_settings: dict  # as written at the top of the file
    poses: dict  # pose name -> PoseExpectations

    def for_pose(self, name: str) -> PoseExpectations:
        """The pose's expectations; a pose the file does not mention gets the file's settings."""
        empty = PoseExpectations(name, {k: self.settings[k] for k in POSE_SETTINGS}, {}, ())
        return self.poses.get(name, empty)


def empty_file() -> ExpectationFile:
    """No expectation file: validation only, default settings."""
    return ExpectationFile(None, dict(DEFAULTS), {}, {})


# ----------------------------------------------------------------------------- reading


def read_expectations(path) -> ExpectationFile:
    """Read and check an expectation file; any problem raises :class:`ExpectationError`."""
    path = str(path)
    text = read_text(path, "expectation file", ExpectationError, missing="expectation file not found",
                     hint="; TOML files are UTF-8")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ExpectationError(path, None, f"not valid TOML ({exc})") from None
    except RecursionError:
        raise ExpectationError(path, None, "not valid TOML here: its arrays or tables are nested too deeply") from None
    return parse_expectations(doc, path)


def parse_expectations(doc: dict, path: str) -> ExpectationFile:
    poses_doc = doc.get("pose", {})
    if not isinstance(poses_doc, dict):
        raise ExpectationError(path, "pose", "must be a table of [pose.NAME] tables")
    own = {k: v for k, v in doc.items() if k != "pose"}
    for key in own:
        if key not in FILE_SETTINGS:
            raise ExpectationError(path, "top level", f"unknown key '{key}' (known: {', '.join(FILE_SETTINGS)}, "
                                   "and [pose.NAME] tables)")
    settings = _checked_settings({**DEFAULTS, **own}, path, "top level")
    poses = {}
    for name, table in poses_doc.items():
        if not isinstance(table, dict):
            raise ExpectationError(path, f"pose '{name}'", "must be a table")
        poses[name] = _read_pose(name, table, settings, path)
    return ExpectationFile(path, settings, own, poses)


def _read_pose(name: str, table: dict, file_settings: dict, path: str) -> PoseExpectations:
    where = f"[pose.{name}]"
    own = {k: v for k, v in table.items() if k in POSE_SETTINGS}
    settings = _checked_settings({**{k: file_settings[k] for k in POSE_SETTINGS}, **own}, path, where)
    expectations = []
    for key, raw in table.items():
        if key in POSE_SETTINGS:
            continue
        q = parse_quantity(key, path, where)
        expectations.append(_read_entry(name, q, raw, settings, path, f"{where} {q.key}"))
    keys = [e.quantity.key for e in expectations]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ExpectationError(path, where, f"quantity {dup} given twice")
    if "singular" in keys and len(keys) > 1:
        raise ExpectationError(path, where, "a pose expected to be singular has no other quantities")
    return PoseExpectations(name, settings, own, tuple(expectations), dict(table))


def _checked_settings(s: dict, path: str, where: str) -> dict:
    if s["loading"] not in LOADINGS:
        raise ExpectationError(path, where, f"loading = '{s['loading']}' is not one of {', '.join(LOADINGS)}")
    if not isinstance(s["structural"], bool):
        raise ExpectationError(path, where, "structural must be true or false")
    for key in ("rtol", "atol", "residual_tol", "near_singular"):
        if key in s and not (_is_number(s[key]) and s[key] >= 0):
            raise ExpectationError(path, where, f"{key} must be a non-negative number")
    load = s["load"]
    if load is not None and not (isinstance(load, dict) and all(_is_number(v) for v in load.values())):
        raise ExpectationError(path, where, "load must be a table of axis = value (N, N m), e.g. { y = -1.0 }")
    return s


def _read_entry(pose: str, q: Quantity, raw, settings: dict, path: str, where: str) -> Expectation:
    if isinstance(raw, dict):
        return _read_table_entry(pose, q, raw, settings, path, where)
    return Expectation(pose, q, _checked_value(q, raw, path, where), settings["rtol"], settings["atol"])


def _read_table_entry(pose, q, raw: dict, settings, path, where) -> Expectation:
    unknown = set(raw) - {"value", "rtol", "atol", "min", "max"}
    if unknown:
        raise ExpectationError(path, where, f"unknown key(s) {sorted(unknown)} (value, rtol, atol, min, max)")
    if ("value" in raw) == ("min" in raw or "max" in raw):
        raise ExpectationError(path, where, "give either value (with optional rtol, atol) or min and/or max")
    if q.kind == "singular" and "value" not in raw:
        raise ExpectationError(path, where, "singular takes true or false")
    for key in ("rtol", "atol", "min", "max"):
        if key in raw and not _is_number(raw[key]):
            raise ExpectationError(path, where, f"{key} must be a finite number")
    if "value" not in raw:
        return Expectation(pose, q, None, minimum=raw.get("min"), maximum=raw.get("max"), own=dict(raw))
    value = _checked_value(q, raw["value"], path, where)
    own = {k: raw[k] for k in ("rtol", "atol") if k in raw}
    return Expectation(pose, q, value, raw.get("rtol", settings["rtol"]), raw.get("atol", settings["atol"]), own=own)


def _checked_value(q: Quantity, raw, path: str, where: str):
    if q.kind == "singular":
        if not isinstance(raw, bool):
            raise ExpectationError(path, where, "singular takes true or false")
        return raw
    if q.kind in INTEGERS:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ExpectationError(path, where, f"{q.kind} takes an integer")
        return raw
    if q.kind == "eigenvalues":
        if not (isinstance(raw, list) and raw and all(_is_number(v) for v in raw)):
            raise ExpectationError(path, where, "eigenvalues take a list of numbers (ascending)")
        return tuple(float(v) for v in raw)
    if not _is_number(raw):
        raise ExpectationError(path, where, f"expected a number or a table, got {raw!r}")
    return float(raw)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# ----------------------------------------------------------------------------- writing


@dataclass(frozen=True)
class Exact:
    """A value from the user's file, written back with every digit (not rounded like a new value)."""

    value: object


def signed_off(old: ExpectationFile, values: dict, header: list[str]) -> str:
    """The text of an expectation file holding ``values`` (pose -> quantity key -> a value, or
    a table ``{value = ..., atol = ...}``; None: the pose did not compute).

    The settings of ``old`` (file-wide and per pose) are kept, and so is the form of its
    entries: an entry with its own tolerance keeps it (with the new value), an entry with
    bounds is a requirement and is kept as it is. A pose whose value is None keeps its table of
    ``old`` unchanged (if it has one): a pose that fails to compute never loses what was signed
    off. A new file states the default settings.
    """
    top = ({k: Exact(v) for k, v in old.own_settings.items()} if old.path is not None
           else {k: DEFAULTS[k] for k in ("loading", "structural", "rtol", "atol")})
    poses = {}
    for pose, entries in values.items():
        if entries is None:
            if pose in old.poses:
                poses[pose] = {k: Exact(v) for k, v in old.poses[pose].table.items()}
            continue
        kept = {e.quantity.key: e for e in old.for_pose(pose).expectations}
        table = {k: Exact(v) for k, v in old.for_pose(pose).own_settings.items()}
        for key, value in entries.items():
            e = kept.get(key)
            if e is not None and e.value is None:
                table[key] = Exact(e.own)
            elif e is not None and e.own:
                own = {k: Exact(v) for k, v in e.own.items()}
                table[key] = {"value": value["value"] if isinstance(value, dict) else value, **own}
            else:
                table[key] = value
        poses[pose] = table
    return to_toml(header, top, poses)


def to_toml(header: list[str], top: dict, poses: dict) -> str:
    """TOML text: comment lines, top-level keys, then one ``[pose.NAME]`` table per pose."""
    lines = [f"# {c}".rstrip() for c in header]
    lines += [f"{_key(k)} = {_value(v)}" for k, v in top.items() if v is not None]
    for name, table in poses.items():
        lines += ["", f"[pose.{_key(name)}]"]
        lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items() if v is not None]
    return "\n".join(lines) + "\n"


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _string(k)


def _string(s: str) -> str:
    """A TOML basic string: backslash, quote and control characters escaped."""
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _value(v, exact: bool = False) -> str:
    """TOML for a value; floats with 12 significant digits, or all of them (``exact``, for an
    :class:`Exact` value: what the user wrote reads back as the same number)."""
    if isinstance(v, Exact):
        return _value(v.value, True)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return _float(v, exact)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x, exact) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x, exact)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _float(v: float, exact: bool = False) -> str:
    """12 significant digits (``exact``: the shortest text that reads back as ``v``), always
    with a decimal point or exponent (TOML has integers too)."""
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    text = repr(float(v)) if exact else f"{v:.12g}"
    return text if any(c in text for c in ".e") else text + ".0"
