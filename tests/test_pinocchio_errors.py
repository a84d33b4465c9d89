"""The Pinocchio solver fails loudly, naming the sample, its time and the residual or condition
number: outside the workspace, at a singular pose, and on an ill-posed description."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError, KinematicsError, SingularityError, WorkspaceError
from pkm_dyn.mechanisms import trimule
from pkm_dyn.pinocchio_model import build_closed_loop_model, closure_jacobian_rank, kinematics, solve
from pkm_dyn.trajectory import TaskSamples, circle, description_samples, sample_trajectory

from .conftest import TRIMULE_DIR, TRIMULE_SPEC, edit


def _static(positions: np.ndarray) -> TaskSamples:
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    return TaskSamples(time_s=np.linspace(0.0, 1.0, len(positions)), position=positions,
                       velocity=np.zeros_like(positions), acceleration=np.zeros_like(positions))


def test_a_circle_too_large_for_the_strokes_leaves_the_workspace() -> None:
    """Eq. (11) with r = 1.5 m: |OA| passes the P4 stroke (1.6 m) or a limb passes its stroke."""
    d = load_description(TRIMULE_SPEC)
    samples = sample_trajectory(circle(np.array([0.0, -1.35, 0.75]), 1.5, 2.0), 101)
    with pytest.raises(WorkspaceError) as info:
        solve(d, samples)
    err = info.value
    assert 0 < err.sample < samples.count - 1  # it starts inside (the circle starts at home)
    assert err.time_s == pytest.approx(samples.time_s[err.sample])
    assert f"sample {err.sample}" in str(err) and "limit" in str(err) and "workspace" in str(err)
    # the sample before is still inside the workspace: every stroke within its limits there
    inside = solve(d, TaskSamples(samples.time_s[: err.sample], samples.position[: err.sample],
                                  samples.velocity[: err.sample], samples.acceleration[: err.sample]))
    for name in ("P4", "L1_P", "L2_P", "L3_P"):
        position = inside.joint(name)[0]
        joint = d.joints[name]
        assert np.all((joint.lower <= position) & (position <= joint.upper))


def test_a_task_out_of_reach_of_newton_raises_with_the_residual() -> None:
    """Without joint limits the TriMule reaches any A off the x axis, but not 100 m away from the
    previous sample in 10 km jumps: Newton's trust region (0.2 per step, 30 steps) and the
    continuation budget (64 substeps) cannot get there."""
    d = load_description(TRIMULE_SPEC)
    start = trimule.home_position()
    samples = _static([start, start + np.array([0.0, 0.0, 1.0e4])])
    with pytest.raises(WorkspaceError) as info:
        solve(d, samples, check_joint_limits=False)
    err = info.value
    assert err.sample == 1 and err.time_s == 1.0
    assert "did not converge" in str(err) and "residual" in str(err)


def test_a_singular_pose_raises_with_the_condition_number() -> None:
    """A on the x axis (the R1 axis): the platform can spin about OA with A fixed, so the task
    coordinates do not determine the mechanism. Joints are within their limits there."""
    d = load_description(TRIMULE_SPEC)
    A = np.array([1.0, 0.0, 0.0])
    pose = trimule.inverse_kinematics(A)
    for name, value in pose.joints.items():
        joint = d.joints[name]
        assert joint.lower <= value <= joint.upper, name
    with pytest.raises(SingularityError) as info:
        solve(d, _static(A), initial_positions=pose.joints)
    err = info.value
    assert err.sample == 0 and "condition number" in str(err) and "singular" in str(err)


def test_a_trajectory_ending_on_the_singular_axis_raises_at_its_last_sample() -> None:
    d = load_description(TRIMULE_SPEC)
    start, end = trimule.inverse_kinematics(np.array([0.9, 0.0, 0.4])), np.array([1.0, 0.0, 0.0])
    path = np.array([0.9, 0.0, 0.4]) + np.linspace(0.0, 1.0, 11)[:, None] * (end - np.array([0.9, 0.0, 0.4]))
    samples = _static(path)
    with pytest.raises(SingularityError) as info:
        solve(d, samples, initial_positions=start.joints)
    assert info.value.sample == samples.count - 1


def test_an_actuation_conditioning_past_the_bound_is_reported_as_singular() -> None:
    """[S J^T] is checked too: along the TriMule circle its condition number reaches ~17 while
    K's stays under ~7, so a bound of 10 trips the actuation check, not the kinematic one."""
    d = load_description(TRIMULE_SPEC)
    samples = sample_trajectory(circle(np.array([0.0, -0.145, 0.75]), 0.45, 2.0), 41)
    reference = solve(d, samples)
    assert reference.residuals.condition_kinematics.max() < 10.0 < reference.residuals.condition_dynamics.max()
    with pytest.raises(SingularityError) as info:
        solve(d, samples, condition_number_bound=10.0)
    first = int(np.flatnonzero(reference.residuals.condition_dynamics > 10.0)[0])
    assert info.value.sample == first
    assert "[S J^T]" in str(info.value) and "actuation" in str(info.value)


def test_a_mobility_mismatch_is_a_description_error() -> None:
    """Two actuators on a 3-DOF closed chain: nv - rank(J) = 3 != f = 2. The loader's joint
    counting would refuse such a sidecar; the model's rank check must refuse it too."""
    d = load_description(TRIMULE_SPEC)
    two = dataclasses.replace(d, actuated_joints=d.actuated_joints[:2], task_coordinates=d.task_coordinates[:2])
    with pytest.raises(DescriptionError, match="mobility") as info:
        build_closed_loop_model(two)
    # the harness's check_mobility wording, so the harness can rely on this check alone
    message = str(info.value)
    assert message.startswith(d.sidecar_path) and "mobility 3" in message and "2 actuated joints" in message
    assert "rank 9 of 9 rows, 12 tree velocities" in message


def test_a_residual_floor_failing_at_a_well_conditioned_pose_is_not_a_singularity(monkeypatch) -> None:
    """A floor (here a deliberately impossible one) that fails where K is well conditioned
    raises a KinematicsError that says so, naming sample, time, residual and floor."""
    d = load_description(TRIMULE_SPEC)
    samples = description_samples(d, samples=11)
    monkeypatch.setattr(kinematics, "ACCELERATION_FLOOR", 1e-30)
    with pytest.raises(KinematicsError) as info:
        solve(d, samples)
    err = info.value
    assert not isinstance(err, (SingularityError, WorkspaceError))
    # sample 0 is at rest (cycloidal start: v = a = 0, residual exactly 0); sample 1 is the first
    assert err.sample == 1 and err.time_s == pytest.approx(samples.time_s[1])
    message = str(err)
    assert "sample 1 (t = 0.2 s)" in message and "residual floor failed" in message
    # the floor named is 1e-30 times the motion's scale max(1, |a|, |v|^2) (3.2 here)
    assert "closure acceleration |J a + gamma| residual" in message
    assert re.search(r"is not below its floor [1-9]\.\d{3}e-30 ", message), message
    assert "well-conditioned" in message and "condition number of K" in message


def test_rate_floors_are_the_issues_for_unit_scale_motion_and_scale_beyond() -> None:
    """Floors: |J v| < 1e-10, |J a + gamma| < 1e-8 (pinocchio_model.kinematics) up to unit-scale motion; beyond it
    they grow with max |v| and max(|a|, |v|^2)."""
    nv = 12
    assert kinematics.rate_floors(np.zeros(nv), np.zeros(nv)) == (1e-10, 1e-8)
    assert kinematics.rate_floors(np.full(nv, -1.0), np.full(nv, 1.0)) == (1e-10, 1e-8)
    v, a = np.zeros(nv), np.zeros(nv)
    v[3], a[5] = -1e3, 1e4
    assert kinematics.rate_floors(v, a) == pytest.approx((1e-7, 1e-2))  # 1e-10 |v|; 1e-8 |v|^2 > 1e-8 |a|
    a[5] = 1e7
    assert kinematics.rate_floors(v, a)[1] == pytest.approx(1e-1)  # 1e-8 |a|


@pytest.fixture
def shared_frame_with_an_unclosable_gap(trimule_copy: Path) -> Path:
    """The shared-frame TriMule with limb 2's S centre moved 0.5 um along its rod frame's x axis,
    which is s2: limb 2 hangs from the rotary frame, and no motion of the mechanism moves the
    S point along s2 relative to the platform (that closure row is the redundant one). The home
    is within the loader's 1e-6 m, yet no configuration closes the loop."""
    urdf = trimule_copy / "trimule_shared_frame.urdf"
    edit(urdf, '<child link="L2_S_rod"/>\n    <origin xyz="0.0 0.0 0.4"', '<child link="L2_S_rod"/>\n    <origin xyz="5e-07 0.0 0.4"')
    return trimule_copy / "trimule_shared_frame.yaml"


def test_a_home_the_loader_accepts_but_newton_cannot_close_is_a_description_error(
        shared_frame_with_an_unclosable_gap: Path) -> None:
    spec = shared_frame_with_an_unclosable_gap
    d = load_description(spec)  # the loader's loose home check (1e-6 m) passes
    for build in (build_closed_loop_model, closure_jacobian_rank):
        with pytest.raises(DescriptionError) as info:
            build(d)
        message = str(info.value)
        assert message.startswith(str(spec)) and "cannot be closed at home" in message
        assert "closure 'S2'" in message and "5.000e-07 m" in message  # the worst closure and its gap
    # unmodified, the same variant closes and has its known rank (the check does not misfire)
    assert closure_jacobian_rank(load_description(TRIMULE_DIR / "trimule_shared_frame.yaml")) == (7, 9, 10)

