r"""Each tree joint's frame and wrench along N samples, read from Pinocchio's ``data`` after the
position analysis' last ``computeJointJacobians`` and one ``rnea`` per sample.

Per sample, on the tree model: ``computeJointJacobians(q)`` (at the solution, by the position
analysis) gives every joint's placement
``data.oMi`` (rotation ``R_i`` and origin ``p_i`` [m] in K) and the world Jacobian ``data.J``
(each tree coordinate's unit twist ``S_i`` at the origin O of K); ``rnea(q, v, a)`` (no external
force) gives ``tau`` [N, N m] and ``data.f[i]``: the spatial force [N, N m] that joint i's parent
applies on the subtree it carries, about joint i's origin in joint i's (child link) frame.

They are read through numpy views of ``data``'s own arrays, made once (``data.f[i].vector``,
``data.oMi[i].rotation`` ...: Pinocchio writes these in place), and copied into (N, ...) arrays;
the views are checked against a fresh read at the first two samples and the last, and a
binding that returned copies instead would be caught there (the pass then reads afresh).

Closure forces and a process wrench enter afterwards, linearly (:mod:`.dynamics`): a world
wrench w on body b adds ``-w`` to the wrench of every joint that carries b and ``-S_i . w`` to
its generalized force, exactly what ``rnea(q, v, a, fext)`` does with them in ``fext``.
"""
from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import ClosedLoopModel


@dataclass(frozen=True, eq=False)
class TreeLoads:
    """What the tree model gives along N samples.

    Attributes:
        rotation: each joint's frame rotation in K (N, njoints, 3, 3) (the universe: identity).
        origin: each joint's origin in K (N, njoints, 3) [m].
        twist: the tree coordinates' unit twists at O in K (N, 6, nv) [m/s, rad/s per unit]
            (the world Jacobian ``data.J``).
        tau: ``rnea(q, v, a)`` of the tree (N, nv) [N, N m] (no external force).
        wrench_local: each joint's ``data.f`` (N, njoints, 6) [N, N m] (no external force; the
            universe's is zero).
    """

    rotation: np.ndarray
    origin: np.ndarray
    twist: np.ndarray
    tau: np.ndarray
    wrench_local: np.ndarray


def _flat(array: np.ndarray) -> np.ndarray:
    """The entries of a (column-major) Eigen matrix as one row: a view when ``array`` is one
    (the transpose of a Fortran-ordered matrix is C-ordered), its entries column by column."""
    return array.T.reshape(-1)


def _address(array: np.ndarray) -> int:
    return int(array.__array_interface__["data"][0])


def _block(items: list[np.ndarray], width: int) -> np.ndarray | None:
    """One (len(items), width) view over ``items`` when they lie back to back in memory, each
    ``width`` doubles from the previous one (the elements of a ``std::vector`` of fixed-size
    Eigen objects, as in ``data.oMi`` and ``data.f``), else None."""
    first = _address(items[0])
    if any(_address(item) != first + 8 * width * k for k, item in enumerate(items)):
        return None
    memory = (ctypes.c_double * (width * len(items))).from_address(first)
    return np.ctypeslib.as_array(memory).reshape(len(items), width)


class _Views:
    """Views of a ``pin.Data``'s arrays, read into one row per sample (``read``), with the same
    entries read afresh (``fresh``) to check them against.

    ``placements``: ``data.J`` column by column, then per joint 1 .. njoints - 1 its rotation
    column by column and its origin (12 entries); ``wrenches``: per joint its ``data.f`` (6).
    Where Pinocchio keeps them back to back (a ``std::vector``), one view covers them all.
    ``closure rates`` (``data``: the closures' constraint datas, ``njoints`` unused): every
    closure's ``constraint_velocity_error``, then every closure's ``constraint_acceleration_error``;
    ``closure positions`` (the same ``data``): every closure's ``constraint_position_error``.
    """

    def __init__(self, data, njoints: int, what: str) -> None:
        self.data, self.njoints, self.what = data, njoints, what
        joints = range(1, njoints)
        if what in ("closure rates", "closure positions"):
            self.views = self._closure_vectors()
        elif what == "placements":
            # an SE3 is its rotation (column-major) then its translation: 12 doubles
            block = _block([data.oMi[j].rotation for j in joints], 12)
            if block is not None and any(_address(data.oMi[j].translation) != _address(block[j - 1]) + 72 for j in joints):
                block = None
            self.views = [_flat(data.J)] + ([block] if block is not None else
                                            [part for j in joints for part in (_flat(data.oMi[j].rotation),
                                                                               data.oMi[j].translation)])
        else:
            block = _block([data.f[j].vector for j in joints], 6)
            self.views = [block] if block is not None else [data.f[j].vector for j in joints]
        self.flat = [view.reshape(-1) for view in self.views]
        self.read = self._from_views
        self.live = True  # read() reads the views (False: afresh)
        self.checks = 0

    def _closure_vectors(self) -> list[np.ndarray]:
        if self.what == "closure positions":
            return [cd.constraint_position_error for cd in self.data]
        return [cd.constraint_velocity_error for cd in self.data] + [cd.constraint_acceleration_error for cd in self.data]

    def fresh(self) -> np.ndarray:
        data, joints = self.data, range(1, self.njoints)
        if self.what in ("closure rates", "closure positions"):
            return np.concatenate(self._closure_vectors())
        if self.what == "placements":
            return np.concatenate([_flat(data.J)] + [part for j in joints
                                                     for part in (_flat(data.oMi[j].rotation), data.oMi[j].translation)])
        return np.concatenate([data.f[j].vector for j in joints])

    def _from_views(self) -> np.ndarray:
        return np.concatenate(self.flat)

    def into(self, out: np.ndarray) -> None:
        """:meth:`read` into ``out`` (a 1-D array of the row's length), without a new array."""
        if self.live:
            np.concatenate(self.flat, out=out)
        else:
            out[...] = self.fresh()

    def check(self) -> None:
        """Compare the views with a fresh read (twice at the start of a pass, once at its end): a
        binding that returned copies, or another memory layout, is caught at the first check and
        read afresh from then on; views that stopped following ``data`` later are an error."""
        agree = np.array_equal(self.read(), self.fresh(), equal_nan=True)  # overflowed loads are NaN
        self.checks += 1
        if not agree and self.checks <= 2:
            self.read, self.live = self.fresh, False
        elif not agree:
            raise RuntimeError(f"pinocchio_model: the views of Pinocchio's {self.what} stopped following it")


def data_views(data, njoints: int, what: str) -> _Views:
    """Checked views of Pinocchio arrays (see :class:`_Views`): ``read()`` one row, ``check()``
    at the first two uses and the last."""
    return _Views(data, njoints, what)


class JointPlacements:
    """Each joint's placement and the world Jacobian along N samples, recorded from a ``pin.Data``
    right after ``computeJointJacobians`` at each sample's q (:meth:`record`; the arrays are
    complete after :meth:`finish`)."""

    def __init__(self, data: pin.Data, njoints: int, n: int, nv: int) -> None:
        self._views = _Views(data, njoints, "placements")
        self._moving, self._nv = njoints - 1, nv
        self._rows = np.empty((n, 6 * nv + 12 * (njoints - 1)))
        self.rotation = np.zeros((n, njoints, 3, 3))
        self.rotation[:, 0] = np.eye(3)
        self.origin, self.twist = np.zeros((n, njoints, 3)), np.empty((n, 6, nv))

    def record(self, k: int) -> None:
        if k < 2:
            self._views.check()
        self._views.into(self._rows[k])

    def finish(self, count: int) -> None:
        """After the last sample recorded (``count`` of them): the rows into the arrays."""
        if count > 1:
            self._views.check()
        rows, moving, nv = self._rows[:count], self._moving, self._nv
        self.twist[:count] = rows[:, :6 * nv].reshape(count, nv, 6).transpose(0, 2, 1)
        joints = rows[:, 6 * nv:].reshape(count, moving, 12)
        self.rotation[:count, 1:] = joints[..., :9].reshape(count, moving, 3, 3).transpose(0, 1, 3, 2)
        self.origin[:count, 1:] = joints[..., 9:]


def tree_loads(clm: ClosedLoopModel, q: np.ndarray, v: np.ndarray, a: np.ndarray, placements: JointPlacements, *,
               report: Callable[[float], None]) -> TreeLoads:
    """Per sample (rows of q, v, a): ``rnea`` on the tree model, ``tau`` and the joint wrenches
    kept, with the placements recorded at the same q by the position analysis (the Jacobians
    are not computed twice at one q)."""
    model = clm.model
    data = model.createData()
    n, nv, njoints = q.shape[0], model.nv, model.njoints
    wrench, tau = np.zeros((n, njoints, 6)), np.empty((n, nv))
    views = _Views(data, njoints, "wrenches")
    moving = njoints - 1
    flat = np.empty((n, 6 * moving))  # each sample's moving joints' wrenches, one row
    rnea = pin.rnea
    step = max(1, n // 25)
    for k in range(n):
        tau[k] = rnea(model, data, q[k], v[k], a[k])
        if k < 2:
            views.check()
        views.into(flat[k])
        if (k + 1) % step == 0:
            report((k + 1) / n)
    if n > 1:
        views.check()
    wrench[:, 1:] = flat.reshape(n, moving, 6)
    return TreeLoads(rotation=placements.rotation[:n], origin=placements.origin[:n], twist=placements.twist[:n], tau=tau,
                     wrench_local=wrench)


def frame_placements(model: pin.Model, loads: TreeLoads, frame_ids: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (N, frames, 3, 3) and origins (N, frames, 3) [m] in K of Pinocchio frames, from
    their parent joints' placements and their fixed placements in them (``oMf = oMi * iMf``)."""
    if not frame_ids:
        n = loads.rotation.shape[0]
        return np.zeros((n, 0, 3, 3)), np.zeros((n, 0, 3))
    parents = np.array([int(model.frames[fid].parentJoint) for fid in frame_ids])
    R_fixed = np.array([model.frames[fid].placement.rotation for fid in frame_ids])
    p_fixed = np.array([model.frames[fid].placement.translation for fid in frame_ids])
    R_joint, p_joint = loads.rotation[:, parents], loads.origin[:, parents]
    return R_joint @ R_fixed, np.einsum("nkij,kj->nki", R_joint, p_fixed) + p_joint


__all__ = ["JointPlacements", "TreeLoads", "tree_loads", "frame_placements", "data_views"]
