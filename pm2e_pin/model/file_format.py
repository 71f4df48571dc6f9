"""The pm2e model format: a URDF tree plus namespaced mechanism elements.

URDF has no loops, so a mechanism file is a URDF whose tree holds every serial chain as a
branch, plus elements in the ``pm2e`` namespace (:data:`NS`) that plain URDF parsers
(Pinocchio, yourdfpy, check_urdf) skip: loop closures, joint roles with stiffness and
rest value, end-effectors and their reference points, the planar flag and named poses.
The same elements may instead live in a sidecar file whose root is
``<pm2e:extension urdf="...">`` next to an unmodified URDF (e.g. a robot from
example-robot-data). See ``docs/model-format.md``.

This module finds a model's files (``package://`` URIs, the sidecar) and reads them into a
:class:`ModelSource`: the URDF tree (:mod:`.urdf`) and the pm2e elements (:mod:`.extension_xml`,
:mod:`.extension`); :mod:`.mechanism` ties it to the Pinocchio model.
"""
from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from ..errors import ModelError
from .extension import Extension
from .extension_xml import merge_extensions, pm2e_tag, read_extension
from .urdf import UrdfTree, check_attributes, describe, read_urdf_tree, read_xml, required_attribute

@dataclass(frozen=True)
class ModelSource:
    """A model as read from disk: the URDF text and tree, and the extension."""

    urdf_path: str
    urdf_xml: str
    tree: UrdfTree
    extension: Extension
    files: tuple[str, ...]  # the files that were read, for messages
    package_dirs: tuple[str, ...] = ()
    imported: tuple[str, ...] = ()  # for an imported model: what was imported and from where (pm2e info)


def package_dirs_for(path: str) -> list[str]:
    """Directories in which ``package://NAME/...`` is looked up.

    The directory of the file and its parents, ROS_PACKAGE_PATH, and the robots folder of
    example-robot-data (installed as a dependency).
    """
    dirs = []
    here = Path(path).resolve().parent
    dirs += [str(here), str(here.parent)]
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    erd = example_robot_data_dir()
    if erd:
        dirs.append(erd)
    return dirs


@functools.lru_cache(maxsize=None)
def example_robot_data_dir() -> str | None:
    """The ``robots`` folder shipped by the example-robot-data wheel, if installed: where its cmeel
    wheel puts it on the path (a few stat calls), else from the wheel's file list (importlib.metadata
    and the list cost about 50 ms, once)."""
    for entry in sys.path:
        robots = Path(entry or ".") / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if robots.is_dir():
            return str(robots)
    try:
        from importlib.metadata import PackageNotFoundError, files
        for f in files("example-robot-data") or ():
            parts = Path(str(f)).parts
            if "robots" in parts and parts[-1].endswith(".urdf"):
                p = Path(str(f.locate()))
                i = parts.index("robots")
                return str(p.parents[len(parts) - i - 2])
    except (PackageNotFoundError, ImportError):  # pragma: no cover - dependency missing
        return None
    return None


def resolve_package_uri(uri: str, base_file: str) -> str:
    """Resolve ``package://pkg/rel``, an absolute or a relative path (to ``base_file``)."""
    if uri.startswith("package://"):
        rel = uri[len("package://"):]
        for d in package_dirs_for(base_file):
            candidate = Path(d) / rel
            if candidate.is_file():
                return str(candidate)
        raise ModelError(base_file, None, f"cannot find '{uri}' (searched the file's folder, "
                         "ROS_PACKAGE_PATH and example-robot-data)")
    p = Path(uri)
    if not p.is_absolute():
        p = Path(base_file).resolve().parent / p
    return str(p)


def read_model_source(path: str | os.PathLike, extension: str | os.PathLike | None = None) -> ModelSource:
    """Read a model: a URDF with pm2e elements, a sidecar ``<pm2e:extension>``, or a URDF plus sidecar."""
    path = str(path)
    doc = read_xml(path)
    root = doc.getroot()
    files = [path]
    ext_root = None
    if pm2e_tag(root) == "extension":
        if extension is not None:
            raise ModelError(path, describe(root), "is itself an extension file; pass the URDF instead")
        check_attributes(root, {"urdf"}, path)
        ext_file, ext_root = path, root
        path = resolve_package_uri(required_attribute(root, "urdf", path), path)
        doc = read_xml(path)
        root = doc.getroot()
        files.insert(0, path)
    elif extension is not None:
        ext_file = str(extension)
        ext_root = read_xml(ext_file).getroot()
        if pm2e_tag(ext_root) != "extension":
            raise ModelError(ext_file, describe(ext_root), "an extension file's root must be <pm2e:extension>")
        files.append(ext_file)
    tree = read_urdf_tree(root, path)
    ext = read_extension(root, path)
    if ext_root is not None:
        ext = merge_extensions(ext, read_extension(ext_root, ext_file), ext_file)
    xml = etree.tostring(root, encoding="unicode")
    return ModelSource(path, xml, tree, ext, tuple(files), tuple(package_dirs_for(path)))
