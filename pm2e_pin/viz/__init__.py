"""Stage 4, seeing it: the meshcat scene of a mechanism, its screws, a load, the deflection and
the stiffness ellipsoids (docs/viewer.md). May import: statics, kinematics, model, errors, labelled.

    from pm2e_pin import viz
    v = viz.view(mech, "I-a", wrench="fx=1", chain="leg1")
    v.write_html("I-a.html")      # or v.show(), v.notebook()
"""
from __future__ import annotations

import importlib
import warnings

API = ("View", "view", "Message")
__all__ = list(API)


def __getattr__(name: str):
    viewer = importlib.import_module(f"{__name__}.viewer")
    if name in API:
        return getattr(viewer, name)
    if not name.startswith("__") and hasattr(viewer, name):  # pm2e-pin 0.1 had all of viewer here
        warnings.warn(f"{__name__}.{name} is deprecated and will be removed in the next release: use "
                      f"{__name__}.viewer.{name}", DeprecationWarning, stacklevel=2)
        return getattr(viewer, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
