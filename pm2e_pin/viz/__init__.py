"""Stage 4, seeing it: the meshcat scene of a mechanism, its screws, a load, the deflection and
the stiffness ellipsoids (docs/viewer.md). May import: statics, kinematics, model, errors, labelled.

    from pm2e_pin import viz
    v = viz.view(mech, "I-a", wrench="fx=1", chain="leg1")
    v.write_html("I-a.html")      # or v.show(), v.notebook()
"""
from __future__ import annotations

import importlib
import warnings

#: the API: name -> the module that defines it
API = {"View": "viewer", "view": "viewer", "Message": "drawing"}
__all__ = list(API)
#: the modules that hold what pm2e-pin 0.1 had here (all of the viewer), searched in this order
OLD = ("viewer", "parts", "drawing")


def __getattr__(name: str):
    if name in API:
        return getattr(importlib.import_module(f"{__name__}.{API[name]}"), name)
    for module in () if name.startswith("__") else OLD:
        found = importlib.import_module(f"{__name__}.{module}")
        if hasattr(found, name):  # pm2e-pin 0.1 had all of viewer here
            warnings.warn(f"{__name__}.{name} is deprecated and will be removed in the next release: use "
                          f"{__name__}.{module}.{name}", DeprecationWarning, stacklevel=2)
            return getattr(found, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
