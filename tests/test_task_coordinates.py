"""The task-coordinate kinds (position, rotation, euler) on each solver's side, alone.

Each side's values, rates and accelerations are checked along a smooth rotation path R(t), p(t)
against finite differences of its own values; angular velocities and accelerations come from
finite differences of R(t) (``[omega x] = Rdot R^T``), so nothing here uses either side's
kinematics. Euler angles are also checked against the matrices they were built from, and ZYX
against Pinocchio's own ``rpy`` (a third implementation).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.description.model import EULER_SEQUENCES, PROPER_EULER_SEQUENCES, TaskCoordinate
from pkm_dyn.errors import DescriptionError, SingularityError
from pkm_dyn.pinocchio_model.task import TaskFunctions
from pkm_dyn.screw import task as screw_task

from .conftest import edit

#: Finite-difference step [s] of the fourth-order central differences below: their truncation
#: error ~ h^4 |x^(5..6)| ~ 1e-12 on this path, their round-off ~ eps / h^2 ~ 2e-10 for second
#: derivatives (and the nested difference for omegadot ~ 1e-9).
H = 1e-3
#: Tolerance of rate and acceleration checks [rad/s, rad/s^2]: three decades above the
#: finite-difference error estimate above, many decades below the O(0.1..1) error of a wrong term.
TOL = 1e-6


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def rotation_path(t: float, scale: float = 1.0) -> np.ndarray:
    """A smooth, generic rotation path (no fixed axis), angles of order ``scale`` rad."""
    return (_rodrigues([0.3, -0.5, 0.8], scale * (0.7 * np.sin(1.1 * t) + 0.3))
            @ _rodrigues([1.0, 0.2, -0.1], scale * 0.6 * np.cos(0.8 * t))
            @ _rodrigues([0.1, 1.0, 0.4], scale * 0.5 * np.sin(1.7 * t + 0.4)))


def position_path(t: float) -> np.ndarray:
    return np.array([0.3 * np.sin(t), 0.2 * np.cos(1.3 * t), 0.1 * t * t])


def _d1(fun, t: float):
    return (fun(t - 2 * H) - 8 * fun(t - H) + 8 * fun(t + H) - fun(t + 2 * H)) / (12 * H)


def _d2(fun, t: float):
    return (-fun(t - 2 * H) + 16 * fun(t - H) - 30 * fun(t) + 16 * fun(t + H) - fun(t + 2 * H)) / (12 * H * H)


def omega_of(path, t: float) -> np.ndarray:
    W = _d1(path, t) @ path(t).T
    return 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])


def _coordinates() -> list[TaskCoordinate]:
    out = [TaskCoordinate("p", "f", np.array([0.6, 0.0, 0.8]))]
    for axis in ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.48, -0.6, 0.64]):
        out.append(TaskCoordinate("r", "f", np.array(axis), kind="rotation"))
    for sequence in EULER_SEQUENCES:
        for index in range(3):
            out.append(TaskCoordinate(f"{sequence}{index}", "f", np.zeros(3), kind="euler", sequence=sequence, index=index))
    return out


COORDINATES = _coordinates()
TIMES = (0.0, 0.7, 1.9, 3.1)


def _screw_rows(t: TaskCoordinate) -> screw_task.TaskRows:
    class _D:  # just what compile_tasks reads
        task_coordinates = (t,)

    return screw_task.compile_tasks(_D(), {"f": 1})  # type: ignore[arg-type]


def _screw(tasks: screw_task.TaskRows, R: np.ndarray, p: np.ndarray):
    """Screw side at one pose: links (base, frame), batch of one."""
    Rs = np.stack([np.eye(3), R])[None]
    ps = np.stack([np.zeros(3), p])[None]
    return Rs, ps


def screw_value(tasks, path, t):
    Rs, ps = _screw(tasks, path(t), position_path(t))
    return screw_task.task_values(tasks, Rs, ps)[0, 0]


@pytest.mark.parametrize("coordinate", COORDINATES, ids=lambda c: f"{c.kind}-{c.name}")
@pytest.mark.parametrize("time_s", TIMES)
def test_screw_rates_and_accelerations_match_finite_differences(coordinate: TaskCoordinate, time_s: float) -> None:
    tasks = _screw_rows(coordinate)
    Rs, ps = _screw(tasks, rotation_path(time_s), position_path(time_s))
    omega = omega_of(rotation_path, time_s)
    omegadot = _d1(lambda s: omega_of(rotation_path, s), time_s)
    v, a = _d1(position_path, time_s), _d2(position_path, time_s)
    lin, ang = screw_task.task_rate_rows(tasks, Rs)
    rate = lin[0, 0] @ v + ang[0, 0] @ omega
    acc = lin[0, 0] @ a + ang[0, 0] @ omegadot + screw_task.angular_drift(tasks, Rs, omega[None])[0, 0]
    unwrap = np.unwrap if coordinate.periodic else (lambda x: x)
    values = lambda s: float(unwrap(np.array([screw_value(tasks, rotation_path, s)]))[0])  # noqa: E731
    np.testing.assert_allclose(rate, _d1(values, time_s), rtol=0, atol=TOL)
    np.testing.assert_allclose(acc, _d2(values, time_s), rtol=0, atol=TOL)


def _placement(t: float) -> pin.SE3:
    return pin.SE3(rotation_path(t), position_path(t))


@pytest.mark.parametrize("coordinate", COORDINATES, ids=lambda c: f"{c.kind}-{c.name}")
@pytest.mark.parametrize("time_s", TIMES)
def test_pinocchio_rates_and_accelerations_match_finite_differences(coordinate: TaskCoordinate, time_s: float) -> None:
    tf = TaskFunctions([coordinate])
    M = _placement(time_s)
    omega = omega_of(rotation_path, time_s)
    omegadot = _d1(lambda s: omega_of(rotation_path, s), time_s)
    V = pin.Motion(_d1(position_path, time_s), omega)
    A = pin.Motion(_d2(position_path, time_s), omegadot)
    values = lambda s: tf.values([_placement(s)])[0]  # noqa: E731
    np.testing.assert_allclose(tf.rates([M], [V])[0], _d1(values, time_s), rtol=0, atol=TOL)
    np.testing.assert_allclose(tf.accelerations([M], [V], [A])[0], _d2(values, time_s), rtol=0, atol=TOL)
    # the Jacobian row applied to a frame Jacobian equals the rate
    J = np.vstack([np.column_stack([V.linear, np.zeros(3)]), np.column_stack([V.angular, np.zeros(3)])])
    # the same products of the same numbers, summed in another order: round-off only
    np.testing.assert_allclose(tf.jacobian_rows([M], [J])[0, 0], tf.rates([M], [V])[0], rtol=0, atol=1e-14)


@pytest.mark.parametrize("sequence", EULER_SEQUENCES)
def test_euler_angles_recover_the_angles_a_rotation_was_built_from(sequence: str) -> None:
    """R = R_i(a0) R_j(a1) R_k(a2) (intrinsic) gives back (a0, a1, a2) on both sides, in the
    documented ranges."""
    proper = sequence in PROPER_EULER_SEQUENCES
    rng = np.random.default_rng(1)
    axes = {"X": [1.0, 0.0, 0.0], "Y": [0.0, 1.0, 0.0], "Z": [0.0, 0.0, 1.0]}
    for _ in range(20):
        a0, a2 = rng.uniform(-np.pi, np.pi, 2)
        a1 = rng.uniform(0.05, np.pi - 0.05) if proper else rng.uniform(-np.pi / 2 + 0.05, np.pi / 2 - 0.05)
        R = _rodrigues(axes[sequence[0]], a0) @ _rodrigues(axes[sequence[1]], a1) @ _rodrigues(axes[sequence[2]], a2)
        expected = np.array([a0, a1, a2])
        # 1e-12 rad: atan2 of entries of a product of three rotations (round-off ~1e-15), away
        # from the singularities by 0.05 rad (amplification <= 20); a wrong formula is O(1) off
        seq = np.array(["XYZ".index(c) for c in sequence])
        np.testing.assert_allclose(screw_task.euler_angles(R[None], seq, proper)[0], expected, rtol=0, atol=1e-12)
        tf = TaskFunctions([TaskCoordinate(str(k), "f", np.zeros(3), kind="euler", sequence=sequence, index=k)
                            for k in range(3)])
        np.testing.assert_allclose(tf.values([pin.SE3(R, np.zeros(3))] * 3), expected, rtol=0, atol=1e-12)


def test_zyx_is_pinocchio_rpy() -> None:
    """ZYX (index 0, 1, 2) = URDF yaw, pitch, roll, as Pinocchio's own matrixToRpy reads them."""
    tf = TaskFunctions([TaskCoordinate(str(k), "f", np.zeros(3), kind="euler", sequence="ZYX", index=k) for k in range(3)])
    for t in TIMES:
        R = rotation_path(t)
        roll, pitch, yaw = pin.rpy.matrixToRpy(R)
        # two extractions from the same matrix: round-off (1e-15) only
        np.testing.assert_allclose(tf.values([pin.SE3(R, np.zeros(3))] * 3), [yaw, pitch, roll], rtol=0, atol=1e-12)


def test_rotation_rate_is_axis_dot_omega_about_that_axis() -> None:
    """Along a rotation about the coordinate's own axis (and at the zero orientation) the rotation
    coordinate's rate is exactly axis . omega, for any omega, on both sides."""
    u = np.array([0.48, -0.6, 0.64])
    coordinate = TaskCoordinate("r", "f", u, kind="rotation")
    tasks, tf = _screw_rows(coordinate), TaskFunctions([coordinate])
    omega = np.array([0.3, -1.2, 0.7])
    # 1e-13: round-off of entries of R (1e-16) amplified by theta / sin(theta) <= 4.2 at 2.5 rad
    # and by the rate's dozen terms; an approximate rate (e.g. J_l^-1 without its [phi x]^2 term)
    # is off by ~0.1
    for angle in (0.0, 0.4, 2.5):
        R = _rodrigues(u, angle)
        _, ang = screw_task.task_rate_rows(tasks, np.stack([np.eye(3), R])[None])
        np.testing.assert_allclose(ang[0, 0] @ omega, u @ omega, rtol=0, atol=1e-13)
        rate = tf.rates([pin.SE3(R, np.zeros(3))], [pin.Motion(np.zeros(3), omega)])[0]
        np.testing.assert_allclose(rate, u @ omega, rtol=0, atol=1e-13)
        np.testing.assert_allclose(screw_value(tasks, lambda _: R, 0.0), angle, rtol=0, atol=1e-13)


def test_rotation_series_meets_closed_form() -> None:
    """Both sides switch from a series to a closed form; at the switch they agree (no jump)."""
    theta = np.array([screw_task.SERIES_ANGLE * (1 - 1e-13), screw_task.SERIES_ANGLE * (1 + 1e-13)])
    c, dc = screw_task._c_and_derivative(theta)
    # the closed forms there lose ~eps / theta^4 ~ 3e-14 (c) and ~1e-11 (c'/theta) to cancellation
    # (module docstring); the series' truncation is far below; a wrong series term is >= 1e-6 off
    assert abs(c[1] - c[0]) < 1e-12 and abs(dc[1] - dc[0]) < 1e-10
    from pkm_dyn.pinocchio_model import task as pin_task

    below, above = pin_task._g(1 - pin_task.SERIES_LIMIT * (1 - 1e-13)), pin_task._g(1 - pin_task.SERIES_LIMIT * (1 + 1e-13))
    # closed forms at 1 - cos = 0.1 lose eps / (1 - cos)^2 ~ 2e-14 relative (g'' the most)
    np.testing.assert_allclose(below, above, rtol=1e-10, atol=0)


@pytest.mark.parametrize("sequence", ["ZYX", "ZXZ"])
def test_gimbal_lock_is_refused_on_both_sides(sequence: str) -> None:
    coordinate = TaskCoordinate("a", "f", np.zeros(3), kind="euler", sequence=sequence, index=0)
    middle = {"ZYX": [0.0, 1.0, 0.0], "ZXZ": [1.0, 0.0, 0.0]}[sequence]
    lock = np.pi / 2 - 1e-3 if sequence == "ZYX" else 1e-3
    R = _rodrigues([0, 0, 1], 0.3) @ _rodrigues(middle, lock)
    with pytest.raises(SingularityError, match="gimbal lock"):
        screw_task.check_task_poses(_screw_rows(coordinate), np.stack([np.eye(3), R])[None], np.zeros(1))
    with pytest.raises(SingularityError, match="gimbal lock"):
        TaskFunctions([coordinate]).check_pose([pin.SE3(R, np.zeros(3))], 0, 0.0)
    safe = _rodrigues([0, 0, 1], 0.3) @ _rodrigues(middle, 0.5)
    screw_task.check_task_poses(_screw_rows(coordinate), np.stack([np.eye(3), safe])[None], np.zeros(1))
    TaskFunctions([coordinate]).check_pose([pin.SE3(safe, np.zeros(3))], 0, 0.0)


def test_rotation_near_pi_is_refused_on_both_sides() -> None:
    coordinate = TaskCoordinate("r", "f", np.array([0.0, 0.0, 1.0]), kind="rotation")
    R = _rodrigues([1.0, 1.0, 0.0], 3.1)
    with pytest.raises(SingularityError, match="jump at pi"):
        screw_task.check_task_poses(_screw_rows(coordinate), np.stack([np.eye(3), R])[None], np.zeros(1))
    with pytest.raises(SingularityError, match="jump at pi"):
        TaskFunctions([coordinate]).check_pose([pin.SE3(R, np.zeros(3))], 0, 0.0)


def test_outer_euler_angles_wrap_on_both_sides() -> None:
    """A yaw of pi - 0.01 against a target of -pi + 0.01 is 0.02 rad short, not 2 pi - 0.02 over:
    the residual of a periodic angle is wrapped into (-pi, pi] (Newton would otherwise chase a
    full turn); the middle angle and positions are not wrapped."""
    yaw = TaskCoordinate("yaw", "f", np.zeros(3), kind="euler", sequence="ZYX", index=0)
    R = _rodrigues([0.0, 0.0, 1.0], np.pi - 0.01)
    target = np.array([-np.pi + 0.01])
    Rs, ps = _screw(None, R, np.zeros(3))
    # atol 1e-12: round-off of atan2 and of the wrap (1e-15); an unwrapped residual is 6.26 off
    np.testing.assert_allclose(screw_task.task_residuals(_screw_rows(yaw), Rs, ps, target[None]), [[-0.02]], atol=1e-12)
    np.testing.assert_allclose(TaskFunctions([yaw]).residuals([pin.SE3(R, np.zeros(3))], target), [-0.02], atol=1e-12)
    position = TaskCoordinate("x", "f", np.array([1.0, 0.0, 0.0]))
    far = np.array([7.0])
    np.testing.assert_allclose(screw_task.task_residuals(_screw_rows(position), Rs, ps, far[None]), [[-7.0]])
    np.testing.assert_allclose(TaskFunctions([position]).residuals([pin.SE3(R, np.zeros(3))], far), [-7.0])


SPHERICAL_SPEC = Path(__file__).resolve().parents[1] / "urdf" / "spherical_3rrr" / "spherical_3rrr.yaml"


@pytest.mark.parametrize("old,new,message", [
    ("{name: yaw, type: euler,", "{name: yaw, type: eulr,",
     r"task_coordinates\[0\]\.type \(line \d+\): 'eulr' is not one of 'position', 'rotation', 'euler' \(did you mean 'euler'\?\)"),
    ("sequence: ZYX, index: 0}", "sequence: ZYY, index: 0}", r"task_coordinates\[0\]\.sequence \(line \d+\): 'ZYY' is not one of"),
    ("sequence: ZYX, index: 0}", "sequence: ZYX, index: 3}", r"task_coordinates\[0\]\.index \(line \d+\): 3 is outside the range \[0, 2\]"),
    ("sequence: ZYX, index: 0}", "sequence: ZYX, index: 0, axis: [0, 0, 1]}",
     r"task_coordinates\[0\] \(line \d+\): unknown key 'axis' for type 'euler'; valid keys: name, type, frame, sequence, index"),
    ("{name: yaw, type: euler, frame: platform, sequence: ZYX, index: 0}", "{name: yaw, type: euler, frame: platform, index: 0}",
     r"task_coordinates\[0\].*sequence"),
    ("{name: yaw, type: euler, frame: platform, sequence: ZYX, index: 0}", "{name: yaw, type: rotation, frame: platform}",
     r"task_coordinates\[0\].*axis"),
])
def test_bad_task_coordinate_entries_are_one_line_errors(tmp_path: Path, old: str, new: str, message: str) -> None:
    shutil.copytree(SPHERICAL_SPEC.parent, tmp_path / "s")
    spec = tmp_path / "s" / SPHERICAL_SPEC.name
    edit(spec, old, new)
    with pytest.raises(DescriptionError, match=message):
        load_description(spec)


def test_loader_reads_the_kinds() -> None:
    d = load_description(SPHERICAL_SPEC)
    assert [(t.kind, t.sequence, t.index, t.unit) for t in d.task_coordinates] == [
        ("euler", "ZYX", 0, "rad"), ("euler", "ZYX", 1, "rad"), ("euler", "ZYX", 2, "rad")]
    stewart = load_description(SPHERICAL_SPEC.parents[1] / "stewart" / "stewart_pose.yaml")
    assert [t.kind for t in stewart.task_coordinates] == ["position"] * 3 + ["rotation"] * 3
