"""Screw algebra in the conventions of docs/method.md, on seeded random screws and frames."""
from __future__ import annotations

import numpy as np
import pytest

from pkm_dyn.description.transforms import axis_angle
from pkm_dyn.screw.algebra import (
    ad, ad_transpose_apply, adjoint, adjoint_inverse, coadjoint, lie_bracket, normalize_wrench, prismatic_twist,
    reciprocal_product, revolute_twist, skew, spatial_inertia, unit_couple, unit_force,
)

#: round-off of products of a few unit-size 6x6 matrices
TOL = 1e-13


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(2024)


def _frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    axis = rng.normal(size=3)
    return axis_angle(axis / np.linalg.norm(axis), rng.uniform(-np.pi, np.pi)), rng.normal(size=3)


def test_revolute_twist_is_the_velocity_field_of_a_rotation(rng) -> None:
    """Rotating at unit rate about s through r moves the point at A with s x (A - r)."""
    s = rng.normal(size=3)
    s /= np.linalg.norm(s)
    r, A = rng.normal(size=3), rng.normal(size=3)
    twist = revolute_twist(s, r, A)
    h = 1e-6
    moved = r + axis_angle(s, h) @ (A - r)
    back = r + axis_angle(s, -h) @ (A - r)
    np.testing.assert_allclose(twist[:3], (moved - back) / (2 * h), atol=1e-9)  # O(h^2) truncation
    np.testing.assert_allclose(twist[3:], s, atol=TOL)
    np.testing.assert_allclose(prismatic_twist(s), np.r_[s, 0, 0, 0], atol=TOL)


def test_reciprocity_of_unit_wrenches_and_twists(rng) -> None:
    """A force through a revolute axis, or any couple on a prismatic joint, does no work."""
    s = rng.normal(size=3)
    s /= np.linalg.norm(s)
    r, A = rng.normal(size=3), rng.normal(size=3)
    u = np.cross(s, rng.normal(size=3))
    u /= np.linalg.norm(u)
    assert abs(reciprocal_product(unit_force(u, r + 0.7 * s, A), revolute_twist(s, r, A))) < TOL
    assert abs(reciprocal_product(unit_force(s, r, A), revolute_twist(s, r, A))) < TOL
    assert abs(reciprocal_product(unit_couple(rng.normal(size=3)), prismatic_twist(s))) < TOL
    # a force along the axis does work 1 on a unit prismatic twist along it
    assert reciprocal_product(unit_force(s, r, A), prismatic_twist(s)) == pytest.approx(1.0, abs=TOL)


def test_adjoint_inverse_and_power_invariance(rng) -> None:
    R, r = _frame(rng)
    Ad = adjoint(R, r)
    np.testing.assert_allclose(Ad @ adjoint_inverse(R, r), np.eye(6), atol=TOL)
    np.testing.assert_allclose(coadjoint(R, r), np.linalg.inv(Ad).T, atol=TOL)
    twist, wrench = rng.normal(size=6), rng.normal(size=6)
    assert reciprocal_product(coadjoint(R, r) @ wrench, Ad @ twist) == pytest.approx(wrench @ twist, abs=1e-12)
    # Ad moves a twist's reference point: pure translation (R = I) by r gives v + r x w
    Ad_t = adjoint(np.eye(3), r)
    np.testing.assert_allclose((Ad_t @ twist)[:3], twist[:3] + np.cross(r, twist[3:]), atol=TOL)
    # batched calls give the per-frame results
    Rs, rs = np.stack([R, R.T]), np.stack([r, -r])
    np.testing.assert_allclose(adjoint(Rs, rs)[1], adjoint(R.T, -r), atol=TOL)


def test_ad_and_lie_bracket(rng) -> None:
    x, y, z = rng.normal(size=(3, 6))
    np.testing.assert_allclose(ad(x) @ y, lie_bracket(x, y), atol=TOL)
    np.testing.assert_allclose(lie_bracket(x, y), -lie_bracket(y, x), atol=TOL)
    jacobi = lie_bracket(x, lie_bracket(y, z)) + lie_bracket(y, lie_bracket(z, x)) + lie_bracket(z, lie_bracket(x, y))
    np.testing.assert_allclose(jacobi, 0.0, atol=1e-12)
    R, r = _frame(rng)
    Ad = adjoint(R, r)
    np.testing.assert_allclose(Ad @ lie_bracket(x, y), lie_bracket(Ad @ x, Ad @ y), atol=1e-12)
    np.testing.assert_allclose(ad_transpose_apply(x, z), ad(x).T @ z, atol=TOL)
    # ad is the derivative of Ad along a rotation: d/dh Ad(exp(h w), 0) at h = 0 is ad((0; w))
    w = rng.normal(size=3)
    h = 1e-6
    derivative = (adjoint(axis_angle(w / np.linalg.norm(w), h * np.linalg.norm(w)), np.zeros(3))
                  - adjoint(axis_angle(w / np.linalg.norm(w), -h * np.linalg.norm(w)), np.zeros(3))) / (2 * h)
    np.testing.assert_allclose(derivative, ad(np.r_[0, 0, 0, w]), atol=1e-8)  # O(h^2) truncation
    np.testing.assert_allclose(skew(w) @ x[:3], np.cross(w, x[:3]), atol=TOL)


def test_normalize_wrench() -> None:
    np.testing.assert_allclose(normalize_wrench(np.array([0, 0, 2.0, 1, 2, 3])), [0, 0, 1, 0.5, 1, 1.5])
    np.testing.assert_allclose(normalize_wrench(np.array([0, 0, 0, 0, -3.0, 4])), [0, 0, 0, 0, -0.6, 0.8])
    with pytest.raises(ValueError):
        normalize_wrench(np.zeros(6))


def test_spatial_inertia_gives_kinetic_energy_and_momentum(rng) -> None:
    m, c = 3.2, rng.normal(size=3)
    B = rng.normal(size=(3, 3))
    I_c = B @ B.T + np.eye(3)
    M = spatial_inertia(m, c, I_c)
    np.testing.assert_allclose(M, M.T, atol=TOL)
    twist = rng.normal(size=6)
    v, w = twist[:3], twist[3:]
    v_c = v + np.cross(w, c)
    assert 0.5 * twist @ M @ twist == pytest.approx(0.5 * m * v_c @ v_c + 0.5 * w @ I_c @ w, rel=1e-13)
    # M^L = Ad^-T M^C Ad^-1 with C at c, axes of L (Eq. 6)
    Ad_LC = adjoint(np.eye(3), c)
    M_C = np.diag(np.r_[m, m, m, 0, 0, 0])
    M_C[3:, 3:] = I_c
    np.testing.assert_allclose(M, np.linalg.inv(Ad_LC).T @ M_C @ np.linalg.inv(Ad_LC), atol=1e-12)
