"""Axis labels, SI units, and matrices and vectors that carry them.

The analysis space of a mechanism is spatial (``rx ry rz x y z``) or planar (``rz x y``,
the rows the thesis keeps, Sect. 2.2); a PM2E prefixes each end-effector's axes (``e1.``,
``e2.``). Every matrix the package returns or prints is a :class:`LabelledMatrix`: a
stiffness matrix never travels without its labels, and its units follow from them.
Serves every stage of the package; imports nothing of it but this.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SPATIAL_AXES = ("rx", "ry", "rz", "x", "y", "z")
PLANAR_AXES = ("rz", "x", "y")
#: rows of a spatial screw kept by a planar analysis (the thesis drops entries 1, 2, 6)
PLANAR_ROWS = (2, 3, 4)


def axes_for(planar: bool, prefix: str = "") -> tuple[str, ...]:
    """Axis labels of the analysis space, optionally prefixed (``e1.``)."""
    axes = PLANAR_AXES if planar else SPATIAL_AXES
    return tuple(prefix + a for a in axes)


def ee_axes(planar: bool, count: int) -> tuple[str, ...]:
    """The axes of a mechanism's analysis: one end-effector ``rx ... z`` (planar ``rz x y``); several,
    each one's prefixed (``e1.rx ... e2.z``)."""
    if count == 1:
        return axes_for(planar)
    return sum((axes_for(planar, f"e{i + 1}.") for i in range(count)), ())


def analysis_rows(planar: bool) -> list[int]:
    """Indices of the spatial screw rows kept by the analysis."""
    return list(PLANAR_ROWS) if planar else list(range(6))


def is_rotational(axis: str) -> bool:
    return axis.split(".")[-1].startswith("r")


def unit_of(row_axis: str, col_axis: str) -> str:
    """SI unit of a stiffness entry ``K[row, col]`` (moment/force per rad/m)."""
    num = "N m" if is_rotational(row_axis) else "N"
    den = "rad" if is_rotational(col_axis) else "m"
    return f"{num}/{den}"


def compliance_unit(row_axis: str, col_axis: str) -> str:
    """SI unit of a compliance entry ``C[row, col]`` (rad or m per N m or N)."""
    den = "(N m)" if is_rotational(col_axis) else "N"
    return f"{twist_unit(row_axis)}/{den}"


def wrench_unit(axis: str) -> str:
    return "N m" if is_rotational(axis) else "N"


def twist_unit(axis: str) -> str:
    return "rad" if is_rotational(axis) else "m"


@dataclass(frozen=True)
class LabelledMatrix:
    values: np.ndarray
    rows: tuple[str, ...]
    cols: tuple[str, ...]
    quantity: str = "stiffness"  # or "compliance": which units its entries have

    def __post_init__(self):
        if self.values.shape != (len(self.rows), len(self.cols)):
            raise ValueError(f"shape {self.values.shape} does not match the labels")

    def __getitem__(self, key: tuple[str, str]) -> float:
        r, c = key
        return float(self.values[self.rows.index(r), self.cols.index(c)])

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.values, dtype=dtype)

    @property
    def T(self) -> "LabelledMatrix":
        return LabelledMatrix(self.values.T.copy(), self.cols, self.rows, self.quantity)

    def _unit(self, row: str, col: str) -> str:
        return compliance_unit(row, col) if self.quantity == "compliance" else unit_of(row, col)

    def units(self) -> list[list[str]]:
        return [[self._unit(r, c) for c in self.cols] for r in self.rows]

    def to_text(self, title: str = "", digits: int = 4) -> str:
        """Aligned table with row and column labels, then the unit of each block.

        Entries below 1e-10 of the largest are printed as 0 (round-off); an entry that is not
        finite is printed as ``inf`` or ``nan``, never as a number (the analyses refuse such
        results before they get here: :func:`pm2e_pin.cartesian_stiffness.check_finite`).
        """
        scale = _scale(self.values)
        cells = [[_fmt(v, scale, digits) for v in row] for row in self.values]
        width = max([len(c) for row in cells for c in row] + [len(c) for c in self.cols]) + 2
        label_w = max(len(r) for r in self.rows) + 2
        lines = [title] if title else []
        lines.append(" " * label_w + "".join(c.rjust(width) for c in self.cols))
        for r, row in zip(self.rows, cells):
            lines.append(r.ljust(label_w) + "".join(c.rjust(width) for c in row))
        units = []
        for r in ("rotation", "translation"):
            for c in ("rotation", "translation"):
                if any(is_rotational(a) == (r == "rotation") for a in self.rows) and \
                        any(is_rotational(a) == (c == "rotation") for a in self.cols):
                    u = self._unit("r" if r == "rotation" else "x", "r" if c == "rotation" else "x")
                    units.append(f"{r} rows x {c} columns: {u}")
        lines.append("units: " + "; ".join(units))
        return "\n".join(lines)


def _scale(values: np.ndarray) -> float:
    """The largest finite |entry| (0 if there is none)."""
    finite = np.abs(values[np.isfinite(values)])
    return float(finite.max(initial=0.0))


def _fmt(v: float, scale: float, digits: int) -> str:
    if not np.isfinite(v):
        return str(float(v))  # "inf", "-inf", "nan": not a number, and not hidden as 0
    return "0" if abs(v) <= 1e-10 * scale else f"{v:.{digits}g}"


@dataclass(frozen=True)
class LabelledVector:
    values: np.ndarray
    axes: tuple[str, ...]

    def __getitem__(self, axis: str) -> float:
        return float(self.values[self.axes.index(axis)])

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.values, dtype=dtype)

    def to_text(self, title: str = "", digits: int = 6, units: str = "wrench") -> str:
        """``rz=0.1 N m  x=2 N ...``; ``units="twist"`` for a twist (rad, m)."""
        scale = _scale(self.values)
        unit = twist_unit if units == "twist" else wrench_unit
        parts = [f"{a}={_fmt(v, scale, digits)} {unit(a)}" for a, v in zip(self.axes, self.values)]
        return (title + " " if title else "") + "  ".join(parts)

    def as_dict(self) -> dict:
        return {a: float(v) for a, v in zip(self.axes, self.values)}
