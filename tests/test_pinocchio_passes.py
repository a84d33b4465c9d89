"""The pieces of the Pinocchio solver's batched passes, each against Pinocchio itself or a
hand-derived case: the joint loads read through views against fresh reads of Pinocchio's rnea,
data.f, data.oMi, data.oMf and data.J; the batched angle functions against the per-sample ones; the Adams-Bashforth predictor's
weights; the stage timings; the order in which the first failing sample's checks are reported;
and the rnea-loop timing helper."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.description.model import EULER_SEQUENCES, TaskCoordinate
from pkm_dyn.errors import KinematicsError, SingularityError, WorkspaceError
from pkm_dyn.mechanisms import trimule
from pkm_dyn.pinocchio_model import STAGES, build_closed_loop_model, kinematics, solve, solve_model
from pkm_dyn.pinocchio_model.floor import rnea_loop_seconds
from pkm_dyn.pinocchio_model.kinematics import predictor_weights
from pkm_dyn.pinocchio_model.joint_loads import JointPlacements, frame_placements, tree_loads
from pkm_dyn.pinocchio_model.task import TaskFunctions
from pkm_dyn.trajectory import TaskSamples, circle, description_samples, sample_trajectory

from .conftest import TRIMULE_SPEC

REPO = Path(__file__).resolve().parent.parent
SPECS = sorted(REPO.glob("urdf/*/*.yaml"))


@pytest.mark.parametrize("layout", ["one view per vector", "one view per array"])
@pytest.mark.parametrize("spec", SPECS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_the_joint_loads_are_pinocchios(spec: Path, layout: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """At random states, each sample read through the views of one Data: tau, data.f, the joint
    and frame placements and the world Jacobian equal a fresh rnea / computeJointJacobians on
    another Data (exactly: the same computation on the same numbers); with one view over each
    std::vector (data.oMi, data.f) and with one per element."""
    from pkm_dyn.pinocchio_model import joint_loads

    if layout == "one view per array":
        monkeypatch.setattr(joint_loads, "_block", lambda items, width: None)
    clm = build_closed_loop_model(load_description(spec))
    model = clm.model
    data = model.createData()
    rng = np.random.default_rng(7)
    count = 5
    q = np.array([pin.integrate(model, clm.q_home, 0.05 * rng.standard_normal(model.nv)) for _ in range(count)])
    v, a = rng.standard_normal((count, model.nv)), rng.standard_normal((count, model.nv))
    recorded = model.createData()
    placements = JointPlacements(recorded, model.njoints, count, model.nv)
    for k in range(count):
        pin.computeJointJacobians(model, recorded, q[k])
        placements.record(k)
    placements.finish(count)
    loads = tree_loads(clm, q, v, a, placements, report=lambda fraction: None)
    frames = tuple(range(model.nframes))
    R_frame, p_frame = frame_placements(model, loads, frames)
    for k in range(count):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        np.testing.assert_array_equal(loads.tau[k], tau)
        for jid in range(1, model.njoints):
            np.testing.assert_array_equal(loads.wrench_local[k, jid], data.f[jid].vector)
        pin.computeJointJacobians(model, data, q[k])
        pin.updateFramePlacements(model, data)
        np.testing.assert_array_equal(loads.twist[k], data.J)
        for jid in range(model.njoints):
            np.testing.assert_array_equal(loads.rotation[k, jid], data.oMi[jid].rotation)
            np.testing.assert_array_equal(loads.origin[k, jid], data.oMi[jid].translation)
        # oMf = oMi * iMf in numpy: the same products, summed in another order (placements ~1 m)
        for fid in frames:
            np.testing.assert_allclose(R_frame[k, fid], data.oMf[fid].rotation, rtol=0, atol=1e-13)
            np.testing.assert_allclose(p_frame[k, fid], data.oMf[fid].translation, rtol=0, atol=1e-13)


def _angle_tasks() -> list[TaskCoordinate]:
    tasks = [TaskCoordinate(f"r{k}", "f", np.eye(3)[k], kind="rotation") for k in range(3)]
    tasks += [TaskCoordinate(f"{sequence}{k}", "f", np.zeros(3), kind="euler", sequence=sequence, index=k)
              for sequence in EULER_SEQUENCES for k in range(3)]
    return tasks


def test_batched_angle_rates_and_drifts_are_the_per_sample_ones() -> None:
    """rates_and_drifts over N poses at once equals rates() and accelerations() pose by pose, for
    every angle kind (rotation vector near and away from the identity, all twelve Euler sequences)."""
    tasks = _angle_tasks()
    functions = TaskFunctions(tasks)
    rng = np.random.default_rng(3)
    count = 12
    # rotations of 0.01 (the series branch of g) to 1.2 rad, away from every gimbal lock
    angles = np.concatenate([np.full(count // 2, 0.01), np.linspace(0.3, 1.2, count - count // 2)])
    axes = rng.standard_normal((count, 3))
    R = np.array([pin.exp3(angle * axis / np.linalg.norm(axis)) for angle, axis in zip(angles, axes)])
    omega, omegadot = rng.standard_normal((count, 3)), rng.standard_normal((count, 3))
    rotation = np.repeat(R[:, None], len(tasks), axis=1)
    velocity = np.concatenate([np.zeros((count, 3)), omega], axis=1)
    classical = np.concatenate([np.zeros((count, 3)), omegadot], axis=1)
    rates, accelerations = functions.rates_and_drifts(rotation, np.repeat(velocity[:, None], len(tasks), axis=1),
                                                      np.repeat(classical[:, None], len(tasks), axis=1))
    for k in range(count):
        placements = [pin.SE3(R[k], np.zeros(3))] * len(tasks)
        V = [pin.Motion(np.zeros(3), omega[k])] * len(tasks)
        A = [pin.Motion(np.zeros(3), omegadot[k])] * len(tasks)
        # the same formulas elementwise: equal to round-off of rates of order 1 rad/s
        np.testing.assert_allclose(rates[k], functions.rates(placements, V), rtol=0, atol=1e-13)
        np.testing.assert_allclose(accelerations[k], functions.accelerations(placements, V, A), rtol=0, atol=1e-12)


def test_the_first_singular_pose_is_the_per_sample_check() -> None:
    """first_singular_pose names the first pose, and at it the first coordinate, that
    check_pose refuses (gimbal lock of a Tait-Bryan sequence here), with its measure."""
    tasks = [TaskCoordinate("yaw", "f", np.zeros(3), kind="euler", sequence="ZYX", index=0),
             TaskCoordinate("pitch", "f", np.zeros(3), kind="euler", sequence="ZYX", index=1)]
    functions = TaskFunctions(tasks)
    pitches = np.array([0.0, 0.5, 1.5, np.pi / 2 - 1e-3, 0.2])
    R = np.array([pin.utils.rpyToMatrix(0.0, pitch, 0.3) for pitch in pitches])
    error = functions.first_singular_pose(np.repeat(R[:, None], 2, axis=1), np.arange(5.0), first_sample=10)
    assert isinstance(error, SingularityError) and error.sample == 13 and error.time_s == 3.0
    with pytest.raises(SingularityError) as info:
        functions.check_pose([pin.SE3(R[3], np.zeros(3))] * 2, 13, 3.0)
    assert str(info.value) == str(error) and "'yaw'" in str(error) and "gimbal lock" in str(error)
    assert functions.first_singular_pose(np.repeat(R[:3, None], 2, axis=1), np.arange(3.0)) is None


def test_predictor_weights_integrate_cubics_exactly() -> None:
    """The order-4 weights integrate any cubic v(t) from t_{k-1} to t_k exactly, on uneven steps
    too; uniform steps give the Adams-Bashforth coefficients; the first samples use what exists;
    at a very uneven step the order drops, the weights stay tame and still integrate constants."""
    t = np.cumsum(np.r_[0.0, np.random.default_rng(5).uniform(0.8, 1.25, 12)]) * 0.01
    W = predictor_weights(t)
    coefficients = np.array([0.3, -2.0, 5.0, 7.0])  # v(t) = 0.3 - 2 t + 5 t^2 + 7 t^3
    v = np.polynomial.polynomial.polyval(t, coefficients)
    antiderivative = np.polynomial.polynomial.polyint(coefficients)
    assert np.all(W[4:, 0] != 0.0)  # order 4 from sample 4 on
    for k in range(4, len(t)):
        exact = np.diff(np.polynomial.polynomial.polyval(t[k - 1:k + 1], antiderivative))[0]
        # a 4 x 4 Vandermonde solve at nodes 0, -1, -2, -3 (condition ~1e2): round-off ~1e-14
        np.testing.assert_allclose(W[k] @ v[k - 4:k], exact, rtol=1e-12)
    uniform = predictor_weights(np.arange(8) * 0.5)
    np.testing.assert_allclose(uniform[5], 0.5 * np.array([-9, 37, -59, 55]) / 24, rtol=1e-13)
    np.testing.assert_allclose(uniform[1], [0, 0, 0, 0.5], rtol=1e-13)  # order 1 from one velocity
    np.testing.assert_allclose(uniform[2], 0.5 * np.array([0, 0, -0.5, 1.5]), rtol=1e-13)
    assert not uniform[0].any()
    jump = np.r_[0.0, 0.01, 0.02, 0.03, 0.04, 0.30]  # the last step is 26 times the others
    weights = predictor_weights(jump)[5]
    assert weights[0] == 0.0 and np.abs(weights).sum() <= kinematics.PREDICTOR_WEIGHT_LIMIT * 0.26
    np.testing.assert_allclose(weights.sum(), 0.26, rtol=1e-12)


def test_stage_seconds_are_added_and_change_nothing() -> None:
    d = load_description(TRIMULE_SPEC)
    clm = build_closed_loop_model(d)
    samples = description_samples(d, samples=40)
    plain = solve_model(clm, samples)
    seconds: dict[str, float] = {"positions": 1.0}
    timed = solve(clm, samples, stage_seconds=seconds)
    assert set(seconds) == set(STAGES) == {"positions", "kinematics", "dynamics"}
    assert all(value >= 0.0 for value in seconds.values()) and seconds["positions"] > 1.0
    first = dict(seconds)
    solve_model(clm, samples, stage_seconds=seconds)
    assert all(seconds[key] > first[key] for key in STAGES) or all(seconds[key] >= first[key] for key in STAGES)
    for name in ("q", "v", "a", "lambda_", "wrench_tree_A_K"):
        np.testing.assert_array_equal(getattr(timed, name), getattr(plain, name))
    np.testing.assert_array_equal(timed.F_a, plain.F_a)
    np.testing.assert_array_equal(timed.reactions.wrench_K, plain.reactions.wrench_K)


def test_rnea_loop_seconds_times_the_models_rnea(monkeypatch: pytest.MonkeyPatch) -> None:
    d = load_description(TRIMULE_SPEC)
    clm = build_closed_loop_model(d)
    result = solve_model(clm, description_samples(d, samples=9))
    called: list[tuple[object, np.ndarray]] = []
    original = pin.rnea

    def recording(model, data, q, v, a):
        called.append((model, q.copy()))
        return original(model, data, q, v, a)

    monkeypatch.setattr(pin, "rnea", recording)
    seconds = rnea_loop_seconds(clm, result.q, result.v, result.a)
    assert isinstance(seconds, float) and seconds > 0.0
    assert len(called) == 9 and all(model is clm.model for model, _ in called)
    np.testing.assert_array_equal(np.array([q for _, q in called]), result.q)
    monkeypatch.setattr(pin, "rnea", original)
    assert rnea_loop_seconds(d, result.q, result.v, result.a) > 0.0  # from a description too
    with pytest.raises(ValueError, match="rnea_loop_seconds"):
        rnea_loop_seconds(clm, result.q[:, :3], result.v, result.a)


# ---- which error the first failing sample reports -------------------------------------------------
def _static(positions: np.ndarray) -> TaskSamples:
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    return TaskSamples(time_s=np.linspace(0.0, 1.0, len(positions)), position=positions,
                       velocity=np.zeros_like(positions), acceleration=np.zeros_like(positions))


def test_an_early_limit_is_reported_before_a_later_newton_failure() -> None:
    """The positions pass runs on past a joint limit (sample 31 of the large circle) and fails
    at a 10 km jump appended at the end; the limit, the earlier sample, is what is raised."""
    d = load_description(TRIMULE_SPEC)
    samples = sample_trajectory(circle(np.array([0.0, -1.35, 0.75]), 1.5, 2.0), 101)
    far = samples.position[-1] + np.array([0.0, 0.0, 1.0e4])
    longer = TaskSamples(np.r_[samples.time_s, 2.1], np.vstack([samples.position, far]),
                         np.vstack([samples.velocity, np.zeros(3)]), np.vstack([samples.acceleration, np.zeros(3)]))
    with pytest.raises(WorkspaceError) as info:
        solve(d, longer)
    assert info.value.sample == 31 and "limit" in str(info.value)
    with pytest.raises(WorkspaceError) as info:  # without limits: the jump
        solve(d, longer, check_joint_limits=False)
    assert info.value.sample == 101 and "did not converge" in str(info.value)


def test_within_a_sample_the_checks_keep_their_order(monkeypatch: pytest.MonkeyPatch) -> None:
    """At one sample, K's conditioning is checked before the residual floors, and the floors
    before [S J^T]'s conditioning, whatever pass computes them."""
    d = load_description(TRIMULE_SPEC)
    A = np.array([1.0, 0.0, 0.0])  # on the R1 axis: K singular at sample 0
    pose = trimule.inverse_kinematics(A)
    monkeypatch.setattr(kinematics, "POSITION_FLOOR", 0.0)  # every sample fails its position floor
    with pytest.raises(SingularityError, match="closure \\+ task Jacobian K") as singular:
        solve(d, _static(A), initial_positions=pose.joints)
    assert singular.value.sample == 0
    samples = sample_trajectory(circle(np.array([0.0, -0.145, 0.75]), 0.45, 2.0), 41)
    with pytest.raises(KinematicsError, match="closure position") as floor:
        solve(d, samples, condition_number_bound=10.0)  # [S J^T] past 10 from sample 0 on
    assert floor.value.sample == 0
    monkeypatch.setattr(kinematics, "POSITION_FLOOR", 1e-12)
    with pytest.raises(SingularityError, match=r"\[S J\^T\]") as actuation:
        solve(d, samples, condition_number_bound=10.0)
    assert actuation.value.sample == 0


def test_the_first_failure_keeps_the_earliest_sample_and_at_equal_samples_the_first_check() -> None:
    """The bookkeeping behind the order: checks offered in a sample's order; a later check at
    the same sample does not replace an earlier one, any check at an earlier sample does."""
    from pkm_dyn.pinocchio_model.solver import _FirstFailure

    first = _FirstFailure(10, None)
    first.offer(None)
    assert first.count == 10 and first.error is None
    limit = WorkspaceError(5, 0.5, "limit")
    first.offer(limit)
    first.offer(SingularityError(5, 0.5, "later check, same sample"))
    first.offer(SingularityError(7, 0.7, "later sample"))
    assert first.error is limit and first.count == 5
    first.raise_if_none_left()  # samples 0-4 are still to be checked
    earlier = KinematicsError(2, 0.2, "earlier sample")
    first.offer(earlier)
    assert first.error is earlier and first.count == 2
    first.offer(KinematicsError(0, 0.0, "first sample"))
    with pytest.raises(KinematicsError, match="first sample"):
        first.raise_if_none_left()


def test_views_that_do_not_follow_the_data_are_caught() -> None:
    """The joint loads read pin.Data through views; copies in their place (a binding that
    returns copies) are caught at the first checks and read afresh, and views that stop
    following later are an error."""
    from pkm_dyn.pinocchio_model.joint_loads import _Views

    clm = build_closed_loop_model(load_description(TRIMULE_SPEC))
    model = clm.model
    data = model.createData()
    rng = np.random.default_rng(2)
    views = _Views(data, model.njoints, "wrenches")
    views.flat = [view.copy() for view in views.flat]  # what a copying binding would give
    pin.rnea(model, data, clm.q_home, rng.standard_normal(model.nv), rng.standard_normal(model.nv))
    views.check()
    np.testing.assert_array_equal(views.read(), np.concatenate([data.f[j].vector for j in range(1, model.njoints)]))
    into = np.empty_like(views.read())
    views.into(into)
    np.testing.assert_array_equal(into, views.read())
    follows = _Views(data, model.njoints, "wrenches")
    follows.check()
    follows.check()
    follows.flat = [view.copy() for view in follows.flat]
    pin.rnea(model, data, clm.q_home, rng.standard_normal(model.nv), rng.standard_normal(model.nv))
    with pytest.raises(RuntimeError, match="stopped following"):
        follows.check()


def test_a_solve_through_copying_views_is_the_same(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every pass that reads pin.Data through views (closure position errors in the Newton
    evaluations, closure rates, joint placements, joint wrenches) gives the same numbers,
    bit for bit, when the views are copies (a binding that returns copies): each is caught at
    its first checks and read afresh."""
    from pkm_dyn.pinocchio_model import joint_loads

    description = load_description(TRIMULE_SPEC)
    clm = build_closed_loop_model(description)
    samples = description_samples(description, samples=40)
    live = solve(clm, samples)
    made: list[str] = []
    original = joint_loads._Views.__init__

    def copying(self, data, njoints: int, what: str) -> None:
        original(self, data, njoints, what)
        self.flat = [view.copy() for view in self.flat]
        made.append(what)

    monkeypatch.setattr(joint_loads._Views, "__init__", copying)
    copied = solve(clm, samples)
    assert {"closure positions", "closure rates", "placements", "wrenches"} <= set(made)
    for name in ("q", "v", "a", "lambda_"):
        np.testing.assert_array_equal(getattr(copied, name), getattr(live, name))
    np.testing.assert_array_equal(copied.forces.F_a, live.forces.F_a)
    np.testing.assert_array_equal(copied.reactions.wrench_K, live.reactions.wrench_K)


def test_the_newton_residual_is_below_the_tolerance_exactly_when_max_phi_is() -> None:
    """``evaluate`` returns max |phi| or, below the Newton tolerance, the cheaper |phi|_2: at a
    solved pose with one task coordinate offset by delta (so max |phi| = |delta| up to the
    pose's own ~1e-16 round-off), the residual is below the tolerance for delta at half the
    tolerance and equals max |phi| for deltas at twice it and far above it; a NaN stays NaN."""
    from pkm_dyn.pinocchio_model.kinematics import NEWTON_TOLERANCE, KinematicsWorkspace

    description = load_description(TRIMULE_SPEC)
    clm = build_closed_loop_model(description)
    samples = description_samples(description, samples=5)
    result = solve(clm, samples)
    workspace = KinematicsWorkspace(clm)
    q, x = result.q[2], samples.position[2]
    assert workspace.evaluate(q, x) < 1e-14  # the solution (to round-off)
    for delta in (0.5 * NEWTON_TOLERANCE, 2.0 * NEWTON_TOLERANCE, 1e-9, 1e-3):
        shifted = x.copy()
        shifted[0] += delta
        residual = workspace.evaluate(q, shifted)
        exact = float(np.abs(workspace.phi).max())
        assert abs(exact - delta) <= 1e-15, (delta, exact)
        assert (residual < NEWTON_TOLERANCE) == (exact < NEWTON_TOLERANCE), (delta, residual)
        if exact >= NEWTON_TOLERANCE:
            assert residual == exact
    shifted = x.copy()
    shifted[0] = np.nan
    assert np.isnan(workspace.evaluate(q, shifted))
