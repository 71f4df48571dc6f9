"""Drake's closed loops in URDF: ``<drake:ball_constraint>``.

    <drake:ball_constraint>
      <drake:ball_constraint_body_A name="LINK_A"/>
      <drake:ball_constraint_body_B name="LINK_B"/>
      <drake:ball_constraint_p_AP value="x y z"/>   <!-- the point on A, in A's frame -->
      <drake:ball_constraint_p_BQ value="x y z"/>   <!-- the point on B, in B's frame -->
    </drake:ball_constraint>

Each constraint becomes a ball closure between two fixed frames at P on A and Q on B, which must
coincide as the tree is drawn (all joints zero). The rest of the file is read as a pm2e URDF (its
pm2e elements, if any, or a sidecar).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.extension_xml import read_extension
from ..model.urdf import describe
from ..model.extension import Extension, Loop
from .tree import add_frame, check_coincide, placements_at_zero

NS = "http://drake.mit.edu"
PARTS = ("ball_constraint_body_A", "ball_constraint_body_B", "ball_constraint_p_AP", "ball_constraint_p_BQ")


def read_drake(root: etree._Element, path: str) -> tuple[etree._Element, Extension, list[str]]:
    ext = read_extension(root, path)
    links = {el.get("name") for el in root.findall("link")}
    pending = []
    for k, el in enumerate(root.findall(f"{{{NS}}}ball_constraint")):
        parts = {}
        for child in el:
            if not isinstance(child.tag, str):
                continue
            name = etree.QName(child).localname
            if etree.QName(child).namespace != NS or name not in PARTS:
                raise ModelError(path, describe(child), f"unknown element in <drake:ball_constraint> (expected "
                                 f"{', '.join('drake:' + p for p in PARTS)})")
            parts[name] = child
        missing = [p for p in PARTS if p not in parts]
        if missing:
            raise ModelError(path, describe(el), f"<drake:ball_constraint> misses <drake:{missing[0]}>")
        a, b = parts["ball_constraint_body_A"].get("name"), parts["ball_constraint_body_B"].get("name")
        for link in (a, b):
            if link not in links:
                raise ModelError(path, describe(el), f"body '{link}' is not a link of the URDF")
        p, q = (_point(parts[n], path) for n in ("ball_constraint_p_AP", "ball_constraint_p_BQ"))
        name = f"drake_ball{k + 1}"
        fa = add_frame(root, a, f"{name}__a", pin.SE3(np.eye(3), p))
        fb = add_frame(root, b, f"{name}__b", pin.SE3(np.eye(3), q))
        pending.append((Loop(name, "point" if ext.planar else "ball", fa, fb, describe(el)), el))
    model, data = placements_at_zero(root, path)
    for loop, el in pending:
        check_coincide(model, data, loop.link, loop.to, loop.kind, path, describe(el))
    notes = [f"Drake's URDF: {len(pending)} <drake:ball_constraint> as ball closures"]
    return root, replace(ext, loops=ext.loops + tuple(lp for lp, _ in pending)), notes


def _point(el, path: str) -> np.ndarray:
    text = el.get("value")
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        raise ModelError(path, describe(el), f"value='{text}' is not numeric") from None
    if len(values) != 3 or not np.all(np.isfinite(values)):
        raise ModelError(path, describe(el), f"value='{text}' needs 3 finite numbers")
    return np.array(values)
