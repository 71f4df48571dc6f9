"""MJCF fixed tendons and actuators, as the springs they are at a static pose.

- ``<tendon><fixed name>`` with ``<joint joint= coef=>`` terms: the tendon's length is
  ``sum coef_i qpos_i`` (MuJoCo's, not relative to qpos0). Its own ``stiffness`` is a spring on that
  length, at rest at ``springlength`` (MuJoCo's default: the length with every joint at its
  ``springref``); a dead band (two different ``springlength`` values) cannot be represented.
  ``<spatial>`` tendons are read only to be refused where they would act (a stiffness, an actuator).
- An actuator, as MuJoCo compiles it: one actuator default per class that each shortcut element
  (``motor``, ``position``, ``velocity``, ``intvelocity``, ``damper``, ``cylinder``, ``general``)
  sets in its own way, classes applied from ``main`` down, then the element. Its force is
  ``gain * ctrl + biasprm[0] + biasprm[1] * length + biasprm[2] * velocity`` (bias ``affine``), its
  length ``gear * (the joint's value or the tendon's length)``: at a static pose a spring of
  stiffness ``-biasprm[1] gear^2`` on the joint or tendon (a position servo's ``kp``, a ``general``
  actuator's ``-biasprm[1]``), none for a motor. Its reference (``ctrl``) is not part of the model:
  the servo holds the joint or tendon where the analysed pose puts it (rest: the current position).
  A gain that varies with the length, a muscle, and transmissions other than a joint or a fixed
  tendon (a site, a body, a slider-crank) are refused by name.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lxml import etree

from ..errors import ModelError
from .mjcf_compiler import ACTUATORS, Defaults, number, numbers
from .mjcf_schema import where
from .mjcf_tree import MjTree

#: an actuator's transmissions other than a joint or a tendon
TRANSMISSIONS = ("site", "body", "cranksite", "slidersite", "refsite")
#: actuators that have no spring at a static pose, or one MuJoCo's affine bias gives
SUPPORTED = ("motor", "position", "velocity", "general", "intvelocity", "damper", "cylinder")


@dataclass(frozen=True)
class FixedTendon:
    name: str
    terms: tuple  # ((joint, coef), ...)
    stiffness: float
    rest: float  # the spring's rest length
    el: etree._Element


@dataclass(frozen=True)
class Actuator:
    """An actuator as a spring on its joint or tendon (``stiffness`` 0: a motor, no spring)."""

    name: str
    joint: str | None
    tendon: str | None
    stiffness: float
    el: etree._Element


def section_elements(doc: etree._Element, tag: str) -> list[etree._Element]:
    """The elements of every ``<tag>`` section (``<equality>``, ``<actuator>``), comments left out."""
    return [el for section in doc.findall(tag) for el in section if isinstance(el.tag, str)]


def read_tendons(doc: etree._Element, tree: MjTree, defaults: Defaults, path: str) -> tuple[dict, dict]:
    """(fixed tendons by name, spatial tendons' elements by name)."""
    fixed, spatial = {}, {}
    for el in section_elements(doc, "tendon"):
        name = el.get("name")
        if el.tag == "spatial":
            if _stiffness(el, defaults, path):
                raise ModelError(path, where(el), "a spatial tendon with stiffness: not supported (its length "
                                 "follows sites and wrapping geometry)")
            if name:
                spatial[name] = el
            continue
        terms = []
        for term in el:
            if not isinstance(term.tag, str):
                continue
            joint = term.get("joint")
            if joint not in tree.joints or tree.joints[joint].kind not in ("hinge", "slide"):
                raise ModelError(path, where(term), f"joint='{joint}' is not a hinge or slide joint of the model "
                                 "(MuJoCo's fixed tendons take those)")
            if term.get("coef") is None:
                raise ModelError(path, where(term), "missing attribute 'coef' (MuJoCo requires it)")
            terms.append((joint, number(term.get("coef"), term, "coef", path)))
        if not terms:
            raise ModelError(path, where(el), "a fixed tendon without joints (MuJoCo refuses it too)")
        if name:
            fixed[name] = FixedTendon(name, tuple(terms), _stiffness(el, defaults, path),
                                      _spring_length(el, terms, tree, defaults, path), el)
    return fixed, spatial


def _stiffness(el, defaults: Defaults, path: str) -> float:
    values = numbers(defaults.get(el, "stiffness", "tendon") or "0", (1, 3), el, "stiffness", path)
    if any(values[1:]):
        raise ModelError(path, where(el), "a nonlinear spring (stiffness with polynomial terms) cannot be represented")
    if values[0] < 0:
        raise ModelError(path, where(el), f"stiffness={values[0]:g} is negative")
    return float(values[0])


def _spring_length(el, terms: list, tree: MjTree, defaults: Defaults, path: str) -> float:
    text = defaults.get(el, "springlength", "tendon")
    values = numbers(text, (1, 2), el, "springlength", path) if text is not None else np.array([-1.0])
    if len(values) == 2 and values[0] != values[1]:
        raise ModelError(path, where(el), "springlength with two values (a dead band): cannot be represented")
    if values[0] >= 0:
        return float(values[0])
    return sum(coef * tree.joints[joint].springref for joint, coef in terms)


def read_actuators(doc: etree._Element, tree: MjTree, fixed: dict, spatial: dict, defaults: Defaults,
                   path: str) -> list[Actuator]:
    """Every ``<actuator>`` element as an :class:`Actuator` (module docstring)."""
    out = []
    for k, el in enumerate(section_elements(doc, "actuator")):
        if el.tag not in ACTUATORS:
            raise ModelError(path, where(el), f"<{el.tag}> is not an MJCF actuator that pm2e-pin reads "
                             f"({', '.join(SUPPORTED)})")
        if el.tag not in SUPPORTED:
            raise ModelError(path, where(el), f"a {el.tag} actuator: not supported (pm2e-pin reads "
                             f"{', '.join(SUPPORTED)})")
        joint, tendon = el.get("joint") or el.get("jointinparent"), el.get("tendon")
        other = next((a for a in TRANSMISSIONS if el.get(a) is not None), None)
        if other is not None or (joint is None and tendon is None):
            raise ModelError(path, where(el), f"an actuator {f'on a {other}' if other else 'without joint='}: "
                             "pm2e-pin reads actuators that act on a joint or a fixed tendon")
        if joint is not None and joint not in tree.joints:
            raise ModelError(path, where(el), f"acts on joint '{joint}', which the model does not have")
        if joint is not None and tree.joints[joint].kind not in ("hinge", "slide"):
            raise ModelError(path, where(el), f"acts on {tree.joints[joint].kind} joint '{joint}': pm2e-pin reads "
                             "actuators on hinge and slide joints")
        if tendon is not None and tendon not in fixed:
            problem = "a spatial tendon: not supported" if tendon in spatial else "which the model does not have"
            raise ModelError(path, where(el), f"acts on tendon '{tendon}', {problem}")
        gear, stiffness = _servo(el, defaults, path)
        out.append(Actuator(el.get("name") or f"actuator{k}", joint, tendon, float(stiffness * gear ** 2), el))
    return out


def _servo(el, defaults: Defaults, path: str) -> tuple[float, float]:
    """(gear, the stiffness on the actuator's length) of an actuator as MuJoCo compiles it."""
    p = {"gaintype": "fixed", "gainprm": [1.0] + [0.0] * 9, "biastype": "none", "biasprm": [0.0] * 10,
         "gear": [1.0] + [0.0] * 5}
    for level in defaults.actuator_levels(el) + [el]:
        _apply(level, p, path)
    if p["gaintype"] not in ("fixed", "affine") or p["biastype"] not in ("none", "affine"):
        raise ModelError(path, where(el), f"gaintype '{p['gaintype']}', biastype '{p['biastype']}': pm2e-pin reads "
                         "fixed or affine gains and biases")
    if p["gaintype"] == "affine" and p["gainprm"][1] != 0:
        raise ModelError(path, where(el), "a gain that varies with the length (gainprm[1] != 0): its stiffness "
                         "depends on the control, not part of the model")
    k = -p["biasprm"][1] if p["biastype"] == "affine" else 0.0
    if k < 0:
        raise ModelError(path, where(el), f"biasprm[1]={-k:g} > 0: a negative stiffness")
    return p["gear"][0], k


def _set(p: dict, key: str, el, attr: str, path: str, n) -> None:
    if el.get(attr) is not None:
        values = numbers(el.get(attr), n, el, attr, path)
        p[key][:len(values)] = list(values)


def _apply(el, p: dict, path: str) -> None:
    """What one actuator element (in a default or in <actuator>) sets, as MuJoCo's parser does."""
    _set(p, "gear", el, "gear", path, (1, 6))
    tag = el.tag
    if tag == "general":
        p["gaintype"] = el.get("gaintype", p["gaintype"])
        p["biastype"] = el.get("biastype", p["biastype"])
        _set(p, "gainprm", el, "gainprm", path, (1, 10))
        _set(p, "biasprm", el, "biasprm", path, (1, 10))
    elif tag == "motor":
        p.update(gaintype="fixed", gainprm=[1.0] + [0.0] * 9, biastype="none", biasprm=[0.0] * 10)
    elif tag in ("position", "intvelocity"):
        _set(p, "gainprm", el, "kp", path, 1)
        kv = number(el.get("kv"), el, "kv", path) if el.get("kv") is not None else 0.0
        p.update(gaintype="fixed", biastype="affine", biasprm=[0.0, -p["gainprm"][0], -kv] + [0.0] * 7)
    elif tag == "velocity":
        _set(p, "gainprm", el, "kv", path, 1)
        p.update(gaintype="fixed", biastype="affine", biasprm=[0.0, 0.0, -p["gainprm"][0]] + [0.0] * 7)
    elif tag == "damper":
        kv = number(el.get("kv"), el, "kv", path) if el.get("kv") is not None else 0.0
        p.update(gaintype="affine", gainprm=[0.0, 0.0, -kv] + [0.0] * 7, biastype="none", biasprm=[0.0] * 10)
    elif tag == "cylinder":
        _set(p, "gainprm", el, "area", path, 1)
        if el.get("diameter") is not None:  # it overrides the area
            p["gainprm"][0] = np.pi / 4 * number(el.get("diameter"), el, "diameter", path) ** 2
        p.update(gaintype="fixed", biastype="affine")
        _set(p, "biasprm", el, "bias", path, (1, 3))
    else:  # muscle, adhesion: refused by the caller; in a default they set nothing pm2e-pin reads
        return
