"""Stage 1b, other model formats: importers that turn MJCF, Gepetto's URDF + YAML, xacro or Drake's
ball constraints into the same Mechanism a pm2e model file gives. May import: model, errors, labelled.

Each importer gives the same ``ModelSource`` and ``Mechanism`` as a
native file (no intermediate file to edit), and :func:`load_mechanism`, which picks one by file type.

    formats.load_mechanism("robot.urdf")       # a URDF with pm2e elements (native), or with Drake's
                                               # drake:ball_constraint, or Gepetto's robot.yaml beside it
    formats.load_mechanism("robot.xacro")      # xacro, expanded by the xacro package
    formats.load_mechanism("model.xml")        # MJCF, read as MuJoCo defines it (mjcf.py)
    formats.load_mechanism("model.pm2e.xml")   # a <pm2e:extension> sidecar of any of these

What a format lacks (stiffness, roles, the end-effector, poses, declared directions) comes from a
sidecar (``--extension`` or ``<pm2e:extension urdf="...">``) or from the options of
:func:`load_mechanism`, which are those of :func:`pm2e_pin.model.mechanism.load_native_mechanism`.
"""
from __future__ import annotations

from .dispatch import load_design, load_mechanism, read_any_source

__all__ = ["load_design", "load_mechanism", "read_any_source"]
