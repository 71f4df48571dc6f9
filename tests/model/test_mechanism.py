"""model/mechanism.py: the immutable Mechanism read by load_native_mechanism (the same as
pm2e_pin.load_mechanism for a pm2e URDF), joint values wrapped by whole turns, the --ee-link names."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.errors import ModelError
from pm2e_pin.model.mechanism import end_effectors_named, load_native_mechanism, wrap_angle


def test_native_loader_is_the_generic_one_for_a_pm2e_file():
    path = MODELS / "mechanism_II.urdf"
    a, b = load_native_mechanism(path), pm2e_pin.load_mechanism(path)
    assert [j.name for j in a.joints] == [j.name for j in b.joints]
    assert [c.name for c in a.chains] == [c.name for c in b.chains] and list(a.poses) == list(b.poses)
    assert a.model.nq == b.model.nq and a.planar == b.planar and a.axes == b.axes == ("rx", "ry", "rz", "x", "y", "z")


def test_wrap_angle_moves_by_whole_turns_towards_the_centre():
    """Over random values, centres and limits: the result differs from the value by a whole number of
    turns, lies within the limits where a representative does, and is the one nearest the centre."""
    rng = np.random.default_rng(4)
    for _ in range(500):
        value, center = rng.uniform(-20, 20), rng.uniform(-3, 3)
        lower = rng.uniform(-8, 0)
        upper = lower + rng.uniform(0.5, 10)
        w = wrap_angle(value, lower, upper, center)
        turns = (w - value) / (2 * np.pi)
        assert abs(turns - round(turns)) < 1e-9
        reps = [value + 2 * np.pi * k for k in range(-6, 7)]
        inside = [r for r in reps if lower <= r <= upper]
        if inside:
            assert lower - 1e-9 <= w <= upper + 1e-9
            assert abs(w - center) <= min(abs(r - center) for r in inside) + 1e-9
        else:
            assert abs(w - center) <= np.pi + 1e-9
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2, abs=1e-15)


def test_ee_link_names():
    assert [(e.name, e.link) for e in end_effectors_named("a, b")] == [("a", "a"), ("b", "b")]
    for bad in ("a,a", "a,,b", "a,b,c", ""):
        with pytest.raises(ModelError, match=r"--ee-link: '.*': give one link, or two different links"):
            end_effectors_named(bad)
