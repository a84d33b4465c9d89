"""MuJoCo-side angle task coordinates (pkm_dyn/mujoco_model/task.py): values, rates and
accelerations against finite differences, on pure rotation paths and along tree paths of the
MuJoCo models of the two descriptions with angle task coordinates; the singularity refusals;
the periodic wrap of Newton's task residual. The three-way force agreement on those
descriptions is in test_three_engines.py."""
from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pkm_dyn.description import load_description  # noqa: E402
from pkm_dyn.description.model import EULER_SEQUENCES, TaskCoordinate  # noqa: E402
from pkm_dyn.errors import SingularityError  # noqa: E402
from pkm_dyn.mujoco_model import build_mujoco_model  # noqa: E402
from pkm_dyn.mujoco_model.kinematics import NEWTON_TOLERANCE, MujocoKinematicsWorkspace  # noqa: E402
from pkm_dyn.mujoco_model.solver import home_qpos  # noqa: E402
from pkm_dyn.mujoco_model.task import (  # noqa: E402
    MujocoTaskRows, euler_angles, euler_derivatives, euler_rate_map, rotation_derivatives, so3_log, wrap_angle)

from .conftest import REPO  # noqa: E402

ANGLE_SPECS = ["urdf/spherical_3rrr/spherical_3rrr.yaml", "urdf/stewart/stewart_pose.yaml"]
#: finite-difference step [s]: central differences err by ~h^2/6 x third derivative (~1e-7 for
#: unit-scale motions) and by round-off ~1e-16/h^2 = 1e-10 in the second difference
H = 1e-3
#: tolerance on rate and acceleration differences [rad/s, rad/s^2]: a hundred times the
#: finite-difference error above, far below the O(1) change a wrong sign or term makes
FD_TOL = 1e-5


def _exp(u: np.ndarray) -> np.ndarray:
    """Rodrigues' formula (the test's own SO(3) exponential)."""
    theta = float(np.linalg.norm(u))
    U = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    if theta < 1e-12:
        return np.eye(3) + U
    return np.eye(3) + np.sin(theta) / theta * U + (1.0 - np.cos(theta)) / theta**2 * (U @ U)


def _path(R0: np.ndarray, w: np.ndarray, c: np.ndarray):
    """R(t) = exp([w t + c t^2/2]) R0: angular velocity w and acceleration c (K) at t = 0."""
    return lambda t: _exp(w * t + 0.5 * c * t * t) @ R0


def _fd(values) -> tuple[np.ndarray, np.ndarray]:
    """Central first and second differences of values at -H, 0, +H (angle differences wrapped)."""
    m, z, p = values
    return wrap_angle(p - m) / (2 * H), (wrap_angle(p - z) - wrap_angle(z - m)) / H**2


RNG = np.random.default_rng(7)
#: orientations: near the identity (the series branch), a general one, one at 2.9 rad
STARTS = [_exp(np.array([1e-3, -2e-3, 5e-4])), _exp(np.array([0.4, -0.7, 0.9])), _exp(2.9 * np.array([0.6, 0.0, 0.8]))]


@pytest.mark.parametrize("start", range(len(STARTS)))
def test_rotation_vector_rates_and_accelerations_against_finite_differences(start: int) -> None:
    R = _path(STARTS[start], np.array([0.3, -0.5, 0.8]), np.array([-0.6, 0.2, 0.4]))
    phi, phid, phidd = rotation_derivatives(R(0.0), np.array([0.3, -0.5, 0.8]), np.array([-0.6, 0.2, 0.4]))
    assert np.allclose(_exp(phi), R(0.0), atol=1e-14)  # the log inverts the exponential
    samples = [so3_log(R(t)) for t in (-H, 0.0, H)]
    rate = (samples[2] - samples[0]) / (2 * H)
    acc = (samples[2] - 2 * samples[1] + samples[0]) / H**2
    assert np.max(np.abs(phid - rate)) < FD_TOL
    assert np.max(np.abs(phidd - acc)) < FD_TOL


@pytest.mark.parametrize("sequence", EULER_SEQUENCES)
def test_euler_angles_rates_and_accelerations_against_finite_differences(sequence: str) -> None:
    w, c = np.array([0.7, 0.4, -0.5]), np.array([0.3, -0.8, 0.6])
    R = _path(_exp(np.array([0.3, 0.5, -0.4])), w, c)
    a, ad, add = euler_derivatives(R(0.0), sequence, w, c)
    axes = ["XYZ".index(s) for s in sequence]
    rebuilt = _exp(np.eye(3)[axes[0]] * a[0]) @ _exp(np.eye(3)[axes[1]] * a[1]) @ _exp(np.eye(3)[axes[2]] * a[2])
    assert np.allclose(rebuilt, R(0.0), atol=1e-14)  # the angles are those of the intrinsic sequence
    assert np.allclose(euler_rate_map(a, sequence) @ ad, w, atol=1e-14)
    rate, acc = _fd(np.array([euler_angles(R(t), sequence) for t in (-H, 0.0, H)]))
    assert np.max(np.abs(ad - rate)) < FD_TOL
    assert np.max(np.abs(add - acc)) < FD_TOL


@pytest.fixture(scope="module", params=ANGLE_SPECS)
def workspace(request: pytest.FixtureRequest) -> MujocoKinematicsWorkspace:
    return MujocoKinematicsWorkspace(build_mujoco_model(load_description(REPO / request.param)))


def test_task_rows_along_a_tree_path_against_finite_differences(workspace: MujocoKinematicsWorkspace) -> None:
    """q(t) = q0 + v t + a t^2/2 in MuJoCo's tree coordinates: the task values' differences give
    the rates K_t v and accelerations K_t a + (Jdot_t v) that the kinematics use (MuJoCo's
    site_xmat, mj_jacSite, mj_jacDot)."""
    kin, m = workspace, workspace.m
    q0 = home_qpos(kin.mm, kin)
    v, a = 0.5 * RNG.standard_normal(kin.nv), 0.5 * RNG.standard_normal(kin.nv)

    def values(t: float) -> np.ndarray:
        kin.set_state(q0 + v * t + 0.5 * a * t * t)
        return kin.task_values()

    samples = np.array([values(t) for t in (-H, 0.0, H)])
    periodic = kin.task.periodic
    rate = np.where(periodic, wrap_angle(samples[2] - samples[0]), samples[2] - samples[0]) / (2 * H)
    acc = np.where(periodic, wrap_angle(samples[2] - samples[1]) - wrap_angle(samples[1] - samples[0]),
                   samples[2] - 2 * samples[1] + samples[0]) / H**2
    kin.set_state(q0, v)
    K_t = kin.fill_K()[m:].copy()
    drift = kin.drift()[m:]
    assert np.max(np.abs(K_t @ v - rate)) < FD_TOL
    assert np.max(np.abs(K_t @ a + drift - acc)) < FD_TOL
    # the rates from MuJoCo's recursive site velocities (mj_objectVelocity) are the Jacobian rows'
    rotations, res6 = kin.task_rotations(), np.zeros(6)
    for row, site in enumerate(kin.mm.task_sites):
        mujoco.mj_objectVelocity(kin.model, kin.data, mujoco.mjtObj.mjOBJ_SITE, site, res6, 0)
        # round-off of two unit-scale evaluations
        assert abs(kin.task.rate(row, rotations[row], res6[3:], res6[:3]) - K_t[row] @ v) < 1e-12


def test_newton_wraps_periodic_task_residuals() -> None:
    """A target 2 pi away on the outer Euler angles is the same pose: Newton stays at home."""
    kin = MujocoKinematicsWorkspace(build_mujoco_model(load_description(REPO / ANGLE_SPECS[0])))
    q0 = home_qpos(kin.mm, kin)
    kin.set_state(q0)
    x0 = kin.task_values()
    assert list(kin.task.periodic) == [True, False, True]
    q, _, residual = kin.newton(q0, x0 + 2 * np.pi * np.array([1.0, 0.0, -1.0]))
    assert residual < NEWTON_TOLERANCE and np.max(np.abs(q - q0)) < 1e-12


def test_singular_orientations_are_refused() -> None:
    """The thresholds of the description's docs: |cos a1| < 1e-2 (Tait-Bryan), |sin a1| < 1e-2
    (proper Euler), |phi| > 3.0 rad."""
    rows = MujocoTaskRows([TaskCoordinate("pitch", "A", np.zeros(3), "euler", "ZYX", 1),
                           TaskCoordinate("nut", "A", np.zeros(3), "euler", "ZXZ", 2),
                           TaskCoordinate("rx", "A", np.array([1.0, 0.0, 0.0]), "rotation")])
    fine = np.array([_exp(np.array([0.0, 0.3, 0.0]))] * 3)
    fine[1] = _exp(np.array([0.3, 0.0, 0.0]))
    rows.check_pose(fine, 0, 0.0)
    for k, R, what in ((0, _exp(np.array([0.0, np.pi / 2 - 5e-3, 0.0])), "gimbal lock"),
                       (1, _exp(np.array([5e-3, 0.0, 0.0])), "gimbal lock"),
                       (2, _exp(np.array([3.05, 0.0, 0.0])), "jump at pi")):
        poses = fine.copy()
        poses[k] = R
        with pytest.raises(SingularityError, match=what):
            rows.check_pose(poses, 4, 0.1)
    # just inside the margins: accepted
    inside = fine.copy()
    inside[0], inside[1], inside[2] = (_exp(np.array([0.0, np.pi / 2 - 2e-2, 0.0])), _exp(np.array([2e-2, 0.0, 0.0])),
                                       _exp(np.array([2.95, 0.0, 0.0])))
    rows.check_pose(inside, 0, 0.0)
