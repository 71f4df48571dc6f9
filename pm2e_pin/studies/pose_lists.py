"""A list of poses in the pose chart's coordinates (``pm2e map --poses FILE``): a trajectory, samples.

The file is a CSV table (UTF-8; ``#`` lines before the header are comments, blank lines are
skipped): a header of pose-chart coordinates (:mod:`.grids`: ``x y rz``, ``x y z roll pitch yaw``,
a PM2E's ``e1.x`` ... ``dx``), each in SI units (m, rad), then one pose per row, every cell a finite
number. Coordinates the file leaves out are ``--fixed`` or the base pose's, as for a grid. The
poses are mapped in the file's order, each seeded from its nearest solved neighbour in pose space
(:mod:`.map_chunks`), and a map's table has one row per pose, in that order. Each problem names the
file, the line and the column.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..files import read_bytes
from ..model.mechanism import Mechanism
from ..model.poses import Pose
from .grids import GridError, PoseChart, base_pose, check_size, parse_fixed, pose_bytes, pose_chart
from .measurement_rows import csv_rows, file_text

WHERE = "--poses"
MAX_BYTES = 256 << 20  # a pose list is text: 256 MiB holds millions of poses


@dataclass(frozen=True, eq=False)
class PoseList:
    """Poses by coordinates of the pose chart: the file's columns (one value a pose), fixed
    coordinates and the base pose; what a map of them needs from a grid."""

    chart: PoseChart
    file: str
    values: dict  # coordinate name -> (N) values, the file's columns in its order
    fixed: dict = field(default_factory=dict)
    base: Pose | None = None

    @property
    def size(self) -> int:
        return len(next(iter(self.values.values())))

    @property
    def shape(self) -> tuple[int]:
        return (self.size,)

    @property
    def varied(self) -> tuple[str, ...]:
        return tuple(self.values)

    @property
    def names(self) -> tuple[str, ...]:
        """The coordinate columns of a map's table: the file's, then the fixed ones."""
        return tuple(self.values) + tuple(self.fixed)

    def coordinates(self) -> dict:
        out = dict(self.values)
        out.update({k: np.full(self.size, v) for k, v in self.fixed.items()})
        return out

    def placements(self) -> dict:
        """End-effector name -> (R, p) of every pose."""
        return self.chart.placements(self.base.ee, self.coordinates(), self.size, WHERE)

    def pose(self, k: int) -> Pose:
        """Pose ``k`` as a :class:`Pose`."""
        import pinocchio as pin
        return Pose({name: pin.SE3(R[k], p[k]) for name, (R, p) in self.placements().items()})

    def describe(self) -> str:
        fixed = ",".join(f"{k}={v:g}" for k, v in self.fixed.items())
        return (f"{self.size} poses of {self.file} ({', '.join(self.values)})" + (f" (fixed {fixed})" if fixed else "")
                + (f", other coordinates from pose '{self.base.name}'" if self.base is not None and self.base.name
                   else ""))


def read_pose_list(mech: Mechanism, path: str, fixed: str | None = None, base: str | Pose | None = None,
                   metrics: int = 0) -> PoseList:
    """The poses of the CSV file ``path`` (module docstring) over the pose chart of ``mech``."""
    chart = pose_chart(mech)
    rows, _ = csv_rows(file_text(read_bytes(path, "pose list", GridError, MAX_BYTES), path), path)
    if not rows:
        raise GridError(path, None, "has a header but no pose")
    header = list(rows[0][1])
    for i, name in enumerate(header):
        if name not in chart.names:
            raise GridError(path, f"the header, column {i + 1}",
                            f"'{name}' is not a coordinate of the pose chart ({chart.describe()})")
    values = {name: np.empty(len(rows)) for name in header}
    for k, (line, row) in enumerate(rows):
        for i, name in enumerate(header):
            try:
                v = float(row[name])
            except ValueError:
                raise GridError(path, f"line {line}, column {i + 1}", f"'{row[name]}' is not a number "
                                f"({name}, {chart.unit(name)})") from None
            if not math.isfinite(v):
                raise GridError(path, f"line {line}, column {i + 1}", f"{name} is {row[name]}, not a finite number")
            values[name][k] = v
    fixed_values = parse_fixed(fixed, chart, tuple(header), f"a column of {path}")
    poses = PoseList(chart, path, values, fixed_values, base_pose(mech, base, WHERE))
    check_size(poses.size, pose_bytes(mech, len(poses.names), metrics), WHERE, "pose")
    poses.chart.placements(poses.base.ee, {k: np.zeros(1) for k in poses.names}, 1, WHERE)  # conflicts
    return poses
