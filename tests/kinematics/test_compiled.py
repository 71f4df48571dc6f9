"""The compiled kernels (pm2e_pin.kinematics.compiled, numba) against the numpy reference: the same
placements, closure errors, Jacobians and Gauss-Newton steps on every bundled model the batched
kinematics covers, at random states, and the same map; numba is in the test extras, so these never skip."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.kinematics import compiled
from pm2e_pin.kinematics.assembly import home_configuration
from pm2e_pin.kinematics.batched import BatchedMechanism, NotBatchable, State
from pm2e_pin.kinematics.batched_assembly import gauss_newton_step, solve
from pm2e_pin.studies.grids import make_grid
from conftest import ROOT

MODELS = sorted(p.name for p in (ROOT / "models").glob("*.urdf"))
N = compiled.MIN_POSES


def batched(name):
    try:
        return BatchedMechanism(pm2e_pin.load_mechanism(ROOT / "models" / name))
    except NotBatchable as exc:
        pytest.skip(f"{name}: the batched kinematics do not cover it ({exc})")


def random_states(kin, seed=0):
    """N states about the home configuration (joints +-0.1, bodies +-1 cm and +-0.1 rad), its targets moved."""
    from pm2e_pin.kinematics.batched_screws import exp3
    home = home_configuration(kin.mech)
    s0 = kin.state_of(home)
    rng = np.random.default_rng(seed)
    nb = s0.Rb.shape[1]
    Rb = np.einsum("nbij,bjk->nbik", exp3(0.1 * rng.standard_normal((N * nb, 3))).reshape(N, nb, 3, 3), s0.Rb[0])
    st = State(s0.qj + 0.1 * rng.standard_normal((N, s0.qj.shape[1])), Rb,
               s0.pb + 0.01 * rng.standard_normal((N, nb, 3)))
    targets = {name: (np.einsum("nij,jk->nik", exp3(0.05 * rng.standard_normal((N, 3))), M.rotation),
                      M.translation + 0.01 * rng.standard_normal((N, 3))) for name, M in home.ee.items()}
    return kin.targets_state(st, targets), targets


def both(monkeypatch, fn):
    """fn() by numpy, then by the compiled kernels."""
    monkeypatch.setenv(compiled.ENVIRONMENT, "0")
    reference = fn()
    monkeypatch.setenv(compiled.ENVIRONMENT, "1")
    assert compiled.wanted(N)
    return reference, fn()


@pytest.mark.parametrize("name", MODELS)
def test_the_kernels_equal_the_numpy_kinematics(name, monkeypatch):
    """Placements, closure errors [p1 - p2; log3(R1 R2^T)] and every group's Jacobian: equal to
    round-off (measured at most 2.4e-15 over the bundled models)."""
    kin = batched(name)
    st, targets = random_states(kin)

    def kinematics():
        P = kin.placements(st)
        ce = kin.closure_errors(P, targets)
        return P, ce, kin.jacobian(st, ce)

    (P0, ce0, A0), (P1, ce1, A1) = both(monkeypatch, kinematics)
    assert np.abs(P0.R - P1.R).max() < 1e-13 and np.abs(P0.p - P1.p).max() < 1e-13
    for a in ("p1", "p2", "Rrel", "e"):
        assert np.abs(getattr(ce0, a) - getattr(ce1, a)).max() < 1e-13, a
    assert len(A0) == len(A1)
    for a, b in zip(A0, A1):
        assert a.shape == b.shape and np.abs(a - b).max(initial=0.0) < 1e-12


def test_closure_errors_on_a_target_and_near_a_half_turn():
    """The kernel's closure errors of a tip frame against an end-effector target (the serial arm's
    closure), the relative rotations generic, within 1e-3 rad of pi (log3's branch from the symmetric
    part) and exactly pi: batched_screws.log3's rotation vectors, and their angle the rotation's."""
    from pm2e_pin.kinematics.batched_screws import exp3, log3
    rng = np.random.default_rng(2)
    axis = rng.standard_normal((N, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.concatenate([rng.uniform(0, np.pi - 1e-3, N // 2), np.pi - 10.0 ** rng.uniform(-9, -3, N // 2 - 1),
                            [np.pi]])
    R = np.tile(np.eye(3), (N, 2, 1, 1))
    R[:, 1] = exp3(0.7 * rng.standard_normal((N, 3)))  # joint 1: the tip's joint
    p = rng.standard_normal((N, 2, 3))
    p[:, 0] = 0.0
    tip_R, tip_p = exp3(rng.standard_normal((1, 3))), rng.standard_normal((1, 3))
    R1 = R[:, 1] @ tip_R[0]
    TR = (np.swapaxes(exp3(axis * angle[:, None]), 1, 2) @ R1)[:, None]  # R1 TR^T = exp3(angle axis)
    Tp = rng.standard_normal((N, 1, 3))
    p1, p2, Rrel, e = compiled.kernels().closure_errors(R, p, np.array([1]), tip_R, tip_p, np.array([0]),
                                                        np.eye(3)[None], np.zeros((1, 3)), np.array([0]), TR, Tp)
    assert np.abs(p1[:, 0] - (p[:, 1] + R[:, 1] @ tip_p[0])).max() < 1e-14 and np.abs(p2 - Tp).max() == 0
    assert np.abs(e[:, 0, :3] - (p1 - p2)[:, 0]).max() == 0
    assert np.abs(e[:, 0, 3:] - log3(R1 @ np.swapaxes(TR[:, 0], 1, 2))).max() < 1e-12  # measured 1.4e-14
    assert np.abs(np.linalg.norm(e[:, 0, 3:], axis=1) - angle).max() < 1e-12  # measured 1.3e-14


def test_the_gauss_newton_steps_equal_numpy(monkeypatch):
    """The damped normal equations solved in the kernel: numpy's step to 1e-12 (relative) on the
    well-posed systems of a map (measured 2e-15 on these)."""
    rng = np.random.default_rng(0)
    for R, U in ((3, 3), (6, 6), (12, 12), (9, 6)):
        A = 3.0 * np.eye(R, U) + 0.5 * rng.standard_normal((N, R, U))  # well conditioned, as a map's
        r = rng.standard_normal((N, R))
        a, b = both(monkeypatch, lambda: gauss_newton_step(A, r))
        assert np.abs(a - b).max() < 1e-13 * np.abs(a).max()


@pytest.mark.parametrize("name", ["mechanism_I.urdf", "griffis_duffy_6ups.urdf", "mechanism_IV.urdf"])
def test_a_compiled_map_equals_the_numpy_map(name, monkeypatch):
    """The whole batched route, assembly and K, by both: the same K (1e-12 of max |K|) and q."""
    mech = pm2e_pin.load_mechanism(ROOT / "models" / name)
    axes = {"mechanism_I.urdf": ("x=0.13:0.23:20,y=0.11:0.19:16", "rz=0"),
            "griffis_duffy_6ups.urdf": ("x=0.08:0.12:20,z=0.105:0.135:16", None),
            "mechanism_IV.urdf": ("dx=0.09:0.16:20,z=0.185:0.23:16", None)}[name]
    grid = make_grid(mech, *axes)
    m0, m1 = both(monkeypatch, lambda: pm2e_pin.stiffness_map(mech, grid, progress=False))
    assert m0.reachable.sum() > 0.9 * grid.size and np.array_equal(m0.reachable, m1.reachable)
    ok = m0.reachable
    assert np.abs(m0.K[ok] - m1.K[ok]).max() < 1e-12 * np.abs(m0.K[ok]).max()
    assert np.abs(m0.q[ok] - m1.q[ok]).max() < 1e-10


def test_small_batches_and_the_switch_stay_with_numpy(monkeypatch):
    """Fewer than MIN_POSES poses, or PM2E_COMPILED=0: numpy (no numba import needed)."""
    monkeypatch.setenv(compiled.ENVIRONMENT, "1")
    assert compiled.wanted(compiled.MIN_POSES) and not compiled.wanted(compiled.MIN_POSES - 1)
    monkeypatch.setenv(compiled.ENVIRONMENT, "0")
    assert not compiled.wanted(10 ** 6)
    kin = batched("mechanism_I.urdf")
    st, targets = random_states(kin)
    sol = solve(kin, st.take(np.arange(8)), {k: (R[:8], p[:8]) for k, (R, p) in targets.items()})
    assert sol.state.qj.shape == (8, st.qj.shape[1])


def test_a_numba_that_does_not_import_leaves_numpy(monkeypatch):
    """A broken numba installation (its import raises): large batches run numpy, no error."""
    import builtins
    real = builtins.__import__

    def broken(name, *args, **kw):
        if name == "numba" or name.startswith("numba."):
            raise ImportError("numba is broken here")
        return real(name, *args, **kw)
    monkeypatch.setattr(compiled, "_installed", compiled._installed.__wrapped__)
    import sys
    import pm2e_pin.kinematics
    monkeypatch.delitem(sys.modules, "pm2e_pin.kinematics.compiled_kernels", raising=False)
    monkeypatch.delattr(pm2e_pin.kinematics, "compiled_kernels", raising=False)
    monkeypatch.setattr(builtins, "__import__", broken)
    monkeypatch.setenv(compiled.ENVIRONMENT, "1")
    assert not compiled.wanted(10 ** 6)
