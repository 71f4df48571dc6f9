"""onshape-to-robot's URDF exports: its closing frames as closures.

onshape-to-robot (its documentation, "Closing frames") writes the two frames of an Onshape mate named
``closing_NAME`` as two links, ``closing_NAME_1`` and ``closing_NAME_2``, fixed on the two parts the
mate joins, and leaves the loop to the user. A URDF without pm2e loops that has such pairs gets one
closure per pair: a ball (the two frames' origins meet), since the URDF does not say the mate's type; a
revolute loop on a planar linkage has the same motions (its other rows are redundant), and a fastened or
another mate is written as ``<pm2e:loop>`` instead (in the file or a sidecar), which then takes the
frames. Its MJCF export needs nothing of this: the equalities it writes (a ``connect`` per ball, two per
revolute, a ``weld`` per fastened mate) are read by :mod:`.mjcf`.
"""
from __future__ import annotations

import re
from dataclasses import replace

from lxml import etree

from ..errors import ModelError
from ..model.extension_xml import read_extension
from ..model.extension import NS, Extension, JointRole, Loop

CLOSING = re.compile(r"^closing_(.+)_([12])$")


def closing_pairs(root: etree._Element) -> dict:
    """NAME -> {1: link, 2: link} of the links named ``closing_NAME_1`` and ``closing_NAME_2``."""
    out: dict = {}
    for el in root.findall("link"):
        m = CLOSING.match(el.get("name") or "")
        if m:
            out.setdefault(m.group(1), {})[int(m.group(2))] = el.get("name")
    return out


def is_onshape(root: etree._Element) -> bool:
    """A URDF with onshape-to-robot's closing frames and no pm2e loop of its own."""
    return bool(closing_pairs(root)) and root.find(f"{{{NS}}}loop") is None


def read_onshape(root: etree._Element, path: str) -> tuple[etree._Element, Extension, list[str]]:
    """(the URDF, its extension with a ball closure per pair of closing frames, notes)."""
    ext = read_extension(root, path)
    loops = []
    for name, links in sorted(closing_pairs(root).items()):
        if set(links) != {1, 2}:
            (only,) = links.values()
            raise ModelError(path, f"<link name=\"{only}\">", f"an onshape-to-robot closing frame without its pair "
                             f"(closing_{name}_1 and closing_{name}_2 close a loop together)")
        loops.append(Loop(f"closing_{name}", "planar" if ext.planar else "ball", links[1], links[2],
                          f"links '{links[1]}' and '{links[2]}' (onshape-to-robot's closing frames)"))
    roles = dict(ext.joints)  # the joints the file gives no role: zero stiffness (--joint-stiffness gives motors)
    for el in root.findall("joint"):
        if el.get("type") in ("revolute", "prismatic", "continuous") and el.get("name") not in roles:
            roles[el.get("name")] = JointRole(el.get("name"), "zero_stiffness", where="onshape-to-robot URDF")
    kind = "planar closures (x, y, rz)" if ext.planar else "ball closures (their origins meet)"
    notes = [f"onshape-to-robot: {len(loops)} pair(s) of closing frames closed as {kind} "
             f"({', '.join(lp.name for lp in loops)}): the URDF does not say the mates' types; write <pm2e:loop> "
             "for another", "onshape-to-robot: the joints are of zero stiffness but those --joint-stiffness or the "
             "file's pm2e elements give"]
    return root, replace(ext, loops=ext.loops + tuple(loops), joints=roles), notes
