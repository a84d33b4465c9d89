"""Position analysis of the screw solver: agreement with the closed-form TriMule inverse
kinematics (docs/method.md), and clear errors for an unreachable pose or a singular J_i."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError, SingularityError, WorkspaceError
from pkm_dyn.mechanisms.trimule import home_position, inverse_kinematics
from pkm_dyn.description.transforms import axis_angle
from pkm_dyn.screw import compile_description, solve, solve_joint_state
from pkm_dyn.screw.position import check_residuals, link_placements, position_residuals, rotation_vectors, \
    solve_positions
from pkm_dyn.trajectory import CycloidalLissajous, TaskSamples, description_samples

from .conftest import edit

REPO = Path(__file__).resolve().parent.parent
TRIMULE = REPO / "urdf" / "trimule"
#: agreement with the closed form [rad, m]: both are exact to round-off (~1e-15); 1e-12 is the
#: issue's bound and leaves room for the conditioning (< 10) of the TriMule's closure equations.
CLOSED_FORM_TOL = 1e-12


def _check_closed_form(description, q: np.ndarray, task: np.ndarray) -> None:
    names = description.joint_order
    worst = 0.0
    for k in range(task.shape[0]):
        for joint, value in inverse_kinematics(task[k]).joints.items():
            if joint in names:
                worst = max(worst, abs(q[k, names.index(joint)] - value))
    assert worst <= CLOSED_FORM_TOL, f"largest joint difference to the closed form {worst:.3e}"


@pytest.mark.parametrize("variant", ["trimule", "trimule_shared_frame", "trimule_full"])
def test_trajectory_positions_match_closed_form(variant: str) -> None:
    description = load_description(TRIMULE / f"{variant}.yaml")
    samples = description_samples(description, samples=201)
    q = solve_positions(compile_description(description), samples)
    _check_closed_form(description, q, samples.position)


def test_random_positions_match_closed_form() -> None:
    """Seeded random points of A, each reached from home (the first-sample route)."""
    description = load_description(TRIMULE / "trimule.yaml")
    model = compile_description(description)
    rng = np.random.default_rng(42)
    for _ in range(10):
        point = np.array([0.0, -0.145, 0.75]) + rng.uniform(-0.35, 0.35, 3)
        trajectory = CycloidalLissajous(center=point, amplitude=np.zeros(3), multiplier=np.ones(3),
                                        phase_rad=np.zeros(3), duration_s=1.0)
        samples = trajectory.evaluate(np.array([0.0]))
        q = solve_positions(model, samples)
        _check_closed_form(description, q, samples.position)


def _ur5_description(tmp_path: Path):
    """The UR5 with three marker frames on its last link, so that six point coordinates fix the
    end effector's pose (a task-space serial robot)."""
    from example_robot_data import robots_loader

    source = Path(robots_loader.UR5Loader().df_path).resolve()
    text = source.read_text()
    markers = "".join(
        f'<link name="m{k}"/><joint name="m{k}_fixed" type="fixed"><parent link="wrist_3_link"/>'
        f'<child link="m{k}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>'
        for k, xyz in enumerate(("0 0 0", "0.2 0 0", "0 0.2 0"))
    )
    urdf = tmp_path / "ur5_markers.urdf"
    urdf.write_text(text.replace("</robot>", markers + "</robot>"))
    joints = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    home = [0.3, -1.0, 1.2, -0.8, 1.1, 0.4]
    tasks = [("m0", "[1, 0, 0]"), ("m0", "[0, 1, 0]"), ("m0", "[0, 0, 1]"), ("m1", "[0, 1, 0]"), ("m1", "[0, 0, 1]"),
             ("m2", "[0, 0, 1]")]
    lines = [f"urdf: {urdf.name}", "platform: {link: wrist_3_link, reference_frame: m0}",
             f"actuated_joints: [{', '.join(joints)}]", "closures: []", "limbs:", "  - {name: arm}",
             "task_coordinates:", *[f"  - {{name: t{k}, frame: {f}, axis: {a}}}" for k, (f, a) in enumerate(tasks)],
             "home:", *[f"  {j}: {v}" for j, v in zip(joints, home)]]
    sidecar = tmp_path / "ur5_markers.yaml"
    sidecar.write_text("\n".join(lines) + "\n")
    return load_description(sidecar)


def test_unreachable_pose_names_sample_and_time(tmp_path: Path) -> None:
    pytest.importorskip("example_robot_data")
    description = _ur5_description(tmp_path)
    model = compile_description(description)
    _, p = link_placements(model, description.home_vector()[None, :])
    start = np.einsum("ki,ki->k", p[0, model.task_links], model.task_axes_K)
    # push the marker frame's origin 2 m along x, rest to rest (the UR5 reaches ~0.85 m): the
    # path leaves the workspace part-way. x_0(t) = start + 1 + sin(pi t - pi/2) over t in [0, 1] s
    push = CycloidalLissajous(center=start + np.array([1.0, 0, 0, 0, 0, 0]), amplitude=np.array([1.0, 0, 0, 0, 0, 0]),
                              multiplier=np.full(6, 0.5), phase_rad=np.array([-np.pi / 2, 0, 0, 0, 0, 0]), duration_s=1.0)
    samples = push.evaluate(np.linspace(0.0, 1.0, 41))
    np.testing.assert_allclose(samples.position[0], start, atol=1e-12)  # starts at home
    with pytest.raises(WorkspaceError) as caught:
        solve_positions(model, samples)
    error = caught.value
    assert 0 < error.sample < samples.count
    assert error.time_s == pytest.approx(samples.time_s[error.sample])
    assert f"sample {error.sample}" in str(error) and "workspace" in str(error)
    # the samples before the failing one are reachable
    reachable = slice(0, error.sample)
    solve_positions(model, TaskSamples(samples.time_s[reachable], samples.position[reachable],
                                       samples.velocity[reachable], samples.acceleration[reachable]))


def test_singular_limb_jacobian_names_sample_time_and_condition(tmp_path: Path) -> None:
    """The UR5 with its elbow stretched (elbow_joint = 0) has a singular J."""
    pytest.importorskip("example_robot_data")
    description = _ur5_description(tmp_path)
    q = np.tile(description.home_vector(), (3, 1))
    q[2, description.joint_order.index("elbow_joint")] = 0.0
    zeros = np.zeros_like(q)
    with pytest.raises(SingularityError) as caught:
        solve_joint_state(description, q, zeros, zeros, time_s=np.array([0.0, 0.1, 0.2]))
    error = caught.value
    assert error.sample == 2 and error.time_s == pytest.approx(0.2)
    assert "condition number" in str(error) and "limb 'arm'" in str(error)


@pytest.mark.parametrize("count", [2, 3, 5])
def test_few_samples_stay_on_the_assembly_branch(count: int) -> None:
    """With few samples (every step between adjacent samples, a third of the circle or more),
    each step is still checked against its prediction and subdivided when it fails: at t = 2 s
    of 3 samples the solver once returned the platform rotated by pi about OA."""
    description = load_description(TRIMULE / "trimule.yaml")
    samples = description_samples(description, samples=count)
    q = solve_positions(compile_description(description), samples)
    _check_closed_form(description, q, samples.position)


def test_joint_beyond_its_urdf_limit_is_a_workspace_error(trimule_copy: Path) -> None:
    """A circle of radius 1.5 m is assembled by the loop equations but needs strokes beyond the
    URDF's P limits (P4 in [0.3, 1.6] m, limb P joints in [0.4, 1.8] m)."""
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "radius_m: 0.45", "radius_m: 1.5")
    description = load_description(spec)
    samples = description_samples(description, samples=101)
    with pytest.raises(WorkspaceError) as caught:
        solve(description, samples)
    error = caught.value
    assert error.time_s == pytest.approx(samples.time_s[error.sample])
    message = str(error)
    joint = next(name for name in description.joint_order if repr(name) in message)
    limits = description.joints[joint]
    assert "limit" in message and f"{limits.lower:.6g}" in message and f"{limits.upper:.6g}" in message
    # independently, by the closed form: the first sample beyond a limit, and the named joint is
    def beyond(k: int) -> set[str]:
        joints = inverse_kinematics(samples.position[k]).joints
        return {name for name, value in joints.items() if name in description.joints
                and not description.joints[name].lower <= value <= description.joints[name].upper}

    first = next(k for k in range(samples.count) if beyond(k))
    assert error.sample == first and joint in beyond(first)


def test_solver_records_residuals_at_the_floor() -> None:
    """Per-sample closure and task residuals (positions and rates) are recorded and meet the
    Pinocchio side's floor, 1e-12 m, on the TriMule circle."""
    description = load_description(TRIMULE / "trimule_full.yaml")  # welds: rotation rows too
    samples = description_samples(description, samples=51)
    result = solve(description, samples)
    for name in ("closure_residual", "task_residual_m", "closure_velocity_residual", "task_velocity_residual",
                 "constraint_twist_residual"):
        values = getattr(result, name)
        assert values.shape == (samples.count,), name
        assert np.all(values <= 1e-12), f"{name}: {values.max():.3e}"
    # the recorded position residuals are the residuals of the recorded positions
    closure, task = position_residuals(compile_description(description), result.joint_positions, samples.position)
    np.testing.assert_array_equal(result.closure_residual, closure)
    np.testing.assert_array_equal(result.task_residual_m, task)


def test_residual_above_the_floor_names_sample_time_and_residual() -> None:
    """A configuration 1e-10 off the loops (the old acceptance level) is rejected."""
    description = load_description(TRIMULE / "trimule.yaml")
    model = compile_description(description)
    samples = description_samples(description, samples=4)
    q = solve_positions(model, samples)
    q[2, description.joint_order.index("L1_P")] += 1e-10
    closure, task = position_residuals(model, q, samples.position)
    assert closure[2] > 1e-12 and closure[[0, 1, 3]].max() <= 1e-12
    with pytest.raises(WorkspaceError) as caught:
        check_residuals(closure, task, samples.time_s)
    assert caught.value.sample == 2 and caught.value.time_s == pytest.approx(samples.time_s[2])
    assert f"{closure[2]:.3e}" in str(caught.value)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.5, np.pi / 2, 3.0, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_rotation_vectors_are_exact_at_every_angle(angle: float) -> None:
    """Near pi the old ``angle / sin(angle)`` factor amplified the error of ``arccos`` (~1e-8
    there) by 1 / sin(angle)."""
    rng = np.random.default_rng(8)
    axes = rng.normal(size=(5, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    R = np.array([axis_angle(a, angle) for a in axes])
    vectors = rotation_vectors(R)
    expected = axes * angle
    if angle == np.pi:  # pi a and -pi a are the same rotation
        expected = np.where(np.einsum("ni,ni->n", vectors, expected)[:, None] < 0, -expected, expected)
    # round-off of a 3x3 rotation (~1e-16) times unit-size factors
    np.testing.assert_allclose(vectors, expected, rtol=0.0, atol=1e-14)


def test_virtual_joint_parallel_to_a_real_joint_is_a_description_error(trimule_copy: Path) -> None:
    """Fn along the sleeve's z is along P4: J_4 is singular at every configuration, a mistake of
    the description, not a singular pose of the trajectory."""
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "{name: Fn, type: prismatic, link: sleeve, axis: [1.0, 0.0, 0.0],",
         "{name: Fn, type: prismatic, link: sleeve, axis: [0.0, 0.0, 1.0],")
    description = load_description(spec)
    samples = description_samples(description, samples=5)
    with pytest.raises(DescriptionError) as caught:
        solve(description, samples)
    message = str(caught.value)
    assert caught.value.source == str(description.sidecar_path)
    assert "limb 'limb4'" in message and "dependent" in message
    assert all(name in message for name in ("Mc", "Fs2", "Fn"))
    # from joint states too (no home involved): singular by construction, not at that state
    q = np.tile(description.home_vector(), (2, 1))
    with pytest.raises(DescriptionError, match="limb 'limb4'"):
        solve_joint_state(description, q, np.zeros_like(q), np.zeros_like(q))


def test_dependent_task_coordinates_are_a_description_error(trimule_copy: Path) -> None:
    spec = trimule_copy / "trimule.yaml"
    edit(spec, "{name: z_A, frame: A, axis: [0.0, 0.0, 1.0]}", "{name: z_A, frame: A, axis: [1.0, 0.0, 0.0]}")
    description = load_description(spec)
    with pytest.raises(DescriptionError) as caught:
        solve(description, description_samples(description, samples=5))
    message = str(caught.value)
    assert "task" in message and "dependent" in message and all(n in message for n in ("x_A", "y_A", "z_A"))


def test_a_singular_pose_reached_later_is_a_singularity_error() -> None:
    """With the condition bound between the home's conditions and the trajectory's worst, the
    trajectory reaches an (artificially) singular pose after the start: SingularityError naming
    that sample, not a DescriptionError."""
    description = load_description(TRIMULE / "trimule.yaml")
    home = home_position()  # A at the start of the circle, the home of trimule.yaml [m]
    # rest to rest from home to 0.2 m further along +y, where W's condition grows (6.5 -> 7.7)
    step = np.array([0.0, 0.1, 0.0])
    path = CycloidalLissajous(center=home + step, amplitude=step, multiplier=np.full(3, 0.5),
                              phase_rad=np.full(3, -np.pi / 2), duration_s=1.0)
    samples = path.evaluate(np.linspace(0.0, 1.0, 21))
    free = solve(description, samples)
    start = max(free.condition_W[0], free.condition_J[0].max(), free.condition_task[0])
    worst = free.max_condition_number
    assert worst > 1.1 * start
    bound = 0.5 * (start + worst)
    with pytest.raises(SingularityError) as caught:
        solve(description, samples, max_condition_number=bound)
    error = caught.value
    assert error.sample > 0
    assert error.time_s == pytest.approx(samples.time_s[error.sample]) and "condition number" in str(error)


def test_home_open_within_the_loader_tolerance_is_closed_first(trimule_copy: Path) -> None:
    """A home closed only to the loader's tolerance (an actuator 6.5e-8 m off, inside
    HOME_CLOSURE_TOL = 1e-6 m) is refined before the continuation: the trajectory is still
    solved, onto the closed-form positions. (Found by tests/test_sidecar_fuzz.py: the gap was
    taken for a jump off the assembly branch and the first sample declared unreachable.)"""
    edit(trimule_copy / "trimule.yaml", "L1_P: 1.0869747744986022", "L1_P: 1.0869748392873475")
    description = load_description(trimule_copy / "trimule.yaml")
    samples = description_samples(description, samples=5)
    q = solve_positions(compile_description(description), samples)
    _check_closed_form(description, q, samples.position)
