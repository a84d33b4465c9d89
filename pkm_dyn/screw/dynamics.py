r"""Dynamics of the screw method (paper Eqs. 6-10, docs/method.md "Dynamics").

For every massive body, in its body frame ``K^L`` (the URDF link frame):

* inertial wrench (Eq. 6) ``-M^L Acc^L + ad(t^L)^T M^L t^L`` with
  ``M^L = Ad^-T diag(m I3, I^C) Ad^-1`` the spatial inertia about the link origin [N, N m];
* gravity wrench (Eq. 7) ``(m R^T g; c x m R^T g)``: the weight ``m g`` at the centre of mass c,
  with ``g`` in K [m/s^2] rotated into the link's axes;
* virtual work (Eqs. 8-10): ``F = -sum_bodies T^T (inertial + gravity)``, each body counted once
  with the partial screws of the limb that owns it; ``F = (F_a; F_c)`` is dual to ``qdot``
  (actuator forces [N or N m], constraint intensities [N or N m]);
* armature (reflected rotor / lead-screw inertia of an actuated joint) adds
  ``armature_k qddot_a,k`` to ``F_a,k``: it is a kinetic energy ``armature qdot_a^2 / 2`` of the
  actuated joint, which no virtual motion of a constraint moves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .algebra import ad_transpose_apply, cross, spatial_inertia
from .chains import Body, ScrewModel


@dataclass(frozen=True)
class PaperAssumptions:
    """The paper's simplifications (Sect. 4), each switchable on its own.

    Attributes:
        neglect_s_joint_bodies: drop the bodies listed in ``Description.s_joint_bodies``.
        neglect_armature: drop the lead-screw / rotor armature of actuated joints.
        diagonal_active_inertia: keep only the diagonal (in link axes) of the inertia about the
            centre of mass of every body owned by an active limb (a limb with an actuated joint).
    """

    neglect_s_joint_bodies: bool = False
    neglect_armature: bool = False
    diagonal_active_inertia: bool = False

    @classmethod
    def none(cls) -> "PaperAssumptions":
        """Keep everything the description gives."""
        return cls()

    @classmethod
    def paper(cls) -> "PaperAssumptions":
        """All three of the paper's simplifications."""
        return cls(neglect_s_joint_bodies=True, neglect_armature=True, diagonal_active_inertia=True)


def dynamic_bodies(model: ScrewModel, assumptions: PaperAssumptions) -> tuple[tuple[Body, ...], np.ndarray]:
    """The bodies kept under ``assumptions`` and their spatial inertias ``M^L`` (B, 6, 6) about
    their link origins in link axes [kg, kg m, kg m^2]."""
    kept, inertias = [], []
    for body in model.bodies:
        if assumptions.neglect_s_joint_bodies and body.s_joint_body:
            continue
        inertia = body.inertia_com_kg_m2
        if assumptions.diagonal_active_inertia and body.active_limb:
            inertia = np.diag(np.diag(inertia))
        kept.append(body)
        inertias.append(spatial_inertia(body.mass_kg, body.com_m, inertia))
    return tuple(kept), np.array(inertias).reshape(-1, 6, 6)


def inertial_wrench(inertia_L: np.ndarray, twist_L: np.ndarray, accelerator_L: np.ndarray) -> np.ndarray:
    """Eq. (6): ``-M^L Acc^L + ad(t^L)^T M^L t^L`` (..., 6) [N, N m] in the body frame, for
    spatial inertias (..., 6, 6) broadcast against the twists and accelerators (..., 6).

    Inertias (B, 6, 6), one per body, against stacked samples (N, B, 6) are applied body by body
    as one (N, 6) x (6, 6) product each (``_per_body``) instead of N B tiny ones."""
    if inertia_L.ndim == 3 and twist_L.ndim == 3 and twist_L.shape[1] == inertia_L.shape[0]:
        momentum, inertial = _per_body(inertia_L, twist_L), _per_body(inertia_L, accelerator_L)
    else:
        momentum = (inertia_L @ twist_L[..., None])[..., 0]
        inertial = (inertia_L @ accelerator_L[..., None])[..., 0]
    return ad_transpose_apply(twist_L, momentum) - inertial


def _per_body(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``M_b v_nb`` (N, B, 6) for matrices (B, 6, 6) and vectors (N, B, 6): a batch of B
    products (N, 6) x (6, 6)^T."""
    return np.swapaxes(np.swapaxes(vectors, 0, 1) @ np.swapaxes(matrices, -1, -2), 0, 1)


def gravity_wrench(body: Body, R_K_L: np.ndarray, gravity_K: np.ndarray) -> np.ndarray:
    """Eq. (7): the weight of ``body`` at its centre of mass, in the link frame (N, 6) [N, N m],
    for link rotations ``R_K_L`` (N, 3, 3) and gravity ``gravity_K`` (3,) [m/s^2]."""
    force_L = body.mass_kg * np.einsum("nji,j->ni", R_K_L, gravity_K)
    return np.concatenate([force_L, np.cross(body.com_m, force_L)], axis=-1)


def gravity_wrenches(masses_kg: np.ndarray, coms_m: np.ndarray, R_K_L: np.ndarray, gravity_K: np.ndarray) -> np.ndarray:
    """Eq. (7) for B bodies at once: (N, B, 6) [N, N m] in each link frame, for masses (B,) [kg],
    centres of mass (B, 3) [m] in the link frames, link rotations ``R_K_L`` (N, B, 3, 3) and
    gravity ``gravity_K`` (3,) [m/s^2]: ``(m R^T g; c x m R^T g)``."""
    force_L = masses_kg[:, None] * (np.swapaxes(R_K_L, -1, -2) @ np.asarray(gravity_K, dtype=float))
    return np.concatenate([force_L, cross(coms_m, force_L)], axis=-1)


def generalized_forces_stacked(partial_screws: np.ndarray, wrenches_L: np.ndarray) -> np.ndarray:
    """Eqs. (9)-(10) for stacked bodies: ``F = -sum_b T_b^T $_w,b`` (N, 6) from the partial
    screws (N, B, 6, 6) and overall wrenches (N, B, 6), both in each body's frame."""
    return -(np.swapaxes(partial_screws, -1, -2) @ wrenches_L[..., None])[..., 0].sum(axis=1)


def generalized_forces(count: int, partial_screws: list[np.ndarray], wrenches_L: list[np.ndarray]) -> np.ndarray:
    """Eqs. (9)-(10): ``F = -sum_b T_b^T $_w,b`` (count, 6) from each body's partial screws
    (count, 6, 6) and overall wrench (count, 6), both in the body frame."""
    total = np.zeros((count, 6))
    for T, wrench in zip(partial_screws, wrenches_L):
        total -= np.einsum("nik,ni->nk", T, wrench)
    return total


__all__ = ["PaperAssumptions", "dynamic_bodies", "inertial_wrench", "gravity_wrench", "gravity_wrenches",
           "generalized_forces", "generalized_forces_stacked"]
