"""The kinematics of many poses at once: forward kinematics and the loop closures of N poses (a map's engine).

The equations are those of :mod:`.assembly`: the unknowns are the joints of every chain and the
placements of the bodies that are not end-effectors, the equations the loop closures (a 6D weld,
``x y rz`` of a planar loop, the point of a ball or point closure), each error
``[p1 - p2; log3(R1 R2^T)]``. What differs is the arithmetic: every quantity has a leading axis of
N poses and each operation is one numpy call for all of them.

- Forward kinematics (:meth:`BatchedMechanism.placements`): each joint's world placement from its
  parent's, the constant joint placement of Pinocchio's model and the joint's own motion (Rodrigues
  for a revolute joint, a translation along the axis for a prismatic one), exact for every value.
- Joint twists at the world origin, thesis order ``[w; p x w]`` (revolute) or ``[0; axis]``
  (prismatic), as :func:`pm2e_pin.kinematics.jacobians.spatial_twists` takes them from Pinocchio.
- The closures' residual and Jacobian for every pose at once, in independent groups (the closures
  that share an unknown body); :mod:`.batched_assembly` solves them and checks the result.

A mechanism with a feature these kinematics do not model raises :class:`NotBatchable`: the caller
(:mod:`pm2e_pin.studies.maps`) uses the single-pose route instead.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.mechanism import Mechanism
from .assembly import Configuration
from .loop_closure import CLOSURE_ROWS
from . import compiled
from .batched_screws import cross, exp3, jlog3, log3, quaternions, skew, times

PLANAR_BODY = (0, 1, 5)  # a planar body's unknowns among [vx vy vz wx wy wz]


class NotBatchable(Exception):
    """The mechanism has a feature the batched kinematics does not model (the caller uses the
    single-pose route instead); the message says which."""


@dataclass(frozen=True, eq=False)
class _Joint:
    """One Pinocchio joint as the batched forward kinematics needs it."""

    id: int
    parent: int
    kind: str  # "revolute", "prismatic" or "body" (a floating body's joint)
    R0: np.ndarray  # the joint placement in its parent (Pinocchio's jointPlacements)
    p0: np.ndarray
    axis: np.ndarray  # in the joint frame (revolute, prismatic)
    index: int  # the coordinate (chain joint) or the body it moves

    @property
    def R0K(self) -> np.ndarray:
        """R0 [axis]x and R0 [axis]x^2: R0 Rot(axis, q) = R0 + sin q R0K[0] + (1 - cos q) R0K[1] (Rodrigues)."""
        K = np.array([[0.0, -self.axis[2], self.axis[1]], [self.axis[2], 0.0, -self.axis[0]],
                      [-self.axis[1], self.axis[0], 0.0]])
        return np.array([self.R0 @ K, self.R0 @ K @ K])


@dataclass(frozen=True, eq=False)
class _Frame:
    joint: int
    R: np.ndarray
    p: np.ndarray


@dataclass(frozen=True, eq=False)
class _Closure:
    name: str
    chain: int  # index in mech.chains
    tip: _Frame
    to: _Frame | None  # None: the end-effector placement itself (a serial arm)
    ee: str | None
    rows: tuple  # of [x y z rx ry rz]
    checked: tuple
    start_body: int | None  # index of an unknown body the chain starts on
    end_body: int | None  # index of an unknown body the chain ends on


@dataclass(frozen=True, eq=False)
class State:
    """N configurations: the chain joints' values (N x n, in :attr:`BatchedMechanism.coordinates` order)
    and the world placements of the floating bodies' joints (N x b x 3 x 3, N x b x 3)."""

    qj: np.ndarray
    Rb: np.ndarray
    pb: np.ndarray

    def __len__(self) -> int:
        return len(self.qj)

    def take(self, index) -> "State":
        return State(self.qj[index], self.Rb[index], self.pb[index])


@dataclass(frozen=True, eq=False)
class ClosureErrors:
    """Every closure of N states (N x m x ...): its chain's tip point p1, what it meets (p2), the
    relative rotation R1 R2^T of the two frames and the 6 errors [position (world); log3(R1 R2^T)]: the residual, and
    what its Jacobian is made from."""

    P: "Placements"
    p1: np.ndarray
    p2: np.ndarray
    Rrel: np.ndarray
    e: np.ndarray  # N x m x 6

    def take(self, index) -> "ClosureErrors":
        return ClosureErrors(Placements(self.P.R[index], self.P.p[index]), self.p1[index], self.p2[index],
                             self.Rrel[index], self.e[index])


@dataclass(frozen=True, eq=False)
class Placements:
    """World placements of every joint of the model for N configurations (index 0: the universe)."""

    R: np.ndarray  # N x njoints x 3 x 3
    p: np.ndarray  # N x njoints x 3

    def frame(self, f: _Frame) -> tuple[np.ndarray, np.ndarray]:
        R = self.R[:, f.joint]
        return times(R, f.R), self.p[:, f.joint] + times(R, f.p)


class BatchedMechanism:
    """The batched kinematics of a mechanism: built once, then used for any number of poses."""

    def __init__(self, mech: Mechanism, may_compile: bool = True):
        """``may_compile``: large batches may run numba's kernels (:mod:`.compiled`)."""
        model = mech.model
        self.mech = mech
        self.may_compile = may_compile
        self.coordinates = tuple(j for c in mech.chains for j in c.joints)
        column = {j.joint_id: k for k, j in enumerate(self.coordinates)}
        self.bodies = tuple(b for b in mech.bodies.values() if not b.is_base)
        body_index = {b.joint_id: k for k, b in enumerate(self.bodies)}
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        joints = []
        for jid in range(1, model.njoints):
            M = model.jointPlacements[jid]
            if jid in body_index:
                if model.parents[jid] != 0 or not M.isIdentity():
                    raise NotBatchable("a floating body that is not placed directly in the world frame")
                joints.append(_Joint(jid, 0, "body", M.rotation, M.translation, np.zeros(3), body_index[jid]))
                continue
            if jid not in column:
                raise NotBatchable(f"joint '{model.names[jid]}' is neither a chain joint nor a body")
            j = self.coordinates[column[jid]]
            local = pin.getJointJacobian(model, data, jid, pin.LOCAL)[:, model.idx_vs[jid]]  # [v; w], joint frame
            axis = local[3:] if j.kind == "revolute" else local[:3]
            joints.append(_Joint(jid, model.parents[jid], j.kind, M.rotation.copy(), M.translation.copy(),
                                 axis.copy(), column[jid]))
        self.joints = tuple(joints)
        self._make_levels()
        self.njoints = model.njoints
        self.unknown_bodies = tuple(k for k, b in enumerate(self.bodies) if b.end_effector is None)
        self.body_columns = PLANAR_BODY if mech.planar else tuple(range(6))
        nc = len(self.coordinates)
        self.body_offset = {b: nc + len(self.body_columns) * i for i, b in enumerate(self.unknown_bodies)}
        self.n_unknowns = nc + len(self.body_columns) * len(self.unknown_bodies)
        self.chain_columns = []
        start = 0
        for c in mech.chains:
            self.chain_columns.append(np.arange(start, start + len(c.joints)))
            start += len(c.joints)
        self.closures = tuple(self._closure(k, c, body_index) for k, c in enumerate(mech.chains))
        self.groups = self._groups()
        self._make_closure_tables()
        self.ee_body = {b.end_effector: k for k, b in enumerate(self.bodies) if b.end_effector is not None}
        q0 = pin.neutral(model)
        self.neutral = q0
        self.limits = np.array([mech.limits(j.joint_id) for j in self.coordinates]).reshape(-1, 2)
        self.rest = np.array([j.role.rest if (j.kind == "revolute" and j.role.elastic and j.role.rest is not None)
                              else 0.0 for j in self.coordinates])
        self.revolute = np.array([j.kind == "revolute" for j in self.coordinates])

    def compiles(self, poses: int) -> bool:
        """Whether a batch of ``poses`` runs the compiled kernels (:func:`.compiled.wanted`)."""
        return self.may_compile and compiled.wanted(poses)

    def _closure(self, k: int, c, body_index: dict) -> _Closure:
        model = self.mech.model

        def frame(fid: int) -> _Frame:
            f = model.frames[fid]
            return _Frame(f.parentJoint, f.placement.rotation.copy(), f.placement.translation.copy())

        kind = c.loop.kind if c.loop is not None else "weld"
        rows, checked = CLOSURE_ROWS[kind]
        ee_by_link = {e.link: e.name for e in self.mech.end_effectors.values()}
        start = self.mech.bodies[c.start]
        end = self.mech.bodies.get(c.end)
        unknown = set(self.unknown_bodies)

        def unknown_body(b):
            if b is None or b.is_base:
                return None
            i = body_index[b.joint_id]
            return i if i in unknown else None

        return _Closure(c.name, k, frame(c.tip_frame), frame(c.end_frame) if c.end_frame is not None else None,
                        None if c.end_frame is not None else ee_by_link[c.end], rows, checked,
                        unknown_body(start), unknown_body(end) if c.end_frame is not None else None)

    def _groups(self) -> tuple:
        """The closures in independent groups: those that share an unknown body solve together (a
        PM's chains each alone), as (closure indices, their rows in the residual, their unknowns)."""
        parent = list(range(len(self.closures)))

        def root(i):
            while parent[i] != i:
                i = parent[i]
            return i

        owner = {}
        for i, cl in enumerate(self.closures):
            for b in (cl.start_body, cl.end_body):
                if b is not None:
                    if b in owner:
                        parent[root(i)] = root(owner[b])
                    else:
                        owner[b] = i
        first_row = np.cumsum([0] + [len(cl.rows) for cl in self.closures])
        groups = {}
        for i in range(len(self.closures)):
            groups.setdefault(root(i), []).append(i)
        out = []
        for members in groups.values():
            rows = np.concatenate([np.arange(first_row[i], first_row[i + 1]) for i in members])
            cols = list(np.concatenate([self.chain_columns[self.closures[i].chain] for i in members]))
            for b in sorted({b for i in members for b in (self.closures[i].start_body, self.closures[i].end_body)
                             if b is not None}):
                cols += list(range(self.body_offset[b], self.body_offset[b] + len(self.body_columns)))
            out.append((tuple(members), rows, np.array(cols, dtype=int)))
        return tuple(out)

    # ------------------------------------------------------------------ kinematics

    def placements(self, state: State) -> Placements:
        """World placements of every joint (the batched forwardKinematics), one tree depth at a time:
        each joint (Rp, pp) (R0, p0) (Rot(axis, q), axis q), Rodrigues for a revolute joint."""
        N = len(state)
        if self.compiles(N):
            return Placements(*compiled.kernels().placements(state.qj, state.Rb, state.pb, *self._tree))
        R = np.empty((N, self.njoints, 3, 3))
        p = np.empty((N, self.njoints, 3))
        R[:, 0], p[:, 0] = np.eye(3), 0.0
        R[:, self._body_ids], p[:, self._body_ids] = state.Rb[:, self._body_index], state.pb[:, self._body_index]
        for ids, parents, cols, R0, p0, A, B, u in self._levels:
            q = state.qj[:, cols]
            local = R0 + np.sin(q)[..., None, None] * A + (1.0 - np.cos(q))[..., None, None] * B
            Rp = R[:, parents]
            R[:, ids] = Rp @ local
            p[:, ids] = p[:, parents] + np.einsum("nmij,nmj->nmi", Rp, p0 + u * q[..., None])
        return Placements(R, p)

    def _make_levels(self) -> None:
        """The joints grouped by depth in the tree, with their constants (for :meth:`placements`)."""
        bodies = [j for j in self.joints if j.kind == "body"]
        self._body_ids = np.array([j.id for j in bodies], dtype=int)
        self._body_index = np.array([j.index for j in bodies], dtype=int)
        depth = {0: 0}
        for j in self.joints:
            depth[j.id] = 1 if j.kind == "body" else depth[j.parent] + 1
        levels = []
        for d in sorted({depth[j.id] for j in self.joints if j.kind != "body"}):
            js = [j for j in self.joints if j.kind != "body" and depth[j.id] == d]
            rev = [j.kind == "revolute" for j in js]
            zero = np.zeros((3, 3))
            levels.append((np.array([j.id for j in js]), np.array([j.parent for j in js]),
                           np.array([j.index for j in js]), np.array([j.R0 for j in js]), np.array([j.p0 for j in js]),
                           np.array([j.R0K[0] if r else zero for j, r in zip(js, rev)]),
                           np.array([j.R0K[1] if r else zero for j, r in zip(js, rev)]),
                           np.array([np.zeros(3) if r else j.R0 @ j.axis for j, r in zip(js, rev)])))
        self._levels = tuple(levels)
        tree = [j for d in sorted({depth[j.id] for j in self.joints if j.kind != "body"})
                for j in self.joints if j.kind != "body" and depth[j.id] == d]
        ints = {"dtype": np.int64}
        self._tree = (np.array([j.id for j in tree], **ints), np.array([j.parent for j in tree], **ints),
                      np.array([j.kind == "revolute" for j in tree]), np.array([j.index for j in tree], **ints),
                      np.array([j.R0 for j in tree]).reshape(-1, 3, 3), np.array([j.p0 for j in tree]).reshape(-1, 3),
                      np.array([j.axis for j in tree]).reshape(-1, 3), self._body_ids.astype(np.int64),
                      self._body_index.astype(np.int64), self.mech.model.njoints)  # the compiled kernel's tables
        self._chain_axes = []
        for c in self.mech.chains:
            ids = np.array([j.joint_id for j in c.joints], dtype=int)
            axes = np.array([self.joints[j.joint_id - 1].axis for j in c.joints]).reshape(-1, 3)
            rev = np.array([j.kind == "revolute" for j in c.joints])
            self._chain_axes.append((ids, axes, rev))

    def chain_twists(self, P: Placements, chain_index: int) -> np.ndarray:
        """World-origin twists of a chain's joints, thesis order (N x 6 x C): the batched
        :func:`pm2e_pin.kinematics.jacobians.spatial_twists` without a closure's pair:
        [w; p x w] for a revolute joint, [0; axis] for a prismatic one."""
        ids, axes, rev = self._chain_axes[chain_index]
        d = np.einsum("ncij,cj->nci", P.R[:, ids], axes)
        w = np.where(rev[None, :, None], d, 0.0)
        v = np.where(rev[None, :, None], cross(P.p[:, ids], d), d)
        return np.concatenate((w, v), axis=2).transpose(0, 2, 1)

    def targets_state(self, state: State, targets: dict) -> State:
        """``state`` with the end-effector bodies at the target placements ((R, p) per end-effector name)."""
        Rb, pb = state.Rb.copy(), state.pb.copy()
        for name, k in self.ee_body.items():
            Rb[:, k], pb[:, k] = targets[name]
        return State(state.qj, Rb, pb)

    def errors(self, P: Placements, targets: dict) -> list[np.ndarray]:
        """Per closure: N x 6 errors [position (world); log3(R1 R2^T)], as assembly's ``_errors``."""
        e = self.closure_errors(P, targets).e
        return [e[:, i] for i in range(e.shape[1])]

    def closure_errors(self, P: Placements, targets: dict) -> ClosureErrors:
        """The errors of every closure at the placements ``P`` (:class:`ClosureErrors`)."""
        if self.compiles(len(P.R)):
            t = self._tables
            names = self._target_names
            TR = np.stack([targets[k][0] for k in names], axis=1) if names else np.zeros((len(P.R), 0, 3, 3))
            Tp = np.stack([targets[k][1] for k in names], axis=1) if names else np.zeros((len(P.R), 0, 3))
            return ClosureErrors(P, *compiled.kernels().closure_errors(P.R, P.p, *t["tip"], *t["to"],
                                                                      self._target_of, TR, Tp))
        R1, p1, R2, p2 = self._all_ends(P, targets)
        N, m = p1.shape[:2]
        Rrel = R1 @ np.swapaxes(R2, 2, 3)
        e_r = log3(Rrel.reshape(-1, 3, 3)).reshape(N, m, 3)
        return ClosureErrors(P, p1, p2, Rrel, np.concatenate((p1 - p2, e_r), axis=2))

    def residual(self, ce: ClosureErrors) -> np.ndarray:
        """The enforced closure rows (N x R) of the errors ``ce``."""
        return ce.e.reshape(len(ce.e), -1)[:, self._tables["residual"]]

    def residual_and_jacobian(self, state: State, targets: dict):
        """The enforced closure rows (N x R) and, per group of :attr:`groups`, their Jacobian in the
        group's unknowns (N x R_g x U_g), all closures at once (as assembly's ``_residual_and_jacobian``
        forms them from the frames' world Jacobians)."""
        ce = self.closure_errors(self.placements(state), targets)
        return self.residual(ce), self.jacobian(state, ce)

    def jacobian(self, state: State, ce: ClosureErrors) -> list[np.ndarray]:
        """Per group of :attr:`groups`, the Jacobian of the enforced closure rows in the group's unknowns
        (N x R_g x U_g) at ``state``, whose closure errors are ``ce``."""
        t = self._tables
        P, p1, p2, Rrel = ce.P, ce.p1, ce.p2, ce.Rrel
        N, m = len(state), len(self.closures)
        if self.compiles(N):
            JB, start, end = compiled.kernels().jacobian_parts(P.R, P.p, p1, p2, Rrel, ce.e, t["joints"], t["axes"],
                                                                t["revolute"], *t["start"], *t["end"], state.pb)
            return self._scatter(N, JB.reshape(N, -1), {"start": start.reshape(N, -1), "end": end.reshape(N, -1)})
        e_r = ce.e[:, :, 3:]
        Jl = jlog3(e_r.reshape(-1, 3)).reshape(N, m, 3, 3) @ np.swapaxes(Rrel, 2, 3)  # d log3 = Jlog3 R^T (w1 - R w2)
        # the chains' joints: [v + w x p1; Jl w] for twists [w; v] at the world origin
        d = np.einsum("nmcij,mcj->nmci", P.R[:, t["joints"]], t["axes"])
        w = np.where(t["revolute"][None, :, :, None], d, 0.0)
        v = np.where(t["revolute"][None, :, :, None], cross(P.p[:, t["joints"]], d), d)
        JB = np.concatenate((v + cross(w, p1[:, :, None, :]), np.einsum("nmij,nmcj->nmci", Jl, w)), axis=3)
        JB = JB.transpose(0, 1, 3, 2).reshape(N, -1)  # (closure, row, joint)
        blocks = {}
        for side, sign in (("start", 1.0), ("end", -1.0)):  # a body the chain starts or ends on: [v_b; w_b]
            sel, bodies = t[side]
            if not len(sel):
                continue
            point = (p1 if side == "start" else p2)[:, sel]
            full = np.zeros((N, len(sel), 6, 6))
            full[:, :, :3, :3] = np.eye(3)
            full[:, :, :3, 3:] = -skew(point - state.pb[:, bodies])  # v_b + w_b x (point - p_b)
            full[:, :, 3:, 3:] = Jl[:, sel] if side == "start" else Jl[:, sel] @ Rrel[:, sel]
            blocks[side] = sign * full.reshape(N, -1)
        return self._scatter(N, JB, blocks)

    def _scatter(self, N: int, JB: np.ndarray, blocks: dict) -> list[np.ndarray]:
        """The joint columns JB (N x (closure, row, joint)) and the body blocks in each group's matrix."""
        t = self._tables
        jacobians = []
        for (_, rows_g, cols_g), scatter in zip(self.groups, t["scatter"]):
            A = np.zeros((N, len(rows_g) * len(cols_g)))
            A[:, scatter["joints"][0]] = JB[:, scatter["joints"][1]]
            for side in ("start", "end"):
                if side in blocks and len(scatter[side][0]):
                    A[:, scatter[side][0]] += blocks[side][:, scatter[side][1]]
            jacobians.append(A.reshape(N, len(rows_g), len(cols_g)))
        return jacobians

    def _all_ends(self, P: Placements, targets: dict):
        """(R1, p1, R2, p2) of every closure (N x m x ...): its chain's tip frame and what it meets."""
        t = self._tables
        Rt = P.R[:, t["tip"][0]]
        R1 = Rt @ t["tip"][1]
        p1 = P.p[:, t["tip"][0]] + np.einsum("nmij,mj->nmi", Rt, t["tip"][2])
        Ro = P.R[:, t["to"][0]]
        R2 = Ro @ t["to"][1]
        p2 = P.p[:, t["to"][0]] + np.einsum("nmij,mj->nmi", Ro, t["to"][2])
        for i, ee in t["targets"]:
            R2[:, i], p2[:, i] = targets[ee]
        return R1, p1, R2, p2

    def _make_closure_tables(self) -> None:
        """Index tables for :meth:`residual_and_jacobian`: every closure's frames, its chain's joints
        (padded to the longest chain), and where each Jacobian entry goes in its group's matrix."""
        m = len(self.closures)
        C = max([len(c.joints) for c in self.mech.chains] + [1])
        joints = np.zeros((m, C), dtype=int)
        axes = np.zeros((m, C, 3))
        revolute = np.ones((m, C), dtype=bool)
        for i, cl in enumerate(self.closures):
            ids, ax, rev = self._chain_axes[cl.chain]
            joints[i, :len(ids)], axes[i, :len(ids)], revolute[i, :len(ids)] = ids, ax, rev

        def frames(get):
            fs = [get(cl) for cl in self.closures]
            return (np.array([f.joint if f else 0 for f in fs], dtype=int),
                    np.array([f.R if f else np.eye(3) for f in fs]), np.array([f.p if f else np.zeros(3) for f in fs]))

        self._target_names = tuple(dict.fromkeys(cl.ee for cl in self.closures if cl.to is None))
        self._target_of = np.array([self._target_names.index(cl.ee) if cl.to is None else -1 for cl in self.closures],
                                   dtype=np.int64)
        t = {"tip": frames(lambda cl: cl.tip), "to": frames(lambda cl: cl.to),
             "targets": [(i, cl.ee) for i, cl in enumerate(self.closures) if cl.to is None],
             "joints": joints, "axes": axes, "revolute": revolute}
        for side in ("start", "end"):
            sel = [i for i, cl in enumerate(self.closures) if getattr(cl, side + "_body") is not None]
            t[side] = (np.array(sel, dtype=int), np.array([getattr(self.closures[i], side + "_body") for i in sel],
                                                          dtype=int))
        residual = []
        for i, cl in enumerate(self.closures):
            residual += [6 * i + k for k in cl.rows]
        t["residual"] = np.array(residual, dtype=int)
        scatters = []
        for members, rows_g, cols_g in self.groups:
            local = {c: k for k, c in enumerate(cols_g)}
            U = len(cols_g)
            sc = {"joints": ([], []), "start": ([], []), "end": ([], [])}
            at = 0
            for i in members:
                cl = self.closures[i]
                cols = [local[c] for c in self.chain_columns[cl.chain]]
                for k, row in enumerate(cl.rows):
                    for c, col in enumerate(cols):
                        sc["joints"][0].append((at + k) * U + col)
                        sc["joints"][1].append((i * 6 + row) * C + c)
                    for side in ("start", "end"):
                        b = getattr(cl, side + "_body")
                        if b is None:
                            continue
                        pos = list(t[side][0]).index(i)
                        for bc, col in enumerate(self.body_columns):
                            sc[side][0].append((at + k) * U + local[self.body_offset[b]] + bc)
                            sc[side][1].append((pos * 6 + row) * 6 + col)
                at += len(cl.rows)
            scatters.append({k: (np.array(a, dtype=int), np.array(b, dtype=int)) for k, (a, b) in sc.items()})
        t["scatter"] = scatters
        self._tables = t

    def step(self, state: State, dx: np.ndarray) -> State:
        """The configurations moved by the unknowns' increments dx (N x U)."""
        nc = len(self.coordinates)
        qj = state.qj + dx[:, :nc]
        Rb, pb = state.Rb.copy(), state.pb.copy()
        for b, o in self.body_offset.items():
            v = np.zeros((len(dx), 6))
            v[:, list(self.body_columns)] = dx[:, o:o + len(self.body_columns)]
            pb[:, b] = pb[:, b] + v[:, :3]
            Rb[:, b] = exp3(v[:, 3:]) @ Rb[:, b]
        return State(qj, Rb, pb)

    # ------------------------------------------------------------------ conversions

    def state_of(self, cfg: Configuration) -> State:
        """The batched state (N = 1) of an assembled configuration."""
        model = self.mech.model
        data = model.createData()
        pin.forwardKinematics(model, data, cfg.q)
        qj = np.array([[cfg.q[j.idx_q] for j in self.coordinates]])
        Rb = np.array([[data.oMi[b.joint_id].rotation for b in self.bodies]]).reshape(1, -1, 3, 3)
        pb = np.array([[data.oMi[b.joint_id].translation for b in self.bodies]]).reshape(1, -1, 3)
        return State(qj, Rb, pb)

    def q(self, state: State) -> np.ndarray:
        """Pinocchio configuration vectors (N x nq) of the states: chain joints, bodies as XYZQUAT."""
        model = self.mech.model
        q = np.tile(self.neutral, (len(state), 1))
        q[:, [j.idx_q for j in self.coordinates]] = state.qj
        for k, b in enumerate(self.bodies):
            s = model.idx_qs[b.joint_id]
            q[:, s:s + 3] = state.pb[:, k]
            q[:, s + 3:s + 7] = quaternions(state.Rb[:, k])
        return q
