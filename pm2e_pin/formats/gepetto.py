"""Gepetto's "extended URDF" (example-parallel-robots): a URDF tree plus ``robot.yaml``.

The YAML lists the closed loops as pairs of frames that coincide (``closed_loop: [[A, B], ...]``),
their ``type`` (``6d``: the frames weld; ``3d``: their origins meet, a ball joint) and the motors
(``name_mot``: the actuated joints). The frames are links of the URDF (often fixed links named
``closedloop*``), and the tree is drawn closed: at all joints zero every pair coincides. The
end-effector is the link named ``effector`` (or ``eff``) unless a sidecar or ``--ee-link`` names
another. What the format does not say (the motors' stiffness, the other joints' roles, named
poses) comes from a sidecar or the command line; every other joint is of zero stiffness.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from lxml import etree

from ..errors import ModelError
from ..files import read_text
from ..model.file_format import CONTINUOUS_LIMIT, Extension, JointRole, Loop, read_xml
from .tree import check_coincide, placements_at_zero

KNOWN_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type")
TYPES = {"6d": ("weld", "planar"), "3d": ("ball", "point")}  # (spatial, planar)
EFFECTOR_NAMES = ("effector", "eff")
#: a closures file is a few lines; more than this is not one
MAX_YAML_BYTES = 1 << 20


def closures_file(urdf: str) -> str | None:
    """The YAML beside a URDF: ``NAME.yaml`` for ``NAME.urdf``, else ``robot.yaml``; None if neither."""
    p = Path(urdf)
    for candidate in (p.with_suffix(".yaml"), p.parent / "robot.yaml"):
        if candidate.is_file():
            return str(candidate)
    return None


def read_yaml(path: str):
    """The YAML document of a file (``yaml.safe_load``: no Python objects), read whole up to
    :data:`MAX_YAML_BYTES` (``/dev/urandom`` is not a closures file); a file that is not UTF-8,
    not YAML or nested too deeply raises :class:`ModelError` naming its line."""
    import yaml
    text = read_text(path, "closures file", ModelError, MAX_YAML_BYTES, hint=": not a YAML closures file")
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or str(exc)
        line = f"line {mark.line + 1}" if mark else (f"line {text[:exc.position].count(chr(10)) + 1}"
                                                    if isinstance(getattr(exc, "position", None), int) else None)
        raise ModelError(path, line, f"not valid YAML ({problem})") from None
    except RecursionError:
        raise ModelError(path, None, "the YAML is nested too deeply for a closures file") from None


def read_closures(path: str) -> dict:
    """The YAML, checked: lists of the right lengths and kinds; each problem names the key."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ModelError(path, None, "the closures file must be a mapping with closed_loop, type and name_mot")
    unknown = [k for k in data if k not in KNOWN_KEYS]
    if unknown:
        raise ModelError(path, short(unknown[0]), f"unknown key (known: {', '.join(KNOWN_KEYS)})")
    loops = data.get("closed_loop") or []
    types = data.get("type") or []
    if not isinstance(loops, list) or not all(isinstance(p, list) and len(p) == 2 and all(isinstance(f, str) for f in p)
                                              for p in loops):
        raise ModelError(path, "closed_loop", "must be a list of [frameA, frameB] pairs of link names")
    if not isinstance(types, list) or len(types) != len(loops):
        raise ModelError(path, "type", f"must list one type ('6d' or '3d') per closed loop ({len(loops)})")
    for k, t in enumerate(types):
        if not isinstance(t, str) or t.lower() not in TYPES:
            shown = f"'{short(t)}'" if isinstance(t, str) else short(t)
            raise ModelError(path, f"type[{k}]", f"{shown} is not '6d' or '3d'")
    motors = data.get("name_mot") or []
    if not isinstance(motors, list) or not all(isinstance(m, str) for m in motors):
        raise ModelError(path, "name_mot", "must be a list of joint names")
    if data.get("joint_name") or data.get("joint_type"):
        raise ModelError(path, "joint_name", "replacing joints (joint_name / joint_type) is not supported: write "
                         "the joint in the URDF (a spherical joint as three revolutes whose axes meet)")
    return {"closed_loop": loops, "type": [t.lower() for t in types], "name_mot": motors}


def short(value) -> str:
    """A YAML value as a short text (aliases may make a small file a huge structure: it is not
    expanded)."""
    return value[:60] if isinstance(value, str) else f"a {type(value).__name__}"


def read_gepetto(urdf: str, yaml_path: str, planar: bool) -> tuple[etree._Element, Extension, list[str]]:
    """The URDF tree (revolutes without lower/upper limits made unlimited) and the extension the
    YAML gives: loops, the motors as actuated joints, the others of zero stiffness, the effector."""
    root = read_xml(urdf).getroot()
    notes = []
    unlimited = []
    for el in root.findall("joint"):
        limit = el.find("limit")
        if el.get("type") == "revolute" and limit is not None and limit.get("lower") is None \
                and limit.get("upper") is None:
            limit.set("lower", repr(-CONTINUOUS_LIMIT))
            limit.set("upper", repr(CONTINUOUS_LIMIT))
            unlimited.append(el.get("name"))
    if unlimited:
        notes.append(f"revolute joints without lower/upper limits taken as unlimited: {', '.join(unlimited)}")
    spec = read_closures(yaml_path)
    links = {el.get("name") for el in root.findall("link")}
    joints = {el.get("name"): el.get("type") for el in root.findall("joint")}
    name = Path(yaml_path).name
    model, data = placements_at_zero(root, urdf)
    loops = []
    for k, ((a, b), t) in enumerate(zip(spec["closed_loop"], spec["type"])):
        where = f"{name}: closed_loop[{k}] ['{a}', '{b}']"
        for frame in (a, b):
            if frame not in links:
                raise ModelError(yaml_path, f"closed_loop[{k}]", f"frame '{frame}' is not a link of {Path(urdf).name}")
        kind = TYPES[t][1 if planar else 0]
        check_coincide(model, data, a, b, kind, yaml_path, f"closed_loop[{k}]")
        loops.append(Loop(f"{a}__{b}", kind, a, b, where))
    roles = {}
    for m in spec["name_mot"]:
        if joints.get(m) not in ("revolute", "continuous", "prismatic"):
            raise ModelError(yaml_path, "name_mot", f"'{m}' is not a revolute or prismatic joint of {Path(urdf).name}")
        roles[m] = JointRole(m, "actuated", None, None, None,
                             f"{name}: name_mot '{m}' (its stiffness: --joint-stiffness or a sidecar)")
    for j, kind in joints.items():
        if kind in ("revolute", "continuous", "prismatic") and j not in roles:
            roles[j] = JointRole(j, "zero_stiffness", where=f"{name} (not a motor)")
    from ..model.file_format import EndEffector
    effector = next((n for n in EFFECTOR_NAMES if n in links), None)
    ees = (EndEffector(effector, effector, where=f"link '{effector}' (Gepetto's effector)"),) if effector else ()
    notes.insert(0, f"Gepetto's URDF + YAML: {Path(urdf).name} with closures from {name}: "
                 f"{len(loops)} closed loop(s) ({', '.join(f'{t}: {lp.kind}' for t, lp in zip(spec['type'], loops))}), "
                 f"motors {', '.join(spec['name_mot']) or 'none'} (actuated)")
    return root, Extension(planar=planar, end_effectors=ees, loops=tuple(loops), joints=roles), notes


def merge_roles(ext: Extension, roles: dict) -> Extension:
    joints = dict(ext.joints)
    joints.update(roles)
    return replace(ext, joints=joints)
