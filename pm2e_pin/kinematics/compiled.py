"""Whether the batched kinematics run compiled: numba's kernels for large batches, an optional speed-up.

:class:`.batched.BatchedMechanism`'s numpy methods are the reference. Where numba is installed
(``pip install "pm2e-pin[fast]"``), a batch of at least :data:`MIN_POSES` poses runs the same
equations as compiled loops (:mod:`.compiled_kernels`): forward kinematics, the closures' errors and
their Jacobian's columns, the hot path of a map's assembly. ``tests/kinematics/test_compiled.py``
checks that both give the same arrays on every bundled model. A smaller batch (a map's coarse
waves, the single-pose API) stays with numpy, which costs nothing to start. ``PM2E_COMPILED=0`` in
the environment switches the kernels off.

numba compiles the kernels once per installation (its cache, beside the module or in the user's
cache folder): the first map after installing takes a few seconds more.
"""
from __future__ import annotations

import importlib.util
import os
from functools import cache

MIN_POSES = 128  # a batch from this size runs compiled (the fill of a 15 x 15 design map does)
ENVIRONMENT = "PM2E_COMPILED"  # "0": never


@cache
def _installed() -> bool:
    """numba is there and imports (a broken installation leaves the numpy route, not an error)."""
    if importlib.util.find_spec("numba") is None:
        return False
    try:
        kernels()
    except Exception:  # noqa: BLE001 - any failure to import numba means: run numpy
        return False
    return True


def wanted(poses: int) -> bool:
    """Whether a batch of ``poses`` poses runs compiled: numba installed, not switched off, a large batch."""
    return poses >= MIN_POSES and os.environ.get(ENVIRONMENT, "1") != "0" and _installed()


def kernels():
    """The compiled kernels (the module :mod:`.compiled_kernels`; importing it imports numba)."""
    from . import compiled_kernels
    return compiled_kernels
