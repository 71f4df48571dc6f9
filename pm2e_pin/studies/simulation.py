"""Synthetic measurements: ``pm2e simulate-measurements``, for testing and for planning an experiment.

At each pose and for each displacement the "true" wrench changes come from one model (``truth``:
a K variant, ``-rigid`` without structural compliance, or ``differential``, the re-assembled
rigid model), predicted exactly as ``pm2e validate`` predicts them (:mod:`.validation`). The
sensor's readings before and after, in its frame that moves with the end-effector, are the
static wrench at the pose and that plus the true change, each with optional Gaussian noise
and quantised to the sensor resolution. Positioning noise scales the imposed displacement by a
random factor (its size off by ``dp`` or ``dphi``, its direction kept, so that a motion along
the degrees of freedom stays one); the record keeps the nominal displacement, as an experimenter
would. Noise is off unless asked for, and seeded. Records the truth cannot give (a displaced
pose the joints cannot reach, for ``differential``) are reported, not written.

The default protocol of a bundled mechanism is the thesis's measurement plan
(:data:`~.published.MEASUREMENT_PLANS`: Table 3.1 with three displacements for Mechanism I,
Table 6.1 with four displacements of 5 mm for Mechanism III, ...).
"""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .. import __version__
from ..errors import Pm2eError
from ..labelled import is_rotational
from ..model.mechanism import Mechanism
from ..model.poses import Pose
from ..statics.frames import wrench_map
from . import published
from .differential import wrenches_in
from .measurements import SI, UNITS, Record, displacement_axes, parse_pose_cell, pose_cell, sensor_axes, sensor_frame
from .validation import check_seed, model_names
from .wrench_changes import (
    Poses,
    Unavailable,
    displaced_placements,
    ee_index,
    frames_with,
    predicted_change,
    static_prediction,
)

QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\d\s].*)?$")


class SimulationError(Pm2eError):
    """Bad simulation options."""


def parse_quantity(text: str, kind: str, where: str) -> float:
    """``5mm`` -> 0.005 (the unit is required: a length, angle, force or moment unit)."""
    m = QUANTITY.match(text)
    if not m:
        raise SimulationError(None, where, f"'{text}' is not a number with a unit (e.g. 5mm, 0.125rad)")
    unit = " ".join((m.group(2) or "").split())
    if not unit:
        raise SimulationError(None, where, f"'{text}' has no unit ({kind} units: {', '.join(UNITS[kind])})")
    if unit not in UNITS[kind]:
        raise SimulationError(None, where, f"'{unit}' is not a {kind} unit (units: {', '.join(UNITS[kind])})")
    value = float(m.group(1)) * UNITS[kind][unit]
    if not math.isfinite(value):
        raise SimulationError(None, where, f"'{text}' overflows a float (beyond {sys.float_info.max:.3g} "
                              f"{SI[kind]})")
    mantissa = re.split("[eE]", m.group(1))[0]
    if re.search("[1-9]", mantissa) and abs(value) < sys.float_info.min:  # not 0, but read as 0 or subnormal
        raise SimulationError(None, where, f"'{text}' is below the smallest normal float ({sys.float_info.min:.3g} "
                              f"{SI[kind]}): not representable")
    return value


def parse_assignments(text: str, where: str) -> list[tuple[str, str]]:
    out = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep:
            raise SimulationError(None, where, f"'{item}' is not NAME=VALUE")
        out.append((name.strip(), value.strip()))
    return out


# ----------------------------------------------------------------------------- displacements


@dataclass(frozen=True)
class Displacement:
    """One imposed displacement: axis (``x``, ``e2.rz``) -> value (m, rad), and whether the
    rotations turn about the axis through the middle of the end-effectors (Fig. 6.4)."""

    text: str
    values: tuple  # ((axis, value), ...)
    about_midpoint: bool = False


def parse_displacement(mech: Mechanism, text: str, where: str = "--displacements") -> Displacement:
    axes = displacement_axes(mech)
    values, about = {}, False
    for name, value in parse_assignments(text, where):
        if name == "about":
            if value != "midpoint" or not mech.is_pm2e:
                raise SimulationError(None, where, "about=midpoint (two end-effectors) is the only centre of "
                                      "rotation besides the reference points")
            about = True
            continue
        if name not in axes:
            raise SimulationError(None, where, f"unknown axis '{name}' (axes: {', '.join(axes)})")
        if name in values:
            raise SimulationError(None, where, f"axis '{name}' given twice")
        values[name] = parse_quantity(value, "angle" if is_rotational(name) else "length", where)
    if not values:
        raise SimulationError(None, where, f"'{text}' imposes no displacement")
    return Displacement(text, tuple(values.items()), about)


def parse_displacements(mech: Mechanism, text: str) -> list[Displacement]:
    """Displacements separated by ``;`` (each ``AXIS=VALUE,...``)."""
    return [parse_displacement(mech, t) for t in text.split(";") if t.strip()]


def displacement_twist(mech: Mechanism, cfg, d: Displacement) -> np.ndarray:
    """The displacement as twists at the reference points, world axes (all end-effectors batched).
    With ``about_midpoint`` each end-effector's rotation turns about the parallel axis through the
    middle of the reference points: its reference point moves along the arc (the chord is added
    to its translation)."""
    axes = displacement_axes(mech)
    twist = np.zeros(len(axes))
    for axis, value in d.values:
        twist[axes.index(axis)] = value
    if d.about_midpoint:
        rows = [2, 3, 4] if mech.planar else list(range(6))
        points = [cfg.reference_point(n) for n in mech.end_effectors]
        c = np.mean(points, axis=0)
        for i, p in enumerate(points):
            t6 = np.zeros(6)
            t6[rows] = twist[i * mech.dim:(i + 1) * mech.dim]
            R = pin.exp3(t6[:3])
            t6[3:] += R @ (p - c) + c - p
            twist[i * mech.dim:(i + 1) * mech.dim] = t6[rows]
    return twist


# ----------------------------------------------------------------------------- options


@dataclass(frozen=True)
class Noise:
    """Standard deviations: of the wrench readings (m: N m, f: N) and of the displacement's size
    (dphi: rad, dp: m)."""

    m: float = 0.0
    f: float = 0.0
    dphi: float = 0.0
    dp: float = 0.0

    @property
    def off(self) -> bool:
        return not any((self.m, self.f, self.dphi, self.dp))

    def text(self) -> str:
        return f"m={self.m:g}Nm,f={self.f:g}N,dphi={self.dphi:g}rad,dp={self.dp:g}m"


NOISE_KINDS = {"m": "moment", "f": "force", "dphi": "angle", "dp": "length"}
NOISE_SIGMAS = 8  # a normal draw beyond 8 standard deviations has a probability of 1e-15
NOISE_LIMIT = sys.float_info.max / NOISE_SIGMAS  # larger noise makes the readings overflow


def parse_noise(text: str | None, eps: dict) -> Noise:
    """``m=..,f=..,dphi=..,dp=..`` (with units), or ``resolution``: each the resolution it goes with."""
    if not text:
        return Noise()
    if text.strip() == "resolution":
        return Noise(eps["eps_m"], eps["eps_f"], eps["eps_dphi"], eps["eps_dp"])
    values = {}
    for name, value in parse_assignments(text, "--noise"):
        if name not in NOISE_KINDS:
            raise SimulationError(None, "--noise", f"unknown noise '{name}' (m, f, dphi, dp; or 'resolution')")
        values[name] = parse_quantity(value, NOISE_KINDS[name], "--noise")
        if values[name] < 0:
            raise SimulationError(None, "--noise", f"'{name}' must not be negative")
        if values[name] > NOISE_LIMIT:
            raise SimulationError(None, "--noise", f"'{name}={value}': readings {NOISE_SIGMAS} standard deviations "
                                  f"out would overflow a float: at most {NOISE_LIMIT:.3g} {SI[NOISE_KINDS[name]]}")
    return Noise(**values)


def parse_resolutions(text: str | None) -> dict:
    """``eps_dphi=..,eps_dp=..,eps_m=..,eps_f=..`` (with units); default: the thesis's set-up
    (Eqs. 3.20-3.21)."""
    eps = dict(published.RESOLUTIONS)
    if not text:
        return eps
    kinds = {"eps_dphi": "angle", "eps_dp": "length", "eps_m": "moment", "eps_f": "force"}
    for name, value in parse_assignments(text, "--resolutions"):
        if name not in kinds:
            raise SimulationError(None, "--resolutions", f"unknown resolution '{name}' ({', '.join(kinds)})")
        eps[name] = parse_quantity(value, kinds[name], "--resolutions")
        if not eps[name] > 0:
            raise SimulationError(None, "--resolutions", f"'{name}' must be positive")
    return eps


def parse_poses(mech: Mechanism, text: str, where: str = "--poses") -> list[Pose]:
    """Pose names separated by commas (``all``: every named pose), or pose coordinates (as in a
    data file's ``pose`` column) separated by ``|``; ``where`` names the option in messages."""
    if text.strip() == "all":
        names = list(mech.poses)
    elif "=" in text:
        return [parse_pose_cell(mech, t.strip(), None, where) for t in text.split("|") if t.strip()]
    else:
        names = [t.strip() for t in text.split(",") if t.strip()]
    return [parse_pose_cell(mech, n, None, where) for n in names]


def truth_model(text: str | None) -> str:
    """The one true model of ``--truth`` (a name of :func:`.validation.model_names`)."""
    if text is None:
        raise SimulationError(None, "--truth", "give the true model: none, thesis, exact or differential (-rigid: "
                              "without structural compliance)")
    names = model_names(text, "--truth")
    if len(names) != 1:
        raise SimulationError(None, "--truth", f"give one true model, not {len(names)}")
    return names[0]


def default_plan(mech: Mechanism, static: bool = False) -> dict:
    plans = published.STATIC_PLANS if static else published.MEASUREMENT_PLANS
    if mech.name not in plans:
        raise SimulationError(mech.files, None, f"no measurement plan of the thesis for '{mech.name}' (plans: "
                              f"{', '.join(plans)}): give --poses and --displacements")
    return plans[mech.name]


# ----------------------------------------------------------------------------- simulate


def quantise(w: np.ndarray, axes, eps: dict) -> np.ndarray:
    """Each component rounded to the sensor resolution (eps_m for moments, eps_f for forces); one
    too large to count in steps of it (w / eps overflows) is beyond the resolution, and kept."""
    step = np.array([eps["eps_m"] if is_rotational(a) else eps["eps_f"] for a in axes])
    with np.errstate(over="ignore"):
        steps = w / step
    return np.where(np.isfinite(steps), np.round(steps) * step, w)


def reading(w: np.ndarray, axes, eps: dict, noise: Noise, rng) -> np.ndarray:
    """A sensor's reading of the wrench ``w``: with its noise, quantised. A reading that overflows
    a float is refused (never written as a component not recorded)."""
    sd = np.array([noise.m if is_rotational(a) else noise.f for a in axes])
    with np.errstate(over="ignore", invalid="ignore"):
        out = quantise(w + rng.normal(size=len(w)) * sd if noise.m or noise.f else w, axes, eps)
    if not np.isfinite(out).all():
        raise SimulationError(None, None if noise.off else "--noise", f"a simulated reading overflows a float "
                              f"(beyond {sys.float_info.max:.3g})" + ("" if noise.off else f": {noise.text()} is "
                                                                      "too large"))
    return out


def _scale(twist: np.ndarray, mech: Mechanism, noise: Noise, rng) -> float:
    """The random factor of the displacement's size (1 without positioning noise)."""
    rot = np.concatenate([twist[i * mech.dim:(i + 1) * mech.dim][:1 if mech.planar else 3]
                          for i in range(len(mech.end_effectors))])
    trans = np.concatenate([twist[i * mech.dim:(i + 1) * mech.dim][1 if mech.planar else 3:]
                            for i in range(len(mech.end_effectors))])
    factor = 1.0
    with np.errstate(over="ignore", invalid="ignore"):
        if np.abs(trans).max(initial=0) > 0 and noise.dp:
            factor = 1.0 + rng.normal() * noise.dp / np.abs(trans).max()
        elif np.abs(rot).max(initial=0) > 0 and noise.dphi:
            factor = 1.0 + rng.normal() * noise.dphi / np.abs(rot).max()
    if not math.isfinite(factor):
        raise SimulationError(None, "--noise", f"the displacement's size with its noise overflows a float: "
                              f"{noise.text()} is too large")
    return factor


@dataclass
class Simulated:
    rows: list  # dicts keyed by the bare column names
    skipped: list  # (id, reason)
    comments: list


def simulate(mech: Mechanism, poses: list[Pose], displacements: list[Displacement], truth: str, eps: dict,
             noise: Noise = Noise(), seed: int = 0, sensor: tuple | None = None, plan: str = "") -> Simulated:
    """Synthetic displacement records (see the module docstring); ``sensor``: (h_s, theta) for
    every record, default the model's measurement frames."""
    truth = truth_model(truth)
    check_seed(seed)
    rng = np.random.default_rng(seed)
    cache = Poses(mech, None)
    rows, skipped = [], []
    axes_w, axes_d = sensor_axes(mech), displacement_axes(mech)
    for pose in poses:
        for k, d in enumerate(displacements, start=1):
            probe = Record(0, "", pose, next(iter(mech.end_effectors)), eps, sensor=sensor)
            cfg = cache.cfg(probe, "--poses")
            nominal = displacement_twist(mech, cfg, d)
            real = nominal * _scale(nominal, mech, noise, rng)
            for ee in mech.end_effectors:
                rid = f"{pose.name}/d{k}/{ee}"
                r = Record(0, rid, pose, ee, eps, displacement=real, sensor=sensor)
                A = sensor_frame(mech, cfg, r)
                try:
                    dW = predicted_change(mech, cache, cfg, r, truth, A)
                except Unavailable as exc:
                    skipped.append((rid, str(exc)))
                    continue
                B = sensor_frame(mech, cfg, r, displaced_placements(mech, cfg, real)[ee])
                i = ee_index(mech, ee)
                before = wrenches_in(mech, cfg, frames_with(mech, cfg, i, A)).values[i * mech.dim:(i + 1) * mech.dim]
                after = wrench_map(mech, [A], [B]) @ (before + dW)
                before = reading(before, axes_w, eps, noise, rng)
                after = reading(after, axes_w, eps, noise, rng)
                row = _row(mech, rid, pose, ee, eps, sensor, source_text(mech, truth, noise, seed),
                           {"dx": (axes_d, nominal), "before": (axes_w, before), "after": (axes_w, after)})
                rows.append({**row, "displacement": "imposed"})
    return Simulated(rows, skipped, header_comments(mech, truth, noise, seed, eps, plan, skipped))


def simulate_static(mech: Mechanism, poses: list[Pose], eps: dict, zero_pose: Pose | None = None,
                    noise: Noise = Noise(), seed: int = 0, sensor: tuple | None = None, plan: str = "") -> Simulated:
    """Synthetic static records (Sect. 5.6): the static wrench (Eq. 5.62) in the sensor frames,
    minus that at ``zero_pose`` (where the sensor was zeroed), noisy and quantised."""
    check_seed(seed)
    rng = np.random.default_rng(seed)
    cache = Poses(mech, None)
    axes_w = sensor_axes(mech)
    rows = []
    for pose in poses:
        for ee in mech.end_effectors:
            r = Record(0, f"{pose.name}/{ee}", pose, ee, eps, kind="static", sensor=sensor, zero_pose=zero_pose)
            w = reading(static_prediction(mech, cache, r), axes_w, eps, noise, rng)
            row = _row(mech, r.id, pose, ee, eps, sensor, source_text(mech, "static", noise, seed),
                       {"w": (axes_w, w)})
            rows.append({**row, "zero_pose": pose_cell(mech, zero_pose) if zero_pose is not None else ""})
    return Simulated(rows, [], header_comments(mech, "static (Eq. 5.62)", noise, seed, eps, plan, []))


def _row(mech: Mechanism, rid: str, pose: Pose, ee: str, eps: dict, sensor, source: str, vectors: dict) -> dict:
    """A record as the bare column names of the format: ``vectors``: prefix -> (axes, values)."""
    row = {"id": rid, "model": mech.name, "pose": pose_cell(mech, pose), "ee": ee, "source": source, **eps}
    for prefix, (axes, values) in vectors.items():
        row.update({f"{prefix}.{a}": float(v) for a, v in zip(axes, values)})
    if sensor is not None:
        row["h_s"], row["theta"] = sensor
    return row


def source_text(mech: Mechanism, truth: str, noise: Noise, seed: int) -> str:
    return (f"synthetic: pm2e simulate-measurements {mech.name} --truth {truth}" +
            ("" if noise.off else f" --noise {noise.text()} --seed {seed}") + f" (pm2e-pin {__version__})")


def header_comments(mech, truth, noise, seed, eps, plan, skipped) -> list[str]:
    out = ["SYNTHETIC DATA - not measured on a prototype.",
           f"Generated by pm2e simulate-measurements (pm2e-pin {__version__}) from {mech.name}: true model "
           f"'{truth}'; " + ("no noise (quantisation to the resolutions only)" if noise.off else
                             f"noise (standard deviations) {noise.text()}, seed {seed}") + ".",
           "Resolutions: " + ", ".join(f"{k}={v:g}" for k, v in eps.items()) + " (SI).",
           "Format: docs/validation.md."]
    if plan:
        out.append(f"Protocol: {plan}.")
    for rid, reason in skipped:
        out.append(f"not simulated: {rid}: {reason}")
    return out
