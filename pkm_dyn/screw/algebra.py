r"""Screw algebra in the conventions of ``docs/method.md`` (pure numpy).

* A twist is ``$ = (v; w)``: ``v`` the velocity of the material point coinciding with the
  reference point, ``w`` the angular velocity. A wrench is ``(f; m)``: force, then moment about
  the same point. Power is the plain dot product ``wrench . twist`` (the reciprocal product).
* ``Ad`` of a frame change with rotation ``R`` and offset ``r`` is ``[[R, [r x] R], [0, R]]``
  on twists; wrenches transform with ``Ad^-T``.
* ``ad(v; w) = [[w x, v x], [0, w x]]``; the Lie bracket is ``[$k, $l] = ad($k) $l``.

Every function accepts stacks: arrays with any leading batch shape ``(..., 6)``,
``(..., 3, 3)`` and so on, so that one call serves all samples of a trajectory.
"""
from __future__ import annotations

import numpy as np

#: A unit wrench whose force part is smaller than this fraction of its moment part [1/m] is
#: treated as a pure couple when it is normalised: a force line 1e9 m away from the reference
#: point is a couple to double precision on any machine of metre size.
COUPLE_RATIO = 1e-9


def skew(vector: np.ndarray) -> np.ndarray:
    """``[u x]``, the 3x3 cross-product matrix of ``u``; shape (..., 3) -> (..., 3, 3)."""
    u = np.asarray(vector, dtype=float)
    out = np.zeros(u.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -u[..., 2], u[..., 1]
    out[..., 1, 0], out[..., 1, 2] = u[..., 2], -u[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -u[..., 1], u[..., 0]
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of (..., 3) arrays (broadcast), by components: ``np.cross`` without its axis
    moves, for the small batched vectors of this solver."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def rows_times(rows: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``x^T M`` of each row ``x`` (..., k, 3) by the 3x3 matrix ``M`` (..., 3, 3) of the same
    stack (``rows @ matrix``), component by component: ``x_0 M[0, c] + x_1 M[1, c] + x_2 M[2, c]``
    for each row and column, each term an array over the whole stack. For stacks of many tiny
    matrices numpy's ``matmul`` (and broadcasting over the length-3 axes) costs several times this."""
    x = np.asarray(rows, dtype=float)
    M = np.asarray(matrix, dtype=float)
    out = np.empty(np.broadcast_shapes(x.shape[:-2], M.shape[:-2]) + x.shape[-2:])
    for i in range(x.shape[-2]):
        x0, x1, x2 = x[..., i, 0], x[..., i, 1], x[..., i, 2]
        for c in range(3):
            o = out[..., i, c]
            np.multiply(x0, M[..., 0, c], out=o)
            o += x1 * M[..., 1, c]
            o += x2 * M[..., 2, c]
    return out


def revolute_twist(axis: np.ndarray, point: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Unit twist of a revolute joint with unit ``axis`` s through ``point`` r, referred to
    ``reference`` A: ``((r - A) x s; s)``. All in the same axes [m]; shapes (..., 3) -> (..., 6)."""
    s = np.asarray(axis, dtype=float)
    lever = np.asarray(point, dtype=float) - np.asarray(reference, dtype=float)
    lever, s = np.broadcast_arrays(lever, s)
    return np.concatenate([cross(lever, s), s], axis=-1)


def prismatic_twist(axis: np.ndarray) -> np.ndarray:
    """Unit twist of a prismatic joint along unit ``axis``: ``(s; 0)``; (..., 3) -> (..., 6)."""
    s = np.asarray(axis, dtype=float)
    return np.concatenate([s, np.zeros_like(s)], axis=-1)


def unit_force(direction: np.ndarray, point: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Unit force along unit ``direction`` u through ``point`` r, moment about ``reference`` A:
    ``(u; (r - A) x u)`` [N per N, m]; (..., 3) -> (..., 6)."""
    u = np.asarray(direction, dtype=float)
    lever = np.asarray(point, dtype=float) - np.asarray(reference, dtype=float)
    lever, u = np.broadcast_arrays(lever, u)
    return np.concatenate([u, cross(lever, u)], axis=-1)


def unit_couple(direction: np.ndarray) -> np.ndarray:
    """Unit couple about unit ``direction`` c: ``(0; c)``; (..., 3) -> (..., 6)."""
    c = np.asarray(direction, dtype=float)
    return np.concatenate([np.zeros_like(c), c], axis=-1)


def normalize_wrench(wrench: np.ndarray) -> np.ndarray:
    """Scale wrenches to unit: ``|f| = 1`` for a force, ``|m| = 1`` for a pure couple
    (``|f| <= COUPLE_RATIO |m|``); (..., 6) -> (..., 6). The sign is kept."""
    w = np.asarray(wrench, dtype=float)
    force = np.linalg.norm(w[..., :3], axis=-1)
    moment = np.linalg.norm(w[..., 3:], axis=-1)
    scale = np.where(force > COUPLE_RATIO * moment, force, moment)
    if np.any(scale == 0.0):
        raise ValueError("cannot normalise a zero wrench")
    return w / scale[..., None]


def reciprocal_product(wrench: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """``wrench . twist`` (power of a wrench on a twist, both at the same point and axes) [W per
    unit intensities]; (..., 6), (..., 6) -> (...)."""
    return np.einsum("...i,...i->...", wrench, twist)


def adjoint(rotation: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``Ad = [[R, [r x] R], [0, R]]`` (docs/method.md): maps twists in frame b to frame a when
    ``R = R_ab`` and ``r`` is the origin of b in a [m]; (..., 3, 3), (..., 3) -> (..., 6, 6)."""
    R = np.asarray(rotation, dtype=float)
    r = np.asarray(offset, dtype=float)
    batch = np.broadcast_shapes(R.shape[:-2], r.shape[:-1])
    out = np.zeros(batch + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    out[..., :3, 3:] = skew(r) @ R
    return out


def adjoint_inverse(rotation: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``Ad^-1`` of :func:`adjoint` ``(R, r)``: ``Ad(R^T, -R^T r)``; shapes as in :func:`adjoint`."""
    R = np.asarray(rotation, dtype=float)
    Rt = np.swapaxes(R, -1, -2)
    return adjoint(Rt, -np.einsum("...ij,...j->...i", Rt, offset))


def coadjoint(rotation: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``Ad^-T`` of :func:`adjoint` ``(R, r)``: maps wrenches in frame b to frame a,
    ``[[R, 0], [[r x] R, R]]``; shapes as in :func:`adjoint`."""
    return np.swapaxes(adjoint_inverse(rotation, offset), -1, -2)


def ad(twist: np.ndarray) -> np.ndarray:
    """``ad(v; w) = [[w x, v x], [0, w x]]``; (..., 6) -> (..., 6, 6)."""
    t = np.asarray(twist, dtype=float)
    out = np.zeros(t.shape[:-1] + (6, 6))
    wx = skew(t[..., 3:])
    out[..., :3, :3] = wx
    out[..., 3:, 3:] = wx
    out[..., :3, 3:] = skew(t[..., :3])
    return out


def lie_bracket(twist_k: np.ndarray, twist_l: np.ndarray) -> np.ndarray:
    """``[$k, $l] = ad($k) $l = (w_k x v_l + v_k x w_l; w_k x w_l)``; (..., 6) x2 -> (..., 6)."""
    a = np.asarray(twist_k, dtype=float)
    b = np.asarray(twist_l, dtype=float)
    v = cross(a[..., 3:], b[..., :3]) + cross(a[..., :3], b[..., 3:])
    return np.concatenate([v, cross(a[..., 3:], b[..., 3:])], axis=-1)


def ad_transpose_apply(twist: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """``ad(t)^T h`` without forming ``ad``: ``(-w x f; -v x f - w x m)`` for ``t = (v; w)``,
    ``h = (f; m)``; (..., 6) x2 -> (..., 6)."""
    t = np.asarray(twist, dtype=float)
    h = np.asarray(wrench, dtype=float)
    f = -cross(t[..., 3:], h[..., :3])
    m = -cross(t[..., :3], h[..., :3]) - cross(t[..., 3:], h[..., 3:])
    return np.concatenate([f, m], axis=-1)


def spatial_inertia(mass_kg: float, com_m: np.ndarray, inertia_com_kg_m2: np.ndarray) -> np.ndarray:
    r"""``M^L = Ad^-T M^C Ad^-1`` (Eq. 6) of a body whose centre of mass sits at ``com_m`` in the
    body frame L and whose inertia about the centre of mass, in L's axes, is
    ``inertia_com_kg_m2``; ``M^C = diag(m I3, I^C)``. Returns the 6x6 matrix mapping a twist in
    L to the momentum wrench in L: ``[[m I, -m [c x]], [m [c x], I^C - m [c x]^2]]``."""
    c = skew(np.asarray(com_m, dtype=float))
    out = np.zeros((6, 6))
    out[:3, :3] = mass_kg * np.eye(3)
    out[:3, 3:] = -mass_kg * c
    out[3:, :3] = mass_kg * c
    out[3:, 3:] = np.asarray(inertia_com_kg_m2, dtype=float) - mass_kg * (c @ c)
    return out
