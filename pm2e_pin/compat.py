"""Old module paths of pm2e-pin 0.1 (one flat folder), kept for one release.

``import pm2e_pin.cartesian_stiffness`` or ``from pm2e_pin.pm2e import static_wrenches`` still
work: the old name is a module that forwards every attribute to the modules that now hold it
(``docs/architecture.md``), and importing it gives a :class:`DeprecationWarning` naming them.
:func:`install` (called by ``pm2e_pin/__init__.py``) registers the import hook. Imports nothing
of the package at import time.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import types
import warnings

#: old module -> the modules that hold its names now (searched in this order)
MOVED = {
    "cartesian_stiffness": ("statics.cartesian", "statics.result", "statics.loading", "statics.joint_space"),
    "model_format": ("model.file_format", "model.extension", "model.urdf", "model.extension_xml"),
    "builder": ("model.builder",),
    "topology": ("model.topology",),
    "mechanism": ("model.mechanism", "kinematics.assembly"),
    "poses": ("model.poses",),
    "graph": ("model.graph",),
    "structural": ("model.elements", "statics.structural", "kinematics.screws"),
    "screws": ("kinematics.screws", "labelled"),
    "assembly": ("kinematics.assembly",),
    "jacobians": ("kinematics.jacobians",),
    "pm2e": ("statics.pm2e", "statics.pm2e_jacobian"),
    "finite_difference": ("statics.finite_difference",),
    "deflection": ("statics.deflection",),
    "ellipsoids": ("statics.ellipsoids",),
    "expectations": ("check.expectations",),
    "junit": ("check.junit",),
    "pytest_plugin": ("check.pytest_plugin",),
    "scene": ("viz.scene",),
    "meshcat_server": ("viz.meshcat_server",),
}
PACKAGE = __name__.rpartition(".")[0]


def message(old: str) -> str:
    new = ", ".join(f"{PACKAGE}.{m}" for m in MOVED[old])
    return f"{PACKAGE}.{old} is deprecated and will be removed in the next release: use {new}"


class ForwardingModule(types.ModuleType):
    """An old module path: each attribute is looked up in the new modules."""

    def __init__(self, old: str):
        super().__init__(f"{PACKAGE}.{old}", message(old))
        self._targets = MOVED[old]

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        for target in self._targets:
            module = importlib.import_module(f"{PACKAGE}.{target}")
            if hasattr(module, name):
                return getattr(module, name)
        raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")

    def __dir__(self):
        names = set()
        for target in self._targets:
            names |= set(dir(importlib.import_module(f"{PACKAGE}.{target}")))
        return sorted(names)


class OldPathFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``pm2e_pin.<old>`` for every old module name and loads a :class:`ForwardingModule`."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, old = fullname.rpartition(".")
        if package == PACKAGE and old in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        return ForwardingModule(spec.name.rpartition(".")[2])

    def exec_module(self, module):
        warnings.warn(message(module.__name__.rpartition(".")[2]), DeprecationWarning, stacklevel=2)


def install() -> None:
    if not any(isinstance(f, OldPathFinder) for f in sys.meta_path):
        sys.meta_path.append(OldPathFinder())
