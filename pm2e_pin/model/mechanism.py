"""The immutable mechanism description: Pinocchio model, pm2e extension and topology.

Like Pinocchio's ``Model``, a :class:`Mechanism` never changes once built; everything that
depends on a pose lives in a :class:`~pm2e_pin.assembly.Configuration`, and the analyses
are plain functions of the two.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..files import quiet_stderr
from ..labelled import axes_for
from .elements import flexure_stiffness, place_elements
from .file_format import ModelSource, read_model_source
from .extension_xml import resolve_directions
from .urdf import pinocchio_urdf
from .extension import EndEffector, JointRole
from .topology import (
    Body,
    Chain,
    TopologyError,
    carrying_joints,
    check_roles,
    detached_closures,
    find_bodies,
    find_chains,
    find_closures,
    find_joints,
)


@dataclass(frozen=True, eq=False)
class Mechanism:
    """A parsed mechanism. Build it with :func:`pm2e_pin.load_mechanism` (any format) or
    :func:`load_native_mechanism` (a pm2e file)."""

    source: ModelSource
    model: pin.Model
    bodies: dict  # link name -> Body
    chains: tuple  # Chain, in file order: the legs (empty where the tree does not decompose into legs)
    end_effectors: dict  # name -> EndEffector
    elements: tuple = ()  # StructuralElement, per chain (see structural.py)
    restrictions: dict = field(default_factory=dict)  # chain name -> Restriction
    directions: dict = field(default_factory=dict)  # ee name -> declared axes (tuple), for a reduced-mobility EE
    joints: tuple = ()  # ChainJoint: every revolute and prismatic joint of the tree, with its role
    closures: tuple = ()  # Closure: every loop, between two frames of the tree
    legs_problem: str | None = None  # why the tree does not decompose into legs (None: it does)
    ignored_closures: tuple = ()  # loops in branches that carry nothing to an end-effector (left out)

    # ------------------------------------------------------------------ description
    @property
    def name(self) -> str:
        return self.source.tree.name

    @property
    def file(self) -> str:
        return self.source.urdf_path

    @property
    def files(self) -> str:
        """The file(s) the mechanism was read from, for messages."""
        return " + ".join(self.source.files)

    @property
    def planar(self) -> bool:
        return self.source.extension.planar

    @property
    def poses(self) -> dict:
        return self.source.extension.poses

    @property
    def loops(self) -> tuple:
        return self.source.extension.loops

    @property
    def axes(self) -> tuple[str, ...]:
        """Labels of the analysis space (``rz x y`` or ``rx ry rz x y z``)."""
        return axes_for(self.planar)

    @property
    def dim(self) -> int:
        return 3 if self.planar else 6

    @property
    def couplings(self) -> tuple:
        """The joint couplings (:class:`~pm2e_pin.model.extension.Coupling`): q_joint = poly(q_to)."""
        return self.source.extension.couplings

    @property
    def tendons(self) -> tuple:
        """The springs on fixed tendons (:class:`~pm2e_pin.model.extension.TendonSpring`)."""
        return self.source.extension.tendons

    def elements_of(self, chain: Chain) -> tuple:
        return tuple(e for e in self.elements if e.chain == chain.name)

    @property
    def has_legs(self) -> bool:
        """Does the mechanism decompose into the thesis's legs (chains from body to body)?"""
        return self.legs_problem is None

    def require_legs(self, what: str) -> None:
        """:class:`ModelError` naming why ``what`` (an analysis of the thesis's legs) is not defined here."""
        if self.legs_problem is not None:
            raise ModelError(self.files, what, f"needs the mechanism as legs from body to body (Ch. 2), which this "
                             f"one is not: {self.legs_problem}; the elastic model's loadings (none, exact) "
                             "analyse any topology")

    def joint(self, name: str):
        """A revolute or prismatic joint of the tree, with its role."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def chain(self, name: str) -> Chain:
        for c in self.chains:
            if c.name == name:
                return c
        raise KeyError(name)

    def body_of_ee(self, ee: EndEffector) -> Body | None:
        return self.bodies.get(ee.link)

    @property
    def is_pm2e(self) -> bool:
        """Two end-effectors: a parallel manipulator with two end-effectors (Ch. 5, 6)."""
        return len(self.end_effectors) == 2

    @cached_property
    def end_effector(self) -> EndEffector:
        """The single end-effector of a parallel (or serial) manipulator."""
        if len(self.end_effectors) != 1:
            raise ModelError(self.files, None, f"this analysis needs exactly one end-effector, "
                             f"the model has {len(self.end_effectors)} (a PM2E: use the two-end-effector analysis)")
        return next(iter(self.end_effectors.values()))

    @cached_property
    def home_pose(self) -> str | None:
        """The named pose from which assembly starts (``home=``, else the first pose)."""
        ext = self.source.extension
        return ext.home or next(iter(ext.poses), None)

    # ------------------------------------------------------------------ checks
    def check_parallel(self) -> None:
        """Raise unless every chain runs from the base to the one end-effector (a PM)."""
        ee = self.end_effector
        base = self.source.tree.root
        for c in self.chains:
            end_ok = c.end == ee.link
            if c.start != base or not end_ok:
                raise ModelError(self.files, f"chain '{c.name}'",
                                 f"runs from '{c.start}' to '{c.end}'; a parallel manipulator's chains "
                                 f"run from the base '{base}' to the end-effector '{ee.link}'")
        if not self.chains:
            raise ModelError(self.files, None, "no chain: add <pm2e:loop> elements or an end-effector on a chain")

    def limits(self, joint_id: int) -> tuple[float, float]:
        i = self.model.idx_qs[joint_id]
        return float(self.model.lowerPositionLimit[i]), float(self.model.upperPositionLimit[i])


def load_native_mechanism(path: str | os.PathLike, extension: str | os.PathLike | None = None,
                   joint_stiffness: dict[str, JointRole] | None = None,
                   end_effector_link: str | None = None, ee_directions: str | None = None) -> Mechanism:
    """Read a model file (URDF with pm2e elements, or a sidecar) into a :class:`Mechanism`.

    ``joint_stiffness`` gives or overrides joint roles (key ``*``: every chain joint that has
    no role) and ``end_effector_link`` names the end-effector of a model that declares none,
    e.g. to analyse a plain serial arm from example-robot-data. ``ee_directions`` declares the
    directions of the (one) end-effector, as ``<pm2e:end_effector directions="...">`` does.
    Other formats (MJCF, Gepetto's URDF + YAML, xacro): :func:`pm2e_pin.formats.load_mechanism`.
    """
    return mechanism_from_source(read_model_source(path, extension), joint_stiffness, end_effector_link,
                                 ee_directions)


def build_model(urdf_xml: str, file: str) -> pin.Model:
    """Pinocchio's model of a URDF text (:func:`pinocchio_urdf`). urdfdom prints its own
    multi-line ``Error: ...`` messages on stderr: they are kept off the console, and the first
    one is said in the :class:`ModelError` naming ``file``."""
    try:
        with quiet_stderr() as noise:
            return pin.buildModelFromXML(pinocchio_urdf(urdf_xml))
    except (RuntimeError, ValueError) as exc:
        said = [line.strip() for line in "".join(noise).splitlines() if line.strip().startswith("Error:")]
        detail = f" (urdfdom: {said[0][len('Error:'):].strip()})" if said else ""
        raise ModelError(file, None, f"Pinocchio cannot build the tree: {exc}{detail}") from None


def mechanism_from_source(source: ModelSource, joint_stiffness: dict[str, JointRole] | None = None,
                          end_effector_link: str | None = None, ee_directions: str | None = None) -> Mechanism:
    """The :class:`Mechanism` of a model as read (:class:`ModelSource`), from any format."""
    if end_effector_link is not None:
        source = _with_end_effector(source, end_effector_link)
    model = build_model(source.urdf_xml, source.urdf_path)
    files = " + ".join(source.files)
    ext = _with_flexure_stiffness(source.extension, files)
    bodies = find_bodies(model, source.tree, ext, source.urdf_path)
    closures = find_closures(model, ext, files)
    joints = find_joints(model, ext, files, joint_stiffness)
    if not ext.end_effectors:
        raise ModelError(files, None, "no <pm2e:end_effector>")
    ee_frames = []
    for e in ext.end_effectors:
        if not model.existFrame(e.link, pin.BODY):
            raise ModelError(files, e.where, f"link '{e.link}' is not a link of the URDF")
        ee_frames.append(model.getFrameId(e.link, pin.BODY))
    ignored = detached_closures(model, closures, ee_frames)  # in branches that carry nothing to an end-effector
    closures = tuple(c for c in closures if c not in ignored)
    carrying = carrying_joints(model, [f for c in closures for f in (c.frame_a, c.frame_b)] + ee_frames)
    check_roles(model, joints, carrying, files)
    for j in joints:  # a joint on a branch that carries nothing (the other leg) keeps its value: no stiffness needed
        if j.role is not None and j.role.elastic and j.role.stiffness is None and j.joint_id in carrying:
            raise ModelError(files, j.role.where, f"{j.role.role} joint needs a stiffness (N/m or N m/rad) "
                             "or a <pm2e:cross_flexure> that realises it")
    try:
        chains, legs_problem = find_chains(model, ext, bodies, files, joint_stiffness), None
    except TopologyError as exc:
        chains, legs_problem = [], exc.problem
    if legs_problem is None:
        legs_problem = _beyond_legs(ext, joints)
        chains = [] if legs_problem else chains
    if legs_problem is not None and (ext.structural_elements or ext.restrictions):
        what = (ext.structural_elements or ext.restrictions)[0]
        raise ModelError(files, what.where, f"structural elements and twists of restriction sit on legs, and this "
                         f"mechanism has none: {legs_problem}")
    elements = place_elements(model, source.tree, ext, chains, files)
    restrictions = _restrictions(ext, chains, 3 if ext.planar else 6, files)
    ee = {e.name: e for e in ext.end_effectors}
    for pose in ext.poses.values():
        for name in pose.ee:
            if name not in ee:
                raise ModelError(files, pose.where, f"unknown end-effector '{name}'")
        for jname in pose.joints:
            problem = joint_problem(model, joints, jname)
            if problem:
                raise ModelError(files, pose.where, problem)
    directions = _directions(ext, ee_directions, files)
    return Mechanism(replace(source, extension=ext), model, bodies, tuple(chains), ee, elements, restrictions,
                     directions, tuple(joints), closures, legs_problem, tuple(c.name for c in ignored))


def _beyond_legs(ext, joints) -> str | None:
    """What the thesis's leg analysis leaves out though the tree has legs: joint couplings, tendon
    springs and locked joints tie or hold joints (the elastic model takes them), or None."""
    if ext.couplings:
        return f"its joints are coupled (coupling '{ext.couplings[0].name}')"
    if ext.tendons:
        return f"a tendon spring ties its joints ('{ext.tendons[0].name}')"
    locked = [j.name for j in joints if j.role is not None and j.role.role == "locked"]
    if locked:
        return f"joint '{locked[0]}' is locked"
    return None


def _directions(ext, override: str | None, files: str) -> dict:
    """End-effector name -> its declared axes, for the end-effectors that declare fewer than all."""
    out = {}
    if override is not None:
        if len(ext.end_effectors) != 1:
            raise ModelError(files, "--ee-directions", f"needs a model with one end-effector (this one has "
                             f"{len(ext.end_effectors)}): declare them with <pm2e:end_effector directions=...>")
        ext = replace(ext, end_effectors=(replace(ext.end_effectors[0], directions=override, where="--ee-directions"),))
    for e in ext.end_effectors:
        if e.directions is not None:
            axes = resolve_directions(e.directions, ext.planar, files, e.where)
            if len(axes) < (3 if ext.planar else 6):
                out[e.name] = axes
    return out


def joint_problem(model: pin.Model, joints, name: str) -> str | None:
    """Why ``name`` cannot take a joint value (a pose's seed, ``--joints``), or None: only the
    revolute and prismatic joints of the tree can; Pinocchio's root ``universe`` is not a
    joint of the model."""
    if any(j.name == name for j in joints):
        return None
    names = [j.name for j in joints]
    known = ", ".join(names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "")
    if name == "universe" or not model.existJointName(name):
        root = " ('universe' is Pinocchio's root, not a joint of the model)" if name == "universe" else ""
        return f"unknown joint '{name}'{root} (the joints: {known})"
    return f"joint '{name}' is not a revolute or prismatic joint (the joints: {known})"


def _with_flexure_stiffness(ext, files: str):
    """Give each joint realised by a cross flexure its kinematic stiffness (Eq. 3.10)."""
    joints = dict(ext.joints)
    for fl in ext.flexures:
        role = joints.get(fl.joint)
        if role is None or role.role != "passive_compliant":
            raise ModelError(files, fl.where, f"joint '{fl.joint}' must have role passive_compliant "
                             "to be realised by a cross flexure")
        if role.stiffness is not None:
            raise ModelError(files, fl.where, f"joint '{fl.joint}' has stiffness={role.stiffness:g} and a cross "
                             "flexure: give the stiffness once")
        joints[fl.joint] = replace(role, stiffness=flexure_stiffness(fl))
    return replace(ext, joints=joints)


def _restrictions(ext, chains, dim: int, files: str) -> dict:
    by_name = {c.name: c for c in chains}
    out = {}
    for r in ext.restrictions:
        chain = by_name.get(r.chain)
        if chain is None:
            raise ModelError(files, r.where, f"no chain '{r.chain}'")
        if r.chain in out:
            raise ModelError(files, r.where, f"chain '{r.chain}' has two <pm2e:restriction> elements")
        if len(r.twists) != dim - chain.connectivity:
            raise ModelError(files, r.where, f"chain '{r.chain}' has {chain.connectivity} joints, so it needs "
                             f"{dim - chain.connectivity} twists of restriction, not {len(r.twists)}")
        out[r.chain] = r
    return out


def _with_end_effector(source: ModelSource, link: str) -> ModelSource:
    ext = source.extension
    if ext.end_effectors:
        raise ModelError(" + ".join(source.files), ext.end_effectors[0].where,
                         "the model already declares its end-effector(s)")
    return replace(source, extension=replace(ext, end_effectors=end_effectors_named(link)))


def end_effectors_named(links: str) -> tuple:
    """The end-effectors ``--ee-link`` names: ``LINK`` or ``LINK1,LINK2`` (a PM2E), each named after its link."""
    names = [s.strip() for s in links.split(",")]
    if not all(names) or len(set(names)) != len(names) or len(names) > 2:
        raise ModelError(None, "--ee-link", f"'{links}': give one link, or two different links (a PM2E)")
    return tuple(EndEffector(n, n, where="--ee-link") for n in names)


def wrap_angle(value: float, lower: float = -np.pi, upper: float = np.pi, center: float = 0.0) -> float:
    """A revolute joint value moved by whole turns to the representative nearest ``center``
    within [lower, upper] (if none lies within, the one nearest ``center``).

    ``center`` is the rest value of a spring joint (so that q - rest is the spring's deflection)
    and 0 otherwise, giving values in (-pi, pi] where the limits allow.
    """
    v = center + float(np.arctan2(np.sin(value - center), np.cos(value - center)))
    inside = [c for c in (v, v - 2 * np.pi, v + 2 * np.pi, v - 4 * np.pi, v + 4 * np.pi)
              if lower - 1e-12 <= c <= upper + 1e-12]
    return min(inside, key=lambda c: abs(c - center)) if inside else v
