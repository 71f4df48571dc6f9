"""The rows of a measurement file: its text, then a CSV table or JSON lines, each row with its line.

A file is UTF-8 text (a leading byte order mark skipped) without NUL characters. A CSV file has a
header line (lines starting with ``#`` before it are comments, blank lines are skipped), each row as
many values as the header, no column twice. A JSON lines file has one flat object per line: numbers
(finite floats), strings and nulls, no key twice. Each problem is a :class:`MeasurementError` naming
the file, the line and, where it can, the column. What the cells mean is :mod:`.measurements`'s.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import math

import numpy as np

from ..errors import Pm2eError


class MeasurementError(Pm2eError):
    """A measurement file or one of its records is malformed."""


def file_text(data: bytes, file: str) -> str:
    """The file's text: UTF-8 (a leading byte order mark skipped), no NUL character."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line, column = _position(data, exc.start, b"\n")
        raise MeasurementError(file, f"line {line}, column {column}", f"not UTF-8 text (byte "
                               f"0x{data[exc.start]:02x})") from None
    nul = text.find("\x00")
    if nul >= 0:
        line, column = _position(text, nul, "\n")
        raise MeasurementError(file, f"line {line}, column {column}", "a NUL character: a data file is text")
    return text


def _position(text, index: int, newline) -> tuple[int, int]:
    """(line, column) of ``text[index]``, both from 1."""
    return text.count(newline, 0, index) + 1, index - (text.rfind(newline, 0, index) + 1) + 1


def csv_rows(text: str, file: str):
    """(rows as (line, {column: cell}), comments) of CSV text: ``#`` lines before the header are
    comments, blank lines are skipped, names and cells stripped."""
    stream = io.StringIO(text, newline="")  # read line by line: a file of blank lines is not split whole
    comments, start = [], 0
    for first in stream:
        if not (first.startswith("#") or not first.strip()):
            break
        if first.startswith("#"):
            comments.append(first[1:].strip())
        start += 1
    else:
        raise MeasurementError(file, None, "has no header line")
    reader = csv.reader(itertools.chain([first], stream), strict=True)
    rows = []
    try:
        header = next(reader)
        seen = set()
        for i, h in enumerate(header):
            if h.strip() in seen:
                raise MeasurementError(file, f"line {start + 1}, column {i + 1}", f"column '{h.strip()}' given twice")
            seen.add(h.strip())
        for values in reader:
            line = start + reader.line_num
            if not any(v.strip() for v in values):
                continue
            if len(values) != len(header):
                cut = stream.tell() == len(text) and not text.endswith(("\n", "\r"))  # the last line
                raise MeasurementError(file, f"line {line}", f"{len(values)} values for the {len(header)} columns "
                                       "of the header" + ("; the last line has no end of line: is the file cut "
                                                          "short?" if cut else ""))
            rows.append((line, {h.strip(): v.strip() for h, v in zip(header, values)}))
    except csv.Error as exc:
        problem = ("the file ends inside a quoted value: is it cut short?" if "unexpected end" in str(exc) else
                   f"not CSV ({exc})")
        raise MeasurementError(file, f"line {start + reader.line_num}", problem) from None
    return rows, comments


class _NotFinite(Exception):
    """A JSON constant NaN, Infinity or -Infinity (Python's json reads them; JSON has none)."""


def _json_constant(text: str):
    raise _NotFinite(text)


class _NotRepresentable(Exception):
    """A JSON number beyond the floats."""


def _json_number(text: str):
    """A JSON number (``parse_int``, ``parse_float``): a float that must be finite; an int as an int
    while it has a float's digits."""
    value = float(text)
    if not math.isfinite(value):
        raise _NotRepresentable(text)
    return int(text) if text.lstrip("-").isdigit() and len(text) <= 15 else value


def _json_pairs(pairs: list) -> dict:
    out = {}
    for k, v in pairs:
        if k.strip() in out:
            raise _Duplicate(k)
        out[k.strip()] = v
    return out


class _Duplicate(Exception):
    """A key given twice in a JSON object."""


def json_rows(text: str, file: str):
    """(rows as (line, {key: value}), no comments) of JSON lines text: one flat object per line,
    null as an empty cell."""
    rows = []
    for line, raw in enumerate(io.StringIO(text, newline=""), start=1):  # line by line, as csv_rows
        if not raw.strip():
            continue
        try:
            obj = json.loads(raw, parse_int=_json_number, parse_float=_json_number,
                             parse_constant=_json_constant, object_pairs_hook=_json_pairs)
        except json.JSONDecodeError as exc:
            raise MeasurementError(file, f"line {line}", f"not JSON ({exc.msg}, column {exc.colno})") from None
        except RecursionError:
            raise MeasurementError(file, f"line {line}", "nested too deeply: a record is one flat object") from None
        except _NotFinite as exc:
            raise MeasurementError(file, f"line {line}, column {raw.find(str(exc)) + 1}", f"{exc} is not a finite "
                                   "number") from None
        except _NotRepresentable as exc:
            number = str(exc)
            shown = number if len(number) <= 24 else f"{number[:12]}... ({len(number)} characters)"
            raise MeasurementError(file, f"line {line}, column {raw.find(number) + 1}", f"the number {shown} "
                                   f"overflows a float (beyond {np.finfo(float).max:.3g})") from None
        except _Duplicate as exc:
            raise MeasurementError(file, f"line {line}, column '{exc}'", "given twice") from None
        if not isinstance(obj, dict):
            raise MeasurementError(file, f"line {line}", "a JSON lines record is an object")
        for k, v in obj.items():
            if isinstance(v, (dict, list)):
                raise MeasurementError(file, f"line {line}, column '{k}'", f"a value is a number, a string or null, "
                                       f"not {'an object' if isinstance(v, dict) else 'an array'}")
        rows.append((line, {k: ("" if v is None else v) for k, v in obj.items()}))
    return rows, []
