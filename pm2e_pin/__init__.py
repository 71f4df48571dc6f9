"""pm2e-pin: Cartesian stiffness of parallel manipulators (and PM2Es) with Pinocchio.

    import pm2e_pin as pm
    mech = pm.load_mechanism("models/mechanism_I.urdf")
    cfg = pm.assemble(mech, "I-a")
    K = pm.stiffness(mech, cfg, loading="thesis").K      # labelled 3x3, rz x y
    exact = pm.AnalysisOptions(loading="exact", structural=False)   # the options as one object
    K = pm.stiffness(mech, cfg, exact).K
    m = pm.stiffness_map(mech, pm.make_grid(mech, "x=0.12:0.24:61,y=0.10:0.20:51", "rz=0"),
                         metrics=["kmin-trans"])          # m.K: 3111 x 3 x 3, m["kmin-trans"], m.reachable

The package follows the data flow of the method, one subpackage per stage (each stage imports
only the stages below it; ``docs/architecture.md``):

    model       the model file, the mechanism (immutable), its topology, graph and poses
    formats     importers of other model formats
    kinematics  screws, assembly (loop closure), the chains' Jacobians, mobility
    statics     wrenches and stiffness: Eq. 2.43 and its parts, PM2Es (Ch. 5, 6), deflection
    studies     many poses and designs: maps, sweeps, validation, reproduction
    viz, check  the meshcat viewer; ``pm2e check`` and its pytest plugin
    cli         the ``pm2e`` command

The names below are imported when first used, so that ``import pm2e_pin`` is fast.
"""
from __future__ import annotations

import importlib

from . import compat

__version__ = "0.1.0"

#: the top-level API: name -> module that defines it
API = {
    "Configuration": "kinematics.assembly",
    "assemble": "kinematics.assembly",
    "Mechanism": "model.mechanism",
    "load_mechanism": "formats",
    "load_design": "formats",
    "Pose": "model.poses",
    "named_pose": "model.poses",
    "parse_pose_text": "model.poses",
    "stiffness": "statics.cartesian",
    "AnalysisOptions": "statics.options",
    "net_wrench": "statics.cartesian",
    "StiffnessResult": "statics.result",
    "stiffness_fd": "statics.finite_difference",
    "Loads": "statics.loads",
    "deflect": "statics.large_deflection",
    "LoadError": "errors",
    "stiffness_map": "studies.maps",
    "StiffnessMap": "studies.maps",
    "make_grid": "studies.grids",
    "read_pose_list": "studies.pose_lists",
    "design_sweep": "studies.sweeps",
    "design": "studies.design",
    "DesignResult": "studies.design",
    "sensitivity": "studies.sensitivity",
    "ModelError": "errors",
    "Pm2eError": "errors",
    "PoseError": "errors",
    "SingularityError": "errors",
    "StiffnessError": "errors",
}
__all__ = sorted(API)

compat.install()


def __getattr__(name: str):
    if name in API:
        value = getattr(importlib.import_module(f"{__name__}.{API[name]}"), name)
        globals()[name] = value
        return value
    if name in compat.MOVED:  # an old module path used as an attribute: pm2e_pin.poses
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(API))
