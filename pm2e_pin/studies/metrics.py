"""Scalar measures of a stiffness matrix, by name, for maps and sweeps (``--metric``).

Each metric maps K (n x n, axes ``rx ry rz x y z``, planar ``rz x y``; a PM2E's ``e1.*`` then
``e2.*``) to one number with a unit:

``kmin-trans``, ``kmax-trans`` (N/m), ``kmin-rot``, ``kmax-rot`` (N m/rad)
    the smallest and largest eigenvalue of the symmetric part of K's translational (rotational)
    block: the least and most stiffness x^T K x / x^T x against a translation (rotation) with the
    other directions held. ``cond-trans``, ``cond-rot`` (1): their ratio, max |lambda| / min |lambda|.
``cond`` (1)
    the 2-norm condition number of K with its rotations scaled by the mechanism's size L (the
    extent of its chains at the home pose): D K D with D = 1/L on rotations, so that every entry
    is in N/m and the number does not depend on the unit of length.
``compliance-along=fx`` (m/N; a moment: rad/(N m))
    u^T K^-1 u: the displacement along the unit wrench direction u under a unit wrench along it.
    Several components with weights: ``compliance-along=fx:1,fy:1`` (normalised); forces or moments,
    not both.
``deflection:fx=1,fz=-2`` (m), ``deflection-rot:mz=0.1`` (rad)
    the translation (rotation) of the reference point under that wrench (N, N m at the reference
    point, world axes): |dp| of dx = K^-1 w, the linear deflection at the pose.
``K[x,x]``
    one entry of K, in its unit (``K[rz,x]``: N m/m).

A PM2E's block metrics name an end-effector, ``e1.kmin-trans`` (its diagonal block of K: the other
end-effector held), or the relative motion, ``rel.kmin-trans``: the stiffness against a relative
displacement dx_e2 - dx_e1 under equal and opposite wrenches on the two end-effectors, both free,
K_rel = (D K^-1 D^T)^-1 with D = [-I, I] restricted to the block's directions. Its wrench
components are prefixed (``compliance-along=e1.fx``, ``deflection:e1.fz=-1,e2.fz=-1``);
``deflection`` is then the larger of the two end-effectors' translations, ``e1.deflection:...`` one
of them. Where K is singular and the wrench loads a free direction (Mechanism III's end-effector
rotations), there is no value (not a number, never printed as one).
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from ..errors import Pm2eError
from ..labelled import is_rotational, unit_of

BLOCK_METRICS = {  # name -> (block, statistic, unit, better)
    "kmin-trans": ("trans", "min", "N/m", "higher"), "kmax-trans": ("trans", "max", "N/m", "higher"),
    "kmin-rot": ("rot", "min", "N m/rad", "higher"), "kmax-rot": ("rot", "max", "N m/rad", "higher"),
    "cond-trans": ("trans", "cond", "1", "lower"), "cond-rot": ("rot", "cond", "1", "lower"),
}
FORMS = tuple(BLOCK_METRICS) + ("cond", "compliance-along=DIR", "deflection:LOAD", "deflection-rot:LOAD",
                                "K[ROW,COL]")
WRENCH = {"mx": "rx", "my": "ry", "mz": "rz", "fx": "x", "fy": "y", "fz": "z"}
FREE_TOL = 1e-9  # singular values below this fraction of the largest are free directions of K


class MetricError(Pm2eError):
    """A metric name is unknown or malformed for this mechanism."""


@dataclass(frozen=True)
class Metric:
    """A named measure of K (module docstring): ``values(K, axes)`` gives it for a batch of K."""

    name: str
    kind: str  # "block", "cond", "compliance", "deflection", "entry"
    unit: str
    better: str  # "higher", "lower" or "magnitude" (smaller |value| is better)
    prefix: str = ""  # "", "e1.", "e2." or "rel."
    block: str = ""  # "trans" or "rot"
    statistic: str = ""  # "min", "max", "cond"
    vector: tuple = ()  # (axis label, weight) of a direction or a load
    entry: tuple = ()  # (row, col)
    length: float = 1.0  # the characteristic length of ``cond`` (m)

    def values(self, K: np.ndarray, axes: tuple) -> np.ndarray:
        """The metric of every K of a batch (N x n x n) whose axes are ``axes``."""
        axes = tuple(axes)
        if self.kind == "entry":
            return K[:, axes.index(self.entry[0]), axes.index(self.entry[1])].copy()
        if self.kind == "cond":
            return _condition(K, axes, self.length, self.prefix)
        if self.kind == "block":
            sym = _block(K, axes, self.prefix, self.block)
            lam = np.linalg.eigvalsh(sym)
            if self.statistic == "min":
                return lam[:, 0]
            if self.statistic == "max":
                return lam[:, -1]
            a = np.abs(lam)
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where(a.min(axis=1) > 0, a.max(axis=1) / a.min(axis=1), np.inf)
        u = np.zeros(len(axes))
        for a, w in self.vector:
            u[axes.index(a)] = w
        scale = float(np.abs(u).max())
        u = u / scale  # its largest component 1: nothing overflows or underflows when it is squared
        if self.kind == "compliance":
            u = u / np.linalg.norm(u)
            dx, ok = _solve(K, u)
            return np.where(ok, dx @ u, np.inf)
        dx, ok = _solve(K, u)  # the deflection under the load / scale (it is linear in the load)
        rot = self.block == "rot"
        groups = [p for p in ("e1.", "e2.") if any(a.startswith(p) for a in axes)] or [""]
        if self.prefix in ("e1.", "e2."):
            groups = [self.prefix]
        out = np.zeros(len(K))
        for g in groups:
            cols = [k for k, a in enumerate(axes) if a.startswith(g) and is_rotational(a) == rot]
            out = np.maximum(out, np.linalg.norm(dx[:, cols], axis=1))
        return self._times(np.where(ok, out, np.inf), scale)

    def _times(self, values: np.ndarray, scale: float) -> np.ndarray:
        """``values * scale``, refused by name where a finite value leaves the normal floats (it
        overflows, or a non-zero value underflows)."""
        with np.errstate(over="ignore", under="ignore"):
            out = values * scale
        finite = np.isfinite(values)
        over = finite & ~np.isfinite(out)
        under = finite & (values != 0) & (np.abs(out) < np.finfo(float).tiny)
        for lost, problem in ((over, f"overflows a float (beyond {np.finfo(float).max:.3g} {self.unit})"),
                              (under, f"is below the smallest normal float ({np.finfo(float).tiny:.3g} {self.unit})")):
            if lost.any():
                raise MetricError(None, "--metric", f"'{self.name}': the deflection {problem} at {int(lost.sum())} "
                                  f"of {len(values)} poses: give a load of another size")
        return out

    def worst(self, values: np.ndarray) -> float:
        """The worst of finite ``values`` (NaN if none): the least of a stiffness, the most of a
        compliance, deflection or condition number, the largest |value| of an off-diagonal entry.
        An infinite compliance (a free direction) is the worst there is."""
        v = values[~np.isnan(values)]
        if not len(v):
            return float("nan")
        if self.better == "higher":
            return float(v.min())
        if self.better == "lower":
            return float(v.max())
        return float(np.abs(v).max())

    def mean(self, values: np.ndarray) -> float:
        return finite_mean(values)


def finite_mean(values: np.ndarray) -> float:
    """The mean of the finite ``values`` (NaN if none), summed as fractions of the largest magnitude:
    values near the largest float do not overflow their sum."""
    v = values[np.isfinite(values)]
    if not len(v):
        return float("nan")
    top = float(np.abs(v).max())
    return top * float(np.mean(v / top)) if top > 0 else 0.0


def _block_axes(axes: tuple, prefix: str, block: str) -> list[int]:
    want_rot = block == "rot"
    p = prefix if prefix in ("e1.", "e2.") else ""
    return [k for k, a in enumerate(axes) if a.startswith(p) and is_rotational(a) == want_rot]


def _block(K: np.ndarray, axes: tuple, prefix: str, block: str) -> np.ndarray:
    """The symmetric part of the block of K (or of the relative stiffness for ``rel.``)."""
    if prefix == "rel.":
        B = _relative(K, axes, block)
    else:
        idx = _block_axes(axes, prefix, block)
        B = K[:, idx][:, :, idx]
    return 0.5 * (B + np.swapaxes(B, 1, 2))


def _relative(K: np.ndarray, axes: tuple, block: str) -> np.ndarray:
    """(T K^-1 T^T)^-1 with T the rows of D = [-I, I] of the block's directions: the stiffness against
    the relative motion of the two end-effectors under equal and opposite wrenches. NaN where the
    wrenches reach a free direction of K."""
    e1 = _block_axes(axes, "e1.", block)
    e2 = _block_axes(axes, "e2.", block)
    T = np.zeros((len(e1), len(axes)))
    T[np.arange(len(e1)), e1] = -1.0
    T[np.arange(len(e2)), e2] = 1.0
    X, ok = _solve(K, T.T)  # K^-1 T^T, N x n x m
    C = np.einsum("mk,nkl->nml", T, X)
    out = np.full(C.shape, np.nan)
    good = ok.all(axis=-1) if ok.ndim > 1 else ok
    if good.any():
        out[good] = np.linalg.inv(C[good])
    return out


def _solve(K: np.ndarray, rhs: np.ndarray):
    """K^-1 rhs for each K of a batch (rhs: n, or n x m), by the pseudo-inverse; ``ok`` where the
    answer is defined: rhs orthogonal to K's free directions on both sides (within FREE_TOL)."""
    U, s, Vt = np.linalg.svd(K)
    scale = s[:, :1]
    keep = s > FREE_TOL * np.maximum(scale, 1e-300)
    sinv = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    vec = rhs.ndim == 1
    R = rhs[:, None] if vec else rhs
    UtR = np.einsum("nki,kj->nij", U, R)
    X = np.einsum("nik,nk,nkj->nij", np.swapaxes(Vt, 1, 2), sinv, UtR)
    free = (~keep).astype(float)
    left = np.einsum("nk,nkj->nj", free, UtR ** 2)  # rhs in the left null space: no solution
    right = np.einsum("nk,nkj->nj", free, np.einsum("nki,ij->nkj", Vt, R) ** 2)  # a free motion along it
    size = np.einsum("ij,ij->j", R, R)[None]
    ok = (left <= (FREE_TOL ** 2) * size) & (right <= (FREE_TOL ** 2) * size)
    ok &= np.isfinite(K).all(axis=(1, 2))[:, None]
    if vec:
        return X[:, :, 0], ok[:, 0]
    return X, ok


def _condition(K: np.ndarray, axes: tuple, length: float, prefix: str) -> np.ndarray:
    """2-norm condition number of D K D (rotations scaled by 1/length), of the block of ``prefix``."""
    if prefix in ("e1.", "e2."):
        idx = [k for k, a in enumerate(axes) if a.startswith(prefix)]
        K = K[:, idx][:, :, idx]
        axes = tuple(axes[k] for k in idx)
    elif prefix == "rel.":
        raise MetricError(None, "--metric", "rel.cond is not defined: use rel.cond-trans or rel.cond-rot")
    d = np.array([1.0 / length if is_rotational(a) else 1.0 for a in axes])
    s = np.linalg.svd(K * d[None, :, None] * d[None, None, :], compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s[:, -1] > FREE_TOL * s[:, 0], s[:, 0] / s[:, -1], np.inf)


# ----------------------------------------------------------------------------- names


def split_metrics(text: str) -> list[str]:
    """``--metric kmin-trans,cond,deflection:fx=1,fz=-2,K[x,y]`` into metric names: a comma starts a
    new metric unless what follows continues the previous one (a load's or a direction's next
    component, the column of ``K[``)."""
    out: list[str] = []
    for token in (t.strip() for t in text.split(",")):
        if not token:
            continue
        if out and (out[-1].startswith("K[") and not out[-1].endswith("]") or _continues(out[-1], token)):
            out[-1] += "," + token
        else:
            out.append(token)
    return out


def _continues(previous: str, token: str) -> bool:
    name = token.split("=")[0].split(":")[0]
    component = name.split(".")[-1] in WRENCH
    head = previous.split(":")[0].split("=")[0]
    if head.split(".")[-1] in ("deflection", "deflection-rot"):
        return component and "=" in token
    if head.split(".")[-1] == "compliance-along":
        return component and "=" not in token
    return False


def parse_metrics(mech, names, length: float | None = None) -> list[Metric]:
    """Metrics by name (a sequence, or one ``--metric`` string), checked against the mechanism."""
    if isinstance(names, str):
        names = split_metrics(names)
    if length is None:
        from ..kinematics.assembly import home_configuration, mechanism_size
        length = mechanism_size(mech, home_configuration(mech).q)
    from ..statics.subspace import declared_axes
    axes = declared_axes(mech)
    out, seen = [], set()
    for name in names:
        if name in seen:
            raise MetricError(None, "--metric", f"'{name}' given twice")
        seen.add(name)
        out.append(parse_metric(name, axes, len(mech.end_effectors) == 2, length))
    return out


def parse_metric(name: str, axes: tuple, pm2e: bool, length: float = 1.0) -> Metric:
    """One metric name (module docstring) for K on ``axes``."""
    where = "--metric"
    if name.startswith("K[") and name.endswith("]"):
        parts = [p.strip() for p in name[2:-1].split(",")]
        if len(parts) != 2 or any(p not in axes for p in parts):
            raise MetricError(None, where, f"'{name}': give K[ROW,COL] with ROW and COL among {' '.join(axes)}")
        better = "higher" if parts[0] == parts[1] else "magnitude"
        return Metric(name, "entry", unit_of(*parts), better, entry=tuple(parts))
    prefix, rest = "", name
    for p in ("e1.", "e2.", "rel."):
        if name.startswith(p):
            prefix, rest = p, name[len(p):]
    if prefix and not pm2e:
        raise MetricError(None, where, f"'{name}': the prefix '{prefix}' names an end-effector of a PM2E; this "
                          f"model has one end-effector: use '{rest}'")
    base = rest.split("=")[0].split(":")[0]
    if base in BLOCK_METRICS:
        if rest != base:
            raise MetricError(None, where, f"'{name}' takes no value")
        if pm2e and not prefix:
            raise MetricError(None, where, f"'{name}': a PM2E has one per end-effector and one for the relative "
                              f"motion: e1.{name}, e2.{name} or rel.{name}")
        block, stat, unit, better = BLOCK_METRICS[base]
        if not _has_block(axes, prefix, block):
            kind = "translational" if block == "trans" else "rotational"
            raise MetricError(None, where, f"'{name}': K ({' '.join(axes)}) has no {kind} directions")
        return Metric(name, "block", unit, better, prefix, block, stat)
    if base == "cond":
        if rest != "cond":
            raise MetricError(None, where, f"'{name}' takes no value")
        _condition(np.eye(len(axes))[None], axes, length, prefix)  # rel.cond: the error
        return Metric(name, "cond", "1", "lower", prefix, length=length)
    if base == "compliance-along":
        if not rest.startswith("compliance-along="):
            raise MetricError(None, where, f"'{name}': give compliance-along=fx (or fx:1,fy:1)")
        vec = _direction(name, rest[len("compliance-along="):], axes, prefix)
        rot = {is_rotational(a) for a, _ in vec}
        if len(rot) > 1:
            raise MetricError(None, where, f"'{name}': a direction of forces or of moments, not both (their "
                              "compliances have different units)")
        return Metric(name, "compliance", "rad/(N m)" if rot.pop() else "m/N", "lower", prefix, vector=vec)
    if base in ("deflection", "deflection-rot"):
        if not rest.startswith(base + ":"):
            raise MetricError(None, where, f"'{name}': give {base}:fx=1,fz=-2 (the load, N and N m)")
        if prefix == "rel.":
            raise MetricError(None, where, f"'{name}': a deflection is of an end-effector: e1. or e2.")
        vec = _load(name, rest[len(base) + 1:], axes)
        rot = base == "deflection-rot"
        return Metric(name, "deflection", "rad" if rot else "m", "lower", prefix, "rot" if rot else "trans",
                      vector=vec)
    forms = [f.split("=")[0].split(":")[0].split("[")[0] for f in FORMS]
    close = difflib.get_close_matches(base, forms, n=3, cutoff=0.5)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise MetricError(None, where, f"unknown metric '{name}'{hint}; the metrics: {', '.join(FORMS)}")


def _has_block(axes, prefix, block) -> bool:
    return bool(_block_axes(axes, "e1." if prefix == "rel." else prefix, block))


def _component(name: str, text: str, axes: tuple) -> str:
    """A wrench component (``fx``, ``e1.mz``) as the axis label of K it acts along."""
    prefix, _, comp = text.rpartition(".")
    if comp not in WRENCH:
        raise MetricError(None, "--metric", f"'{name}': '{text}' is not a wrench component (fx fy fz mx my mz)")
    label = (prefix + "." if prefix else "") + WRENCH[comp]
    if label not in axes:
        pm2e = any(a.startswith("e1.") for a in axes)
        hint = " (a PM2E's components name their end-effector: e1.fx, e2.fx)" if pm2e and not prefix else ""
        raise MetricError(None, "--metric", f"'{name}': K has no axis for '{text}' (its axes: "
                          f"{' '.join(axes)}){hint}")
    return label


def _direction(name: str, text: str, axes: tuple, prefix: str) -> tuple:
    out = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        comp, sep, weight = item.partition(":")
        try:
            w = float(weight) if sep else 1.0
        except ValueError:
            raise MetricError(None, "--metric", f"'{name}': '{weight}' is not a number") from None
        out.append((_component(name, (prefix if prefix in ("e1.", "e2.") and "." not in comp else "") + comp,
                               axes), w))
    if not out or not any(w for _, w in out) or not all(np.isfinite(w) for _, w in out):
        raise MetricError(None, "--metric", f"'{name}': the direction needs a finite non-zero weight")
    return tuple(out)


def _load(name: str, text: str, axes: tuple) -> tuple:
    out = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        comp, sep, value = item.partition("=")
        if not sep:
            raise MetricError(None, "--metric", f"'{name}': '{item}' is not COMPONENT=VALUE")
        try:
            v = float(value)
        except ValueError:
            raise MetricError(None, "--metric", f"'{name}': '{value}' is not a number") from None
        if not np.isfinite(v):
            raise MetricError(None, "--metric", f"'{name}': '{value}' is not finite")
        out.append((_component(name, comp, axes), v))
    if not out:
        raise MetricError(None, "--metric", f"'{name}': no load")
    return tuple(out)


def evaluate(specs: list[Metric], K: np.ndarray, reachable: np.ndarray, mech, axes) -> tuple[dict, dict]:
    """name -> values (N; NaN where the pose is not reachable) and name -> unit."""
    values, units = {}, {}
    idx = np.flatnonzero(reachable)
    for m in specs:
        v = np.full(len(K), np.nan)
        if len(idx):
            v[idx] = m.values(K[idx], axes)
        values[m.name], units[m.name] = v, m.unit
    return values, units
