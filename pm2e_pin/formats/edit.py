"""A model's files with some of its parameters changed, in the model's own format and with the changed
values only (``pm2e design --out``): the inverse of reading them (:mod:`.dispatch`,
:mod:`pm2e_pin.model.overrides` names the parameters).

Each changed parameter is written where the model file took it from, the rest of each file kept
(comments too: an lxml round trip):

- ``JOINT.stiffness``, ``JOINT.rest``: the ``<pm2e:joint>`` of the sidecar (which takes precedence),
  else of the URDF; an MJCF joint's ``stiffness``/``springref`` (:mod:`.mjcf_edit`). A role given by
  ``--joint-stiffness`` (no file holds it), or one an importer derived (Gepetto's motors without a
  sidecar), is refused by name;
- ``JOINT.origin.*``: the URDF ``<joint><origin>`` (only if the file's origin is the one analysed: an
  importer that rebuilt the joint, Gepetto's spherical replacement, is refused by name); an MJCF
  body's ``pos`` and orientation (:mod:`.mjcf_edit`);
- ``BEAM.*``, ``FLEXURE.*``: the attribute of its ``<pm2e:beam>`` or ``<pm2e:cross_flexure>`` (E or G of
  an element that gives ``nu``: ``nu`` replaced by the G it gave, so that the other modulus stays).

The files written. ``--out`` holds the file of the format given (the model file named on the command
line). A model made of several files keeps its layout beside ``--out``, named after it (``BASE`` is
``--out`` without ``.pm2e.xml``, ``.urdf``, ``.xml`` or ``.xacro``):

- a sidecar given as the model: ``--out`` is the sidecar; the URDF (or MJCF file) it extends, if the
  design changes it, is ``BASE.urdf`` (``BASE.xml``) beside it, and Gepetto's YAML is copied beside
  that (``BASE.yaml``), as the format finds it; the sidecar's ``urdf=`` names the file it now
  extends (a ``package://`` name is kept);
- a URDF or MJCF file given with ``--extension``: ``--out`` is that file; the sidecar, if the design
  changes it, is ``BASE.pm2e.xml`` (read it back with ``--extension BASE.pm2e.xml``); a Gepetto
  URDF's YAML is copied to ``BASE.yaml`` unless ``--closures`` named it;
- a companion named as an input or as ``--out`` gets ``.model`` before its suffix (``BASE.model.urdf``);
- relative file names (URDF ``filename=``, MJCF ``meshdir``/``file=``, the sidecar's ``urdf=``) are
  rewritten for the folder of the new file.

A xacro file's values are properties and expressions, not attributes to edit: its design is written as
the expanded pm2e URDF (``pm2e export``), and a note says so. Every written model is read back and
each of its parameters checked equal to the design's (:func:`check_model`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.extension import NS
from ..model.urdf import read_xml
from ..model.overrides import ORIGIN, Design, parameters
from .dispatch import file_kind, load_design

#: the tags of the pm2e elements that hold a parameter kind
TAGS = {"stiffness": "joint", "rest": "joint", "beam": "beam", "flexure": "cross_flexure"}
#: the read-back check: a written value equals the design's to this fraction (of max(|value|, 1))
EXACT = 1e-12
SUFFIXES = (".pm2e.xml", ".urdf", ".xml", ".xacro")


@dataclass(frozen=True)
class EditedModel:
    """The files of a design: ``files`` ``((path, text), ...)``, ``--out`` first; how to read it back
    (``extension``, ``closures``: None for the default); notes for the user."""

    files: tuple
    extension: str | None = None
    closures: str | None = None
    notes: tuple = ()
    exported: bool = False


@dataclass(frozen=True)
class _Layout:
    kind: str  # of the URDF-like file (dispatch.file_kind)
    target: str  # the URDF, MJCF or xacro file
    sidecar: str | None
    yaml: str | None
    model_is_sidecar: bool


def _layout(design: Design, model: str, extension, closures) -> _Layout:
    target = design.source.files[0]
    root = read_xml(model).getroot()
    is_sidecar = etree.QName(root).localname == "extension" and extension is None
    kind, yaml = file_kind(target, closures)
    return _Layout(kind, target, str(model) if is_sidecar else (str(extension) if extension else None), yaml,
                   is_sidecar)


def _base(out: str) -> Path:
    p = Path(out)
    name = next((p.name[:-len(s)] for s in SUFFIXES if p.name.endswith(s) and len(p.name) > len(s)), p.stem)
    return p.with_name(name)


def _companion(out: str, suffix: str, inputs: list) -> str:
    base = _base(out)
    taken = {os.path.realpath(f) for f in [out, *inputs]}
    path = str(base) + suffix
    return path if os.path.realpath(path) not in taken else str(base) + ".model" + suffix


def _paths(lay: _Layout, out: str, inputs: list) -> dict:
    """The companions a design of this layout may write: {"target"|"sidecar"|"yaml": path}."""
    out_paths = {}
    if lay.model_is_sidecar:
        out_paths["target"] = _companion(out, Path(lay.target).suffix, inputs)
        if lay.kind == "gepetto":
            out_paths["yaml"] = str(Path(out_paths["target"]).with_suffix(".yaml"))
    else:
        if lay.sidecar is not None:
            out_paths["sidecar"] = _companion(out, ".pm2e.xml", inputs)
        if lay.kind == "gepetto" and lay.yaml is not None:
            out_paths["yaml"] = str(Path(out).with_suffix(".yaml"))
    return out_paths


def companions(design: Design, model: str, out: str, extension=None, closures=None) -> list[str]:
    """The files beside ``out`` a design of this model may write (module docstring), to check first."""
    lay = _layout(design, model, extension, closures)
    if lay.kind == "xacro":
        return []
    paths = _paths(lay, out, list(design.source.files))
    if closures is not None:
        paths.pop("yaml", None)
    return list(paths.values())


def _parse(path: str) -> tuple[etree._ElementTree, str]:
    """The file's tree (comments kept) and its text before the root element (the XML declaration and
    the comments above the root, byte for byte)."""
    raw = Path(path).read_bytes()
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=False, huge_tree=False)
    root = etree.fromstring(raw, parser)
    text = raw.decode("utf-8")
    lines = text.splitlines(keepends=True)
    end = sum(len(line) for line in lines[:root.sourceline])  # lxml's line: where the start tag ends
    q = etree.QName(root)
    tag = f"<{root.prefix}:{q.localname}" if root.prefix else f"<{q.localname}"
    at = text.rfind(tag, 0, end)
    return root.getroottree(), text[:at] if at >= 0 else ""


def _text(tree: etree._ElementTree, prolog: str) -> str:
    root = tree.getroot()
    after = "".join("\n" + etree.tostring(el, encoding="unicode", with_tail=False) for el in root.itersiblings())
    return prolog + etree.tostring(root, encoding="unicode", with_tail=False) + after + "\n"


def _number(v: float) -> str:
    return "0" if v == 0 else repr(float(v))


def _rebase(root, attr: str, folder: str, new_folder: str) -> None:
    """Relative file names in ``attr`` attributes made relative to ``new_folder``."""
    if os.path.realpath(folder) == os.path.realpath(new_folder):
        return
    for el in root.iter():
        name = el.get(attr) if isinstance(el.tag, str) else None
        if name and not os.path.isabs(name) and "://" not in name:
            el.set(attr, os.path.relpath(os.path.join(folder, name), new_folder))


def _pm2e_element(root, kind: str, element: str):
    found = [el for el in root.findall(f"{{{NS}}}{TAGS[kind]}") if el.get("name") == element]
    return found[0] if len(found) == 1 else None


def _set_pm2e(file: str, el, kind: str, element: str, field: str, value: float, current: dict) -> None:
    """A pm2e element's attribute (module docstring: E or G beside nu)."""
    if field in ("E", "G") and el.get("nu") is not None:
        del el.attrib["nu"]
        el.set("G", _number(current[f"{element}.G"]))
    el.set(field, _number(value))


def _set_origin(file: str, root, joint: str, fields: dict, analysed: dict) -> None:
    """A URDF joint's ``<origin>``, if the file's is the one analysed (module docstring)."""
    el = next((j for j in root.findall("joint") if j.get("name") == joint), None)
    o = el.find("origin") if el is not None else None
    raw = [float(v) for v in ((o.get("xyz") if o is not None else None) or "0 0 0").split()] + \
        [float(v) for v in ((o.get("rpy") if o is not None else None) or "0 0 0").split()]
    analysed = [analysed[f"{joint}.origin.{a}"] for a in ORIGIN]
    if el is None or any(abs(r - a) > EXACT * max(abs(a), 1.0) for r, a in zip(raw, analysed)):
        raise ModelError(file, f'<joint name="{joint}">', "--out: the origin analysed is not this file's (the "
                         "importer rebuilt the joint): the design cannot be written in this file")
    if o is None:
        o = etree.SubElement(el, "origin")
    for key, axes in (("xyz", ORIGIN[:3]), ("rpy", ORIGIN[3:])):
        if any(a in fields for a in axes):
            v = (o.get(key) or "0 0 0").split()
            for k, a in enumerate(axes):
                if a in fields:
                    v[k] = _number(fields[a])
            o.set(key, " ".join(v))


def edited_model(design: Design, values: dict, model: str, out: str, extension=None, closures=None,
                 export=None) -> EditedModel:
    """The files of the design ``values`` (resolved names -> value) of the model read from ``model``
    (with ``extension``, ``closures`` as the command line gave them), for ``--out`` ``out``;
    ``export(mechanism)`` gives the pm2e URDF text of a xacro model (module docstring)."""
    lay = _layout(design, model, extension, closures)
    params = design.parameters()
    current = {n: p.value for n, p in params.items()} | values
    if lay.kind == "xacro":
        note = (f"{out}: the xacro model {Path(lay.target).name} is written as its expanded pm2e URDF (pm2e export): "
                "its properties and expressions are not edited")
        return EditedModel(((out, export(design.mechanism(values))),), notes=(note,), exported=True)
    target, target_prolog = _parse(lay.target)
    side, side_prolog = _parse(lay.sidecar) if lay.sidecar else (None, "")
    cli = design.joint_stiffness or {}
    file_roles = design.source.extension.joints
    changed = {"target": False, "sidecar": False}
    mjcf_changes, origins = [], {}
    for name, value in values.items():
        p = params[name]
        element, field = name.rsplit(".", 1)
        if p.kind in ("stiffness", "rest") and (element in cli or (element not in file_roles and "*" in cli)):
            raise ModelError(model, "--joint-stiffness", f"--out: '{name}' comes from --joint-stiffness, not from a "
                             "file: give the joint's role in the model file or a sidecar to write its design")
        if p.kind == "origin":
            if lay.kind == "mjcf":
                mjcf_changes.append((name, p.kind, element, field, value))
            else:
                origins.setdefault(element.rsplit(".", 1)[0], {})[field] = value
            continue
        el = _pm2e_element(side.getroot(), p.kind, element) if side is not None else None
        if el is not None:
            _set_pm2e(lay.sidecar, el, p.kind, element, field, value, current)
            changed["sidecar"] = True
            continue
        el = _pm2e_element(target.getroot(), p.kind, element) if lay.kind != "mjcf" else None
        if el is not None:
            _set_pm2e(lay.target, el, p.kind, element, field, value, current)
        elif lay.kind == "mjcf" and p.kind in ("stiffness", "rest"):
            mjcf_changes.append((name, p.kind, element, field, value))
        else:
            raise ModelError(lay.target, None, f"--out: '{name}' ({p.where}) is no attribute of the model's files "
                             f"(the {lay.kind} importer derived it): give it in a sidecar to write its design")
        changed["target"] = True
    for joint, fields in origins.items():
        _set_origin(lay.target, target.getroot(), joint, fields, {n: p.value for n, p in params.items()})
        changed["target"] = True
    paths = _paths(lay, out, list(design.source.files))
    target_out = paths["target"] if lay.model_is_sidecar else out
    if mjcf_changes:
        changed["target"] = True
    if changed["target"] or not lay.model_is_sidecar:
        if lay.kind == "mjcf":
            from .mjcf_edit import edit_mjcf
            moved = {e.rsplit(".", 1)[0] for _, k, e, _, _ in mjcf_changes if k == "origin"}
            edit_mjcf(lay.target, target, mjcf_changes,
                      {j: {a: current[f"{j}.origin.{a}"] for a in ORIGIN} for j in moved}, target_out)
        else:
            _rebase(target.getroot(), "filename", os.path.dirname(os.path.abspath(lay.target)),
                    os.path.dirname(os.path.abspath(target_out)))
    files, ext_back, closures_back = [], None, closures
    if lay.model_is_sidecar:
        write_target = changed["target"]
        urdf = target_out if write_target else lay.target
        attr = "urdf" if side.getroot().get("urdf") is not None else "model"
        given = side.getroot().get(attr)
        if write_target or ("://" not in given and not os.path.isabs(given)):
            side.getroot().set(attr, os.path.relpath(os.path.abspath(urdf), os.path.dirname(os.path.abspath(out))))
        files.append((out, _text(side, side_prolog)))
        if write_target:
            files.append((target_out, _text(target, target_prolog)))
            if lay.kind == "gepetto":
                files.append((paths["yaml"], Path(lay.yaml).read_text()))
                closures_back = None
        return EditedModel(tuple(files), None, closures_back)
    files.append((out, _text(target, target_prolog)))
    if side is not None:
        ext_back = lay.sidecar
        if changed["sidecar"]:
            ext_back = paths["sidecar"]
            if side.getroot().get("urdf") is not None:
                side.getroot().set("urdf", os.path.relpath(os.path.abspath(out),
                                                           os.path.dirname(os.path.abspath(ext_back))))
            files.append((ext_back, _text(side, side_prolog)))
    if lay.kind == "gepetto" and closures is None:
        files.append((paths["yaml"], Path(lay.yaml).read_text()))
    return EditedModel(tuple(files), ext_back, closures_back)


def write_model(edited: EditedModel) -> list[str]:
    """Write the files (each atomically: :func:`pm2e_pin.files.write_atomic`); the paths written."""
    from ..files import write_atomic
    written = []
    for path, text in edited.files:
        write_atomic(path, text, "model file")
        written.append(str(path))
    return written


def write_design(design: Design, values: dict, model: str, out: str, extension=None, closures=None, export=None,
                 end_effector_link=None, ee_directions=None) -> tuple[list, tuple]:
    """:func:`edited_model` checked (:func:`check_model`) in a temporary folder first, then written
    beside ``out``: a design the format cannot carry writes nothing. (The paths written, the notes.)"""
    import tempfile
    with tempfile.TemporaryDirectory(prefix="pm2e-design-") as folder:
        trial = edited_model(design, values, model, os.path.join(folder, Path(out).name), extension, closures,
                             export)
        write_model(trial)
        check_model(trial, design, values, end_effector_link, ee_directions)
    edited = edited_model(design, values, model, out, extension, closures, export)
    return write_model(edited), edited.notes


def _placement(values: dict, joint: str):
    xyz = [values[f"{joint}.origin.{a}"] for a in ORIGIN[:3]]
    return pin.SE3(pin.rpy.rpyToMatrix(*[values[f"{joint}.origin.{a}"] for a in ORIGIN[3:]]), np.array(xyz))


def check_model(edited: EditedModel, design: Design, values: dict, end_effector_link=None,
                ee_directions=None) -> None:
    """Read the written model back (as the command line would, with the same options) and check that
    every parameter is the design's: those of ``values`` changed, the others as the file had them (an
    origin's angles as the rotation they give: rpy of the same rotation may differ by 2 pi)."""
    out = edited.files[0][0]
    back = load_design(out, extension=edited.extension, closures=edited.closures,
                       joint_stiffness=None if edited.exported else design.joint_stiffness,
                       end_effector_link=end_effector_link, ee_directions=ee_directions)
    got = {n: p.value for n, p in parameters(back.source, back.joint_stiffness).items()}
    want = {n: values.get(n, p.value) for n, p in design.parameters().items()}
    for name, w in want.items():
        have = got.get(name, "missing")
        if w is None and have is None:
            continue
        if have == "missing" or have is None or w is None:
            wrong = True
        elif name.rsplit(".", 1)[1] in ORIGIN[3:] and ".origin." in name:
            joint = name.rsplit(".", 2)[0]
            wrong = float(np.linalg.norm(pin.log6(_placement(want, joint).inverse() * _placement(got, joint))
                                         .vector)) > EXACT
        else:
            wrong = abs(have - w) > EXACT * max(abs(w), 1.0)
        if wrong:
            changed = ", ".join(list(values)[:3]) + (", ..." if len(values) > 3 else "")
            how = f"changing {changed} changes it too in this format: its importer derives it" \
                if name not in values else "a value this format cannot carry"
            raise ModelError(model_name(design), "--out", f"the design cannot be written in this format: {name} "
                             f"would read back as {have} instead of {w} ({how})")


def model_name(design: Design) -> str:
    return " + ".join(design.source.files)
