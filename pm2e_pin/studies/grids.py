"""Grids of poses: the pose chart of a mechanism and the ``--grid``/``--fixed`` syntax of maps and sweeps.

A map visits poses given by coordinates of a **pose chart**:

- one end-effector: its coordinates as ``--ee`` takes them, ``x y rz`` (planar, m and rad) or
  ``x y z roll pitch yaw`` (spatial; URDF roll-pitch-yaw, rad);
- two end-effectors (a PM2E): each one's coordinates, prefixed ``e1.`` and ``e2.`` (``e1.x``,
  ``e2.yaw``), and the pair's position coordinates: the midpoint of their frame origins ``x y z``
  and the opening ``dx dy dz`` = origin of EE2 - origin of EE1 (planar: ``x y dx dy``). A
  gripper's opening and height (Mechanism IV: ``dx`` and ``z``) are coordinates of this chart.

Coordinates that the grid and ``--fixed`` leave out keep their values at the base pose (the
model's home pose, or ``--pose NAME``). ``--grid NAME=START:STOP:N,...`` gives N >= 2 values from
START to STOP (STOP > START), both included; the poses are visited in the grid's order, the last
coordinate fastest (the order of the CSV rows).

A grid whose map would not fit in memory is refused before anything is allocated
(:func:`check_size`): a map keeps :func:`pose_bytes` bytes a pose, and its result may take an
eighth of the physical memory (docs/maps.md, "How large a map can be").
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import Pm2eError
from ..kinematics.batched_screws import rpy_matrices
from ..model.mechanism import Mechanism
from ..model.poses import PLANAR_KEYS, SPATIAL_KEYS, Pose, named_pose, parse_assignments, pose_dict

PAIR_AXES = ("x", "y", "z")
#: the share of the physical memory a map's (or a sweep's) result may take: a map process was measured
#: to peak at 4.3 (Mechanism I) to 5.1 (Mechanism IV) times its result (docs/maps.md)
MEMORY_SHARE = 1 / 8
#: the physical memory assumed where the system does not say (os.sysconf)
ASSUMED_MEMORY = 8 << 30
#: N of START:STOP:N is written in at most this many digits (a larger N is beyond any memory)
MAX_DIGITS = 30


class GridError(Pm2eError):
    """A grid, a fixed coordinate or a pose chart coordinate is malformed or unknown."""


@dataclass(frozen=True)
class PoseChart:
    """The coordinates that place the end-effector(s) of a mechanism (module docstring)."""

    planar: bool
    end_effectors: tuple  # names, model order

    @property
    def own(self) -> tuple[str, ...]:
        """Each end-effector's own coordinates (unprefixed)."""
        return PLANAR_KEYS if self.planar else SPATIAL_KEYS

    @property
    def pair_axes(self) -> tuple[str, ...]:
        return PAIR_AXES[:2] if self.planar else PAIR_AXES

    @property
    def names(self) -> tuple[str, ...]:
        if len(self.end_effectors) == 1:
            return self.own
        per_ee = tuple(f"e{k + 1}.{c}" for k in range(2) for c in self.own)
        return per_ee + self.pair_axes + tuple("d" + a for a in self.pair_axes)

    def unit(self, name: str) -> str:
        return "rad" if name.split(".")[-1] in ("rz", "roll", "pitch", "yaw") else "m"

    def describe(self) -> str:
        """The chart in words, for titles and outputs."""
        if len(self.end_effectors) == 1:
            units = "x, y (m), rz (rad)" if self.planar else "x, y, z (m), roll, pitch, yaw (rad)"
            return f"pose chart: end-effector {units}"
        axes = " ".join(self.pair_axes)
        return (f"pose chart: midpoint {axes} and opening {' '.join('d' + a for a in self.pair_axes)} = EE2 - EE1 "
                f"(m) of the end-effector origins, e1./e2. each end-effector's own")

    def check(self, name: str, where: str) -> None:
        if name not in self.names:
            raise GridError(None, where, f"unknown coordinate '{name}' (the pose chart's: {', '.join(self.names)})")

    def placements(self, base: dict, values: dict, N: int, where: str = "--grid") -> dict:
        """End-effector name -> (R: N x 3 x 3, p: N x 3): the base placements (ee name -> SE3)
        with the coordinates in ``values`` (name -> array of N) changed (``where``: the grid's option)."""
        own = {}
        for k, ee in enumerate(self.end_effectors):
            d = pose_dict(base[ee], self.planar)
            prefix = f"e{k + 1}." if len(self.end_effectors) == 2 else ""
            own[ee] = {c: np.asarray(values.get(prefix + c, np.full(N, d[c])), dtype=float) for c in self.own}
        if len(self.end_effectors) == 2:
            e1, e2 = self.end_effectors
            for a in self.pair_axes:
                pair = [n for n in (a, "d" + a) if n in values]
                single = [n for n in (f"e1.{a}", f"e2.{a}") if n in values]
                if pair and single:
                    raise GridError(None, f"{where}/--fixed", f"'{pair[0]}' and '{single[0]}' both set the "
                                    f"end-effectors' {a}: give the pair coordinates ({a}, d{a}) or each "
                                    "end-effector's, not both")
                if not pair:
                    continue
                mid = values.get(a, (own[e1][a] + own[e2][a]) / 2)
                gap = values.get("d" + a, own[e2][a] - own[e1][a])
                own[e1][a], own[e2][a] = mid - gap / 2, mid + gap / 2
        out = {}
        for ee, c in own.items():
            if self.planar:
                R = rpy_matrices(np.zeros(N), np.zeros(N), c["rz"])
                p = np.stack((c["x"], c["y"], np.zeros(N)), axis=1)
            else:
                R = rpy_matrices(c["roll"], c["pitch"], c["yaw"])
                p = np.stack((c["x"], c["y"], c["z"]), axis=1)
            out[ee] = (R, p)
        return out


def pose_chart(mech: Mechanism) -> PoseChart:
    if len(mech.end_effectors) > 2:
        raise GridError(mech.files, None, f"a pose chart covers one or two end-effectors, the model has "
                        f"{len(mech.end_effectors)}")
    return PoseChart(mech.planar, tuple(mech.end_effectors))


@dataclass(frozen=True)
class Range:
    """``START:STOP:N`` as given: N >= 2 values from START to STOP > START, both included; nothing is
    allocated until :meth:`values` (N is checked against the memory first)."""

    start: float
    stop: float
    n: int

    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.n)


@dataclass(frozen=True)
class Axis:
    """One coordinate of a grid: its name, its range (N >= 2 increasing values) and its text."""

    name: str
    range: Range
    text: str  # as given, START:STOP:N

    @cached_property
    def values(self) -> np.ndarray:
        return self.range.values()

    @property
    def step(self) -> float:
        return float(self.values[1] - self.values[0])


@dataclass(frozen=True, eq=False)
class Grid:
    """A grid of poses: axes (the last varies fastest), fixed coordinates and the base pose."""

    chart: PoseChart
    axes: tuple  # Axis
    fixed: dict = field(default_factory=dict)  # name -> value
    base: Pose | None = None  # the pose that gives the coordinates neither set

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.range.n for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)  # a Python int: no overflow, however large the grid

    @property
    def varied(self) -> tuple[str, ...]:
        """The coordinates that vary from pose to pose (a map's minimum and maximum say where)."""
        return tuple(a.name for a in self.axes)

    @property
    def names(self) -> tuple[str, ...]:
        """The coordinate columns of a map's table: the grid's, then the fixed ones."""
        return tuple(a.name for a in self.axes) + tuple(self.fixed)

    def coordinates(self) -> dict:
        """name -> the coordinate's value at every grid point (flat, grid order), fixed ones included."""
        mesh = np.meshgrid(*[a.values for a in self.axes], indexing="ij")
        out = {a.name: m.ravel() for a, m in zip(self.axes, mesh)}
        out.update({k: np.full(self.size, v) for k, v in self.fixed.items()})
        return out

    def placements(self) -> dict:
        """End-effector name -> (R, p) of every grid point."""
        return self.chart.placements(self.base.ee, self.coordinates(), self.size)

    def neighbours(self) -> list[np.ndarray]:
        """For every grid point (flat index) the flat indices of the points one step away along an axis."""
        return grid_neighbours(self.shape)

    def describe(self) -> str:
        parts = [f"{a.name}={a.text}" for a in self.axes]
        fixed = ",".join(f"{k}={v:g}" for k, v in self.fixed.items())
        return ",".join(parts) + (f" (fixed {fixed})" if fixed else "") + \
            (f", other coordinates from pose '{self.base.name}'" if self.base is not None and self.base.name else "")


def grid_neighbours(shape: tuple) -> list[np.ndarray]:
    """For every point of a grid of ``shape`` (flat C-order index) the sorted flat indices of the
    points one step away along an axis."""
    n = int(np.prod(shape))
    idx = np.arange(n).reshape(shape)
    pairs = [np.stack([np.take(idx, range(s - 1), ax).ravel(), np.take(idx, range(1, s), ax).ravel()])
             for ax, s in enumerate(shape) if s > 1]
    lo, hi = np.concatenate(pairs, axis=1) if pairs else np.zeros((2, 0), dtype=int)
    rows, cols = np.concatenate([lo, hi]), np.concatenate([hi, lo])
    order = np.lexsort((cols, rows))
    return np.split(cols[order], np.searchsorted(rows[order], np.arange(1, n)))


def parse_axes(text: str, chart: PoseChart, where: str = "--grid") -> tuple:
    """``NAME=START:STOP:N,...`` into Axis objects, each name a coordinate of the chart, once."""
    axes, seen = [], set()
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, spec = (s.strip() for s in item.partition("="))
        if not sep:
            raise GridError(None, where, f"'{item}' is not NAME=START:STOP:N")
        chart.check(name, where)
        if name in seen:
            raise GridError(None, where, f"coordinate '{name}' given twice")
        seen.add(name)
        axes.append(Axis(name, parse_range(spec, f"{where}: {name}", chart.unit(name)), spec))
    if not axes:
        raise GridError(None, where, "no coordinate: give NAME=START:STOP:N,...")
    return tuple(axes)


def parse_range(spec: str, where: str, unit: str = "") -> Range:
    """``START:STOP:N``: N >= 2 values from START to STOP > START, both included, their step a
    number that a float resolves at both ends."""
    parts = [s.strip() for s in spec.split(":")]
    if len(parts) != 3:
        raise GridError(None, where, f"'{spec}' is not START:STOP:N")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise GridError(None, where, f"'{spec}': START and STOP must be numbers") from None
    n = _count(parts[2], spec, where)
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise GridError(None, where, f"'{spec}': START and STOP must be finite")
    if n < 2:
        raise GridError(None, where, f"'{spec}': N = {n} points: a grid axis needs at least 2 (a single value "
                        "belongs in --fixed)")
    step = (stop - start) / (n - 1)
    if not stop > start:
        raise GridError(None, where, f"'{spec}': the step is {step:g} {unit}: STOP must be greater than START".strip())
    if not math.isfinite(stop - start):
        raise GridError(None, where, f"'{spec}': STOP - START overflows a float (beyond {np.finfo(float).max:.3g})")
    if step < np.finfo(float).tiny:
        raise GridError(None, where, f"'{spec}': the step {step:.3g} is below the smallest normal float "
                        f"({np.finfo(float).tiny:.3g})")
    if not (start + step > start and stop - step < stop):
        raise GridError(None, where, f"'{spec}': the step {step:.3g} is below the resolution of a float at "
                        f"{max(abs(start), abs(stop)):g}: the points would not be distinct")
    return Range(start, stop, n)


def _count(text: str, spec: str, where: str) -> int:
    """N of START:STOP:N: digits only (``1e3``, ``1_000`` are not counts), at most MAX_DIGITS of them."""
    if not re.fullmatch(r"[+-]?[0-9]+", text):
        raise GridError(None, where, f"'{_short(spec)}': N must be a whole number of points, in digits")
    digits = text.lstrip("+-").lstrip("0")
    if len(digits) > MAX_DIGITS:
        raise GridError(None, where, f"'{_short(spec)}': N has {len(digits)} digits: more points than any memory "
                        f"holds (at most {MAX_DIGITS} digits)")
    return int(text)


def _short(text: str, width: int = 40) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def memory_budget() -> int:
    """The bytes a map's or a sweep's result may take: MEMORY_SHARE of the physical memory."""
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - a system that does not say
        memory = ASSUMED_MEMORY
    return int(memory * MEMORY_SHARE)


def pose_bytes(mech: Mechanism, coordinates: int, metrics: int) -> int:
    """The bytes a map keeps a pose (docs/maps.md): 8 each number of K, the wrench, q and the residual,
    1 each the reachable flag and the route, 8 each coordinate and metric."""
    from ..statics.subspace import declared_axes
    n = len(declared_axes(mech))
    return 8 * (n * n + n + mech.model.nq + 1) + 2 + 8 * (coordinates + metrics)


def check_size(count: int, each: int, where: str, what: str) -> None:
    """Refuse ``count`` items (poses, designs) of ``each`` bytes beyond :func:`memory_budget`,
    before any is allocated: the message names the option, the size and the limit."""
    budget = memory_budget()
    if count * each > budget:
        raise GridError(None, where, f"{_number(count)} {what}s would take {_bytes(count * each)} at {each} bytes "
                        f"a {what}; the limit is {_bytes(budget)} (an eighth of the physical memory, "
                        f"docs/maps.md): at most {_number(budget // each)} {what}s")


def _number(n: int) -> str:
    text = str(n)
    return f"{n:,}" if len(text) <= 15 else f"{text[0]}.{text[1:3]}e{len(text) - 1}"


def _bytes(n: int) -> str:
    for unit, size in (("EiB", 1 << 60), ("PiB", 1 << 50), ("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20)):
        if n >= size:
            return f"{_number(n // size) if n // size >= 1000 else f'{n / size:.3g}'} {unit}"
    return f"{n} bytes"


def parse_fixed(text: str | None, chart: PoseChart, taken: tuple = (), by: str = "an axis of the grid") -> dict:
    """``NAME=VALUE,...``: coordinates held at a value (not in the grid, or not a column of a pose list: ``by``)."""
    values = parse_assignments(text or "", chart.names, "--fixed", "coordinate", GridError)
    clash = [name for name in values if name in taken]
    if clash:
        raise GridError(None, "--fixed", f"coordinate '{clash[0]}' is already {by}")
    return values


def make_grid(mech: Mechanism, grid: str, fixed: str | None = None, base: str | Pose | None = None,
              where: str = "--grid", metrics: int = 0) -> Grid:
    """The grid of ``--grid``/``--fixed`` over the pose chart of ``mech``, other coordinates from ``base``
    (a pose name or Pose; default: the home pose). ``where`` names the option in messages (a sweep's
    ``--over``); a grid whose map (with ``metrics`` metrics) would not fit in memory is refused."""
    chart = pose_chart(mech)
    axes = parse_axes(grid, chart, where)
    fixed_values = parse_fixed(fixed, chart, tuple(a.name for a in axes))
    g = Grid(chart, axes, fixed_values, base_pose(mech, base, where))
    check_size(g.size, pose_bytes(mech, len(g.names), metrics), where, "pose")
    g.chart.placements(g.base.ee, {k: np.zeros(1) for k in g.names}, 1, where)  # conflicts between coordinates
    return g


def base_pose(mech: Mechanism, base: str | Pose | None, where: str) -> Pose:
    """The pose that gives the coordinates a grid or a pose list leaves out: ``base`` (a pose name or
    Pose; default: the home pose), its end-effector placements (a pose by joint values: where it puts them)."""
    if base is None:
        if mech.home_pose is None:
            raise GridError(mech.files, where, "the model has no named pose to take the other coordinates from")
        base = mech.home_pose
    pose = named_pose(mech, base) if isinstance(base, str) else base
    if any(n not in pose.ee for n in mech.end_effectors):
        from ..kinematics.assembly import assemble
        pose = Pose(dict(assemble(mech, pose).ee), pose.name)
    return pose
