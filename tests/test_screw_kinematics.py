"""Limb kinematics of the screw solver (Eqs. 1-5) on the TriMule, over seeded random
configurations and motions: W^T $t = A qdot with qdot_c = 0, P_i by its definition, twists
against central differences of poses, accelerators against central differences of twists."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.screw import compile_description, solve
from pkm_dyn.screw.algebra import lie_bracket
from pkm_dyn.screw.kinematics import configuration, hessian, hessian_terms, motion_from_task
from pkm_dyn.screw.position import solve_positions
from pkm_dyn.trajectory import CycloidalLissajous, TaskSamples

TRIMULE = Path(__file__).resolve().parent.parent / "urdf" / "trimule"
VARIANTS = ("trimule", "trimule_shared_frame", "trimule_full")
#: central-difference step [s]: truncation error h^2 |d3x/dt3| / 6 stays below ~1e-8 even for the
#: fastest random paths here (jerks up to ~1e3 m/s^3), round-off ~1e-15 / h ~ 1e-10 (positions
#: and rates are exact to round-off); both far below the tolerances used.
H = 1e-5


def random_trajectories(seed: int, count: int) -> list[CycloidalLissajous]:
    """Seeded random 3D cycloidal Lissajous paths of A around the paper's circle centre."""
    rng = np.random.default_rng(seed)
    return [
        CycloidalLissajous(
            center=np.array([0.0, -0.145, 0.75]) + rng.uniform(-0.1, 0.1, 3),
            amplitude=rng.uniform(0.05, 0.3, 3), multiplier=rng.integers(1, 4, 3).astype(float),
            phase_rad=rng.uniform(0.0, 2 * np.pi, 3), duration_s=float(rng.uniform(1.0, 3.0)),
        )
        for _ in range(count)
    ]


def stencil(trajectory: CycloidalLissajous, fractions: np.ndarray) -> TaskSamples:
    """Samples at t - H, t, t + H for every t = fraction * duration (interleaved)."""
    centres = fractions * trajectory.duration_s
    times = (centres[:, None] + np.array([-H, 0.0, H])).ravel()
    return trajectory.evaluate(times)


@pytest.fixture(scope="module", params=VARIANTS)
def variant(request: pytest.FixtureRequest):
    description = load_description(TRIMULE / f"{request.param}.yaml")
    return request.param, description, compile_description(description)


@pytest.fixture(scope="module")
def motions(variant):
    """(trajectory, samples, result) for seeded random trajectories at interior times."""
    name, description, model = variant
    out = []
    for trajectory in random_trajectories(seed=7, count=3):
        fractions = np.random.default_rng(11).uniform(0.1, 0.9, 4)
        samples = stencil(trajectory, np.sort(fractions))
        out.append((samples, solve(description, samples, model=model)))
    return out


def test_W_transpose_twist_is_A_qdot(variant, motions) -> None:
    """W^T $t = A qdot with qdot_c = 0, qdot_a against central differences of the solver's
    actuated joint positions (an independent route: positions only)."""
    _, description, model = variant
    actuated = [model.joint_names.index(name) for name in description.actuated_joints]
    for samples, result in motions:
        config = configuration(model, result.joint_positions, samples.time_s)
        lhs = np.einsum("nij,ni->nj", config.W, result.platform_twist_K)
        q = result.joint_positions[:, actuated].reshape(-1, 3, len(actuated))
        qdot_fd = (q[:, 2] - q[:, 0]) / (2 * H)
        qdot = np.zeros((q.shape[0], 6))
        qdot[:, :len(actuated)] = qdot_fd
        # 1e-6 m/s: central-difference error (~1e-8, see H) with margin; speeds are up to ~3 m/s
        np.testing.assert_allclose(lhs[1::3], config.A_diag[1::3] * qdot, rtol=0.0, atol=1e-6)
        # qdot_c = 0 exactly, up to round-off of a 6x6 solve (~1e-15 of unit-size numbers)
        np.testing.assert_allclose(result.qdot[:, model.dof:], 0.0, atol=1e-12)


def test_A_is_identity_for_the_trimule(variant, motions) -> None:
    """docs/method.md: the TriMule's virtual joints make A = I. Each column of W is row k of J_i^-1
    scaled to a unit wrench with its sign kept, so A_kk = w_k . $_k = 1 / |row k| > 0: the sign
    convention guarantees +1, not just |A_kk| = 1."""
    _, _, model = variant
    samples, result = motions[0]
    config = configuration(model, result.joint_positions, samples.time_s)
    np.testing.assert_allclose(config.A_diag, 1.0, rtol=0.0, atol=1e-12)  # round-off of unit vectors


def test_P_by_its_definition(variant, motions) -> None:
    """thetadot_i = P_i qdot: P_i applied to (qdot_a; 0), qdot_a by central differences of the
    actuated joint positions, gives every limb's joint rates by central differences of poses:
    tree joints from their positions, the cut S joint's three revolutes (K's x, y, z) from the
    relative angular velocity of the platform side to the limb side, virtual joints 0. And each
    unit wrench of W is reciprocal to every other joint of its limb."""
    _, description, model = variant
    actuated = [model.joint_names.index(name) for name in description.actuated_joints]
    closures = {name: (i1, i2) for _, i1, i2, name in model.closures}
    for samples, result in motions:
        config = configuration(model, result.joint_positions, samples.time_s)
        q = result.joint_positions.reshape(-1, 3, len(model.joint_names))
        R = config.link_R.reshape(-1, 3, *config.link_R.shape[1:])
        qdot = np.zeros((q.shape[0], 6))
        qdot[:, :model.dof] = (q[:, 2, actuated] - q[:, 0, actuated]) / (2 * H)
        for li, limb in enumerate(model.limbs):
            expected = np.zeros((q.shape[0], 6))
            for ci, cj in enumerate(limb.joints):
                if cj.kind == "tree":
                    expected[:, ci] = (q[:, 2, cj.tree_index] - q[:, 0, cj.tree_index]) / (2 * H)
            cut = [ci for ci, cj in enumerate(limb.joints) if cj.kind == "cut"]
            if cut:
                i1, i2 = closures[description.limbs[li].closure]
                relative = _rotation_rate(R[:, 0, i2], R[:, 2, i2]) - _rotation_rate(R[:, 0, i1], R[:, 2, i1])
                expected[:, cut] = relative  # the cut joints' axes are K's x, y, z, in order
            rates = np.einsum("nij,nj->ni", config.P[li][1::3], qdot)
            # central-difference error ~1e-8 (see H) with margin; rates up to a few m/s, rad/s
            np.testing.assert_allclose(rates, expected, rtol=0.0, atol=1e-6, err_msg=f"limb {limb.name}")
        for k, (li, ci) in enumerate(model.actuated + model.virtual):
            products = np.einsum("ni,nil->nl", config.W[:, :, k], config.jacobians[li])
            others = [c for c in range(6) if c != ci]
            np.testing.assert_allclose(products[:, others], 0.0, atol=1e-12)  # round-off, unit-size 6x6


def _rotation_rate(R_minus: np.ndarray, R_plus: np.ndarray) -> np.ndarray:
    """Angular velocity in K from rotations at t -/+ H: vee of (R+ - R-) R^T / 2H, R the midpoint."""
    R_mid = 0.5 * (R_minus + R_plus)
    Omega = (R_plus - R_minus) @ np.swapaxes(R_mid, -1, -2) / (2 * H)
    return 0.5 * np.stack([Omega[..., 2, 1] - Omega[..., 1, 2], Omega[..., 0, 2] - Omega[..., 2, 0],
                           Omega[..., 1, 0] - Omega[..., 0, 1]], axis=-1)


def test_twists_against_central_differences_of_poses(variant, motions) -> None:
    _, _, model = variant
    for samples, result in motions:
        R, p = result.body_R_K.reshape(-1, 3, *result.body_R_K.shape[1:]), result.body_p_K.reshape(-1, 3, *result.body_p_K.shape[1:])
        w_K = _rotation_rate(R[:, 0], R[:, 2])
        v_K = (p[:, 2] - p[:, 0]) / (2 * H)
        R_mid = np.swapaxes(R[:, 1], -1, -2)
        expected = np.concatenate([np.einsum("nbij,nbj->nbi", R_mid, v_K), np.einsum("nbij,nbj->nbi", R_mid, w_K)], -1)
        # 1e-6: truncation (~1e-8 of unit-size rates) with margin
        np.testing.assert_allclose(result.body_twists_L[1::3], expected, atol=1e-6)
        # the platform twist at A in K' against the reference frame's motion
        config = configuration(model, result.joint_positions, samples.time_s)
        A_point_K = config.reference_K.reshape(-1, 3, 3)
        Rr = config.link_R[:, model.reference_link].reshape(-1, 3, 3, 3)
        twist = np.concatenate([(A_point_K[:, 2] - A_point_K[:, 0]) / (2 * H), _rotation_rate(Rr[:, 0], Rr[:, 2])],
                               axis=-1)
        np.testing.assert_allclose(result.platform_twist_K[1::3], twist, atol=1e-6)


def test_accelerators_against_central_differences_of_twists(variant, motions) -> None:
    """In a body frame the accelerator is the time derivative of the body twist (docs/method.md);
    the platform's at A is the derivative of its twist about the fixed origin, moved to A."""
    for samples, result in motions:
        t = result.body_twists_L.reshape(-1, 3, *result.body_twists_L.shape[1:])
        # 1e-5: truncation h^2 |d3 twist/dt3| / 6 ~ 1e-7 at most, round-off ~1e-10, plus margin
        np.testing.assert_allclose(result.body_accelerators_L[1::3], (t[:, 2] - t[:, 0]) / (2 * H), atol=1e-5)
        twist = result.platform_twist_K.reshape(-1, 3, 6)
        A_point_K = samples.position.reshape(-1, 3, 3)  # the point A itself is the TriMule's task point
        v_O = twist[..., :3] - np.cross(twist[..., 3:], A_point_K)
        d_v_O = (v_O[:, 2] - v_O[:, 0]) / (2 * H)
        d_w = (twist[:, 2, 3:] - twist[:, 0, 3:]) / (2 * H)
        expected = np.concatenate([d_v_O + np.cross(d_w, A_point_K[:, 1]), d_w], axis=-1)
        np.testing.assert_allclose(result.platform_accelerator_K[1::3], expected, atol=1e-5)


def test_joint_accelerations_against_central_differences_of_rates(motions) -> None:
    for _, result in motions:
        rates = result.joint_velocities.reshape(-1, 3, result.joint_velocities.shape[1])
        np.testing.assert_allclose(result.joint_accelerations[1::3], (rates[:, 2] - rates[:, 0]) / (2 * H), atol=1e-5)
        positions = result.joint_positions.reshape(rates.shape)
        np.testing.assert_allclose(result.joint_velocities[1::3], (positions[:, 2] - positions[:, 0]) / (2 * H), atol=1e-6)


def test_hessian_and_its_velocity_products(variant, motions) -> None:
    """H[:, k, l] = ad($k) $l for k < l and zero otherwise; the cumulative velocity products
    equal thetadot^T H thetadot over the first j joints."""
    _, _, model = variant
    samples, result = motions[0]
    config = configuration(model, result.joint_positions, samples.time_s)
    rng = np.random.default_rng(5)
    for J in config.jacobians:
        H_full = hessian(J)
        for k in range(6):
            for l in range(6):
                expected = lie_bracket(J[:, :, k], J[:, :, l]) if k < l else 0.0
                np.testing.assert_allclose(H_full[:, :, k, l], np.broadcast_to(expected, H_full[:, :, k, l].shape), atol=1e-15)
        rates = rng.normal(size=(samples.count, 6))
        terms = hessian_terms(J, rates)
        for j in range(7):
            direct = np.einsum("nikl,nk,nl->ni", H_full[:, :, :j, :j], rates[:, :j], rates[:, :j])
            np.testing.assert_allclose(terms[:, j], direct, atol=1e-12)


def test_motion_depends_on_positions_only_through_the_configuration(variant) -> None:
    """The batched velocity analysis gives per sample what it gives alone (no cross-talk)."""
    _, description, model = variant
    trajectory = random_trajectories(seed=9, count=1)[0]
    samples = trajectory.evaluate(np.linspace(0.1, 0.9, 5) * trajectory.duration_s)
    q = solve_positions(model, samples)
    config = configuration(model, q, samples.time_s)
    batch = motion_from_task(model, config, samples.velocity, samples.acceleration)
    for k in range(samples.count):
        one = configuration(model, q[k:k + 1], samples.time_s[k:k + 1])
        alone = motion_from_task(model, one, samples.velocity[k:k + 1], samples.acceleration[k:k + 1])
        np.testing.assert_allclose(batch.platform_accelerator_K[k], alone.platform_accelerator_K[0], rtol=1e-13, atol=1e-13)
