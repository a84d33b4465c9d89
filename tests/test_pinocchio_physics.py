"""Physics the Pinocchio closed-loop solver must obey, each checked by an independent route:
closed-form kinematics, finite differences, energy, forward dynamics, statics with the
generalized Jacobian of docs/method.md, and the mirror symmetry of the TriMule."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from pkm_dyn.description import load_description
from pkm_dyn.mechanisms import trimule
from pkm_dyn.pinocchio_model import build_closed_loop_model, solve, solve_model
from pkm_dyn.trajectory import TaskSamples, description_samples, description_trajectory

from .conftest import TRIMULE_DIR

STEMS = ["trimule", "trimule_shared_frame", "trimule_full"]
#: central-difference half step [s]: truncation h^2/6 |E'''| ~ 1e-9 of the peak power for a 2 s
#: cycloidal motion, round-off (1e-16 |E| + 1e-13 m of Newton) / h ~ 1e-9 of it as well.
H_S = 1e-4
#: times of the finite-difference stencils, away from the rest-to-rest ends [s]
STENCIL_TIMES = np.linspace(0.05, 1.95, 25)


def _description(stem: str):
    return load_description(TRIMULE_DIR / f"{stem}.yaml")


def _stencil_samples(description) -> TaskSamples:
    """Samples at t - h, t, t + h for each stencil time (monotone, so Newton warm-starts)."""
    times = (STENCIL_TIMES[:, None] + np.array([-H_S, 0.0, H_S])[None, :]).ravel()
    return description_trajectory(description).evaluate(times)


@pytest.fixture(scope="module")
def trajectory_results():
    """Each variant solved along its own trajectory (modest sample count)."""
    return {stem: solve(_description(stem), description_samples(_description(stem), samples=201)) for stem in STEMS}


@pytest.fixture(scope="module")
def stencil_results():
    out = {}
    for stem in STEMS:
        d = _description(stem)
        clm = build_closed_loop_model(d)
        out[stem] = (clm, solve_model(clm, _stencil_samples(d)))
    return out


# ---- kinematics ------------------------------------------------------------------------------
def test_paper_model_joints_equal_the_closed_form_inverse_kinematics(trajectory_results) -> None:
    result = trajectory_results["trimule"]
    samples = description_samples(_description("trimule"), samples=201)
    for k in range(0, samples.count, 20):
        pose = trimule.inverse_kinematics(samples.position[k])
        for name, value in pose.joints.items():
            # Newton stops at 1e-13 m residuals; joint values follow within a small multiple
            np.testing.assert_allclose(result.joint(name)[0][k], value, rtol=0, atol=1e-11, err_msg=f"{name} at {k}")


@pytest.mark.parametrize("stem", STEMS)
def test_closure_frames_stay_closed_along_the_trajectory(stem: str, trajectory_results) -> None:
    """Recompute every closure from q with plain forward kinematics (not the constraint models)."""
    d = _description(stem)
    result = trajectory_results[stem]
    model = pin.buildModelFromUrdf(d.urdf_path)
    data = model.createData()
    worst_gap = worst_angle = 0.0
    for q in result.q:
        pin.framesForwardKinematics(model, data, q)
        for closure in d.closures.values():
            M1 = data.oMf[model.getFrameId(closure.frame1, pin.FrameType.BODY)]
            M2 = data.oMf[model.getFrameId(closure.frame2, pin.FrameType.BODY)]
            worst_gap = max(worst_gap, float(np.linalg.norm(M1.translation - M2.translation)))
            if closure.type == "weld":
                worst_angle = max(worst_angle, float(np.linalg.norm(pin.log3(M1.rotation.T @ M2.rotation))))
    assert worst_gap < 1e-12  # the closure position floor of pinocchio_model.kinematics [m]
    assert worst_angle < 1e-12  # same floor on weld rotations [rad]
    R = result.residuals
    assert R.closure_position.max() < 1e-12
    assert R.closure_velocity.max() < 1e-10
    assert R.closure_acceleration.max() < 1e-8
    # the task is met: A follows Eq. (11)
    samples = description_samples(d, samples=201)
    frame = model.getFrameId("A", pin.FrameType.BODY)
    for k in range(0, samples.count, 10):
        pin.framesForwardKinematics(model, data, result.q[k])
        np.testing.assert_allclose(data.oMf[frame].translation, samples.position[k], rtol=0, atol=1e-12)


@pytest.mark.parametrize("stem", STEMS)
def test_rates_match_finite_differences_of_positions(stem: str, stencil_results) -> None:
    clm, result = stencil_results[stem]
    q, v, a = result.q.reshape(-1, 3, clm.nq), result.v.reshape(-1, 3, clm.nv), result.a.reshape(-1, 3, clm.nv)
    fd_v = np.array([pin.difference(clm.model, qm, qp) / (2 * H_S) for qm, qp in zip(q[:, 0], q[:, 2])])
    fd_a = (v[:, 2] - v[:, 0]) / (2 * H_S)
    # truncation h^2/6 |q'''| ~ 1e-8 * scale, round-off 1e-13 / h = 1e-9: 1e-6 of the peak is safe
    np.testing.assert_allclose(fd_v, v[:, 1], rtol=0, atol=1e-6 * np.abs(v).max())
    np.testing.assert_allclose(fd_a, a[:, 1], rtol=0, atol=1e-6 * np.abs(a).max())


# ---- dynamics --------------------------------------------------------------------------------
@pytest.mark.parametrize("stem", STEMS)
def test_power_balance(stem: str, stencil_results) -> None:
    """F_a . qdot_a = d/dt (kinetic + potential energy), energies by Pinocchio (armature included
    in its kinetic energy), derivative by central differences."""
    clm, result = stencil_results[stem]
    data = clm.model.createData()
    energy = np.array([pin.computeKineticEnergy(clm.model, data, q, v) + pin.computePotentialEnergy(clm.model, data, q)
                       for q, v in zip(result.q, result.v)]).reshape(-1, 3)
    dE_dt = (energy[:, 2] - energy[:, 0]) / (2 * H_S)
    power = np.einsum("kj,kj->k", result.F_a, result.v[:, clm.actuated_v]).reshape(-1, 3)[:, 1]
    peak = np.abs(power).max()
    assert peak > 100.0  # the test means something: the motion does work [W]
    np.testing.assert_allclose(power, dE_dt, rtol=0, atol=1e-6 * peak)


@pytest.fixture(scope="module")
def paper_model():
    return build_closed_loop_model(_description("trimule"))


@pytest.mark.parametrize("duration_s", [1e-3, 1e-6])
def test_a_very_fast_trajectory_solves_and_keeps_the_power_balance(duration_s: float, paper_model) -> None:
    """The TriMule circle run in 1 ms or 1 us: the same path, rates (2 s / T) and (2 s / T)^2
    times larger. Nothing is singular, so it must solve (the residual floors scale with the
    motion); the forces are huge but finite, and the power balance holds relative to the peak."""
    clm = paper_model
    d = clm.description
    fast = solve_model(clm, description_samples(d, duration_s=duration_s))
    assert np.all(np.isfinite(fast.F_a)) and np.all(np.isfinite(fast.F_c))
    # time scaling: the inertial part of F_a (everything but the static, gravity part at the same
    # pose) grows exactly as (2 s / T)^2; an independent check of the fast solve's magnitude
    slow = solve_model(clm, description_samples(d))
    positions = slow.forces.time_s.size
    static = solve_model(clm, TaskSamples(time_s=np.arange(positions, dtype=float),
                                          position=description_samples(d).position,
                                          velocity=np.zeros((positions, 3)), acceleration=np.zeros((positions, 3))))
    ratio = (2.0 / duration_s) ** 2
    np.testing.assert_allclose(fast.F_a - static.F_a, ratio * (slow.F_a - static.F_a), rtol=0,
                               atol=1e-12 * np.abs(fast.F_a).max())  # round-off of three solves: 3e-14 measured
    assert np.abs(fast.F_a).max() > 1e3 * ratio  # [N]: the inertial forces dominate
    # power balance on stencils scaled with the duration (same relative step as H_S for 2 s)
    h = H_S * duration_s / 2.0
    times = (STENCIL_TIMES[:, None] * duration_s / 2.0 + np.array([-h, 0.0, h])[None, :]).ravel()
    result = solve_model(clm, description_trajectory(d, duration_s).evaluate(times))
    data = clm.model.createData()
    energy = np.array([pin.computeKineticEnergy(clm.model, data, q, v) + pin.computePotentialEnergy(clm.model, data, q)
                       for q, v in zip(result.q, result.v)]).reshape(-1, 3)
    stencil = times.reshape(-1, 3)
    dE_dt = (energy[:, 2] - energy[:, 0]) / (stencil[:, 2] - stencil[:, 0])  # the times as rounded
    power = np.einsum("kj,kj->k", result.F_a, result.v[:, clm.actuated_v]).reshape(-1, 3)[:, 1]
    peak = np.abs(power).max()
    assert np.isfinite(peak) and peak > 100.0 * ratio  # [W]
    np.testing.assert_allclose(power, dE_dt, rtol=0, atol=1e-6 * peak)  # power balance to 1e-6 of peak: round-off of E finite differences


def _legacy_constraints(clm):
    """The closures as legacy RigidConstraintModels (what constraintDynamics accepts)."""
    models = pin.StdVec_RigidConstraintModel()
    d = clm.description
    for closure in d.closures.values():
        f1 = clm.model.frames[clm.model.getFrameId(closure.frame1, pin.FrameType.BODY)]
        f2 = clm.model.frames[clm.model.getFrameId(closure.frame2, pin.FrameType.BODY)]
        kind = pin.ContactType.CONTACT_3D if closure.type == "point" else pin.ContactType.CONTACT_6D
        models.append(pin.RigidConstraintModel(kind, clm.model, f1.parentJoint, f1.placement, f2.parentJoint,
                                               f2.placement, pin.ReferenceFrame.LOCAL))
    datas = pin.StdVec_RigidConstraintData()
    for cm in models:
        datas.append(cm.createData())
    return models, datas


@pytest.mark.parametrize("stem", STEMS)
def test_forward_replay_reproduces_the_prescribed_accelerations(stem: str, stencil_results) -> None:
    """constraintDynamics (Pinocchio's proximal closed-loop forward dynamics) under tau = S F_a."""
    clm, result = stencil_results[stem]
    model = clm.model
    data = model.createData()
    models, datas = _legacy_constraints(clm)
    pin.initConstraintDynamics(model, data, models, datas)
    # mu = 1e-8 with enough iterations: exact for redundant closures too (docs/method.md, "Pinocchio closed-loop API");
    # accuracy 1e-13 on the constraint residual
    settings = pin.ProximalSettings(1e-13, 1e-8, 200)
    scale = np.abs(result.a).max()
    for k in range(1, result.q.shape[0], 3):
        tau = clm.selection @ result.F_a[k]
        ddq = pin.constraintDynamics(model, data, result.q[k], result.v[k], tau, models, datas, settings)
        np.testing.assert_allclose(ddq, result.a[k], rtol=0, atol=1e-9 * scale, err_msg=f"sample {k}")


@pytest.mark.parametrize("stem", ["trimule", "trimule_full"])
def test_forward_dynamics_with_J_and_gamma_agrees(stem: str, stencil_results) -> None:
    """pin.forwardDynamics with the PointAnchor/FrameAnchor J and gamma (exact KKT, determinate
    models only: with redundant rows its KKT matrix is singular)."""
    clm, result = stencil_results[stem]
    model = clm.model
    data = model.createData()
    cdatas = pin.StdVec_ConstraintData()
    for index in range(len(clm.constraint_models)):
        cdatas.append(clm.constraint_models[index].createData())
    cms = [clm.constraint_models[i].extract() for i in range(len(clm.constraint_models))]
    cds = [cdatas[i].extract() for i in range(len(cdatas))]
    scale = np.abs(result.a).max()
    for k in range(1, result.q.shape[0], 3):
        q, v = result.q[k], result.v[k]
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        for cm, cd in zip(cms, cds):
            cm.calc(model, data, cd)
        J = pin.getConstraintsJacobian(model, data, clm.constraint_models, cdatas)
        gamma = np.concatenate([cd.constraint_acceleration_error for cd in cds])
        ddq = pin.forwardDynamics(model, data, q, v, clm.selection @ result.F_a[k], J, gamma, 0.0)
        np.testing.assert_allclose(ddq, result.a[k], rtol=0, atol=1e-9 * scale, err_msg=f"sample {k}")


@pytest.mark.parametrize("stem", STEMS)
def test_platform_wrench_has_no_component_along_its_parent_joint(stem: str, trajectory_results) -> None:
    """The wrench limb 4 transmits into the platform through the passive P4 (axis s along OA)
    does no work on P4's unit twist (s; 0) at A."""
    result = trajectory_results[stem]
    samples = description_samples(_description(stem), samples=201)
    s = samples.position / np.linalg.norm(samples.position, axis=1, keepdims=True)  # closed form: s = OA/|OA|
    along = np.einsum("kj,kj->k", result.wrench_tree_A_K[:, :3], s)
    scale = np.abs(result.wrench_tree_A_K[:, :3]).max()
    assert scale > 100.0  # [N]: the wrench itself is not negligible
    np.testing.assert_allclose(along, 0.0, atol=1e-12 * scale)  # round-off of a 12x12 solve


@pytest.mark.parametrize("stem", STEMS)
def test_passive_joints_carry_no_generalized_force(stem: str, trajectory_results) -> None:
    """rnea with the closure forces in fext leaves only the actuator forces (kkt and fext
    residuals): the lambda convention is right, for point and weld closures alike."""
    result = trajectory_results[stem]
    scale = np.abs(result.F_a).max()
    assert result.residuals.kkt.max() < 1e-12 * scale
    assert result.residuals.fext.max() < 1e-12 * scale


def test_armature_adds_reflected_inertia_times_actuator_acceleration() -> None:
    """F_a(armature) - F_a(none) = armature * qddot_a: the reflected inertia acts on its joint only."""
    d = _description("trimule_full")
    samples = description_samples(d, samples=41)
    with_armature = solve(d, samples, use_armature=True)
    without = solve(d, samples, use_armature=False)
    armature = np.array([d.armature[name] for name in d.actuated_joints])
    qdd_a = np.array([with_armature.joint(name)[2] for name in d.actuated_joints]).T
    np.testing.assert_allclose(with_armature.a, without.a, rtol=0, atol=1e-12)  # kinematics unchanged
    np.testing.assert_allclose(with_armature.F_a - without.F_a, armature * qdd_a, rtol=0,
                               atol=1e-10 * np.abs(with_armature.F_a).max())
    assert np.abs(armature * qdd_a).max() > 1.0  # [N]: the effect is visible


def test_mirror_symmetry_of_actuator_forces(trajectory_results) -> None:
    """x -> -x swaps limbs 2 and 3 and reverses the circle in time; inverse dynamics is even in v."""
    F = trajectory_results["trimule"].F_a
    scale = np.abs(F).max()
    np.testing.assert_allclose(F[::-1, 1], F[:, 2], rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(F[::-1, 0], F[:, 0], rtol=0, atol=1e-10 * scale)


# ---- statics with the generalized Jacobian (docs/method.md) ---------------------------------------
def _massless_limbs_copy(tmp_path: Path, stem: str) -> Path:
    """A copy of a TriMule variant whose links are all massless except the platform."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(TRIMULE_DIR / f"{stem}.urdf")
    for link in tree.getroot().iter("link"):
        inertial = link.find("inertial")
        if inertial is not None and link.get("name") != "platform":
            link.remove(inertial)
    tree.write(tmp_path / f"{stem}_massless.urdf")
    sidecar = yaml.safe_load((TRIMULE_DIR / f"{stem}.yaml").read_text())
    sidecar["urdf"] = f"{stem}_massless.urdf"
    sidecar.pop("body_owners", None)  # no massive body left on a shared chain
    path = tmp_path / f"{stem}_massless.yaml"
    path.write_text(yaml.safe_dump(sidecar))
    return path


def _generalized_jacobian(A: np.ndarray) -> np.ndarray:
    """W of docs/method.md at platform position A, from the closed-form geometry: columns are the
    unit actuation wrenches (force along u_i through A_i) and limb 4's unit constraint wrenches
    (rows 4-6 of J_4^-1, J_4 = [R1, R2, P4, Mc, Fs2, Fn] at A in K)."""
    pose = trimule.inverse_kinematics(A)
    R = pose.R_platform
    x = np.array([1.0, 0.0, 0.0])
    s2 = trimule.rot_x(pose.alpha_rad) @ np.array([0.0, 1.0, 0.0])
    s = R @ np.array([0.0, 0.0, 1.0])
    c = np.cross(x, s2) / np.linalg.norm(np.cross(x, s2))
    n = np.cross(s2, s)
    O = np.zeros(3)

    def revolute(axis: np.ndarray, point: np.ndarray) -> np.ndarray:
        return np.concatenate([np.cross(point - A, axis), axis])

    def prismatic(axis: np.ndarray) -> np.ndarray:
        return np.concatenate([axis, np.zeros(3)])

    J4 = np.column_stack([revolute(x, O), revolute(s2, O), prismatic(s), revolute(c, O), prismatic(s2), prismatic(n)])
    constraint_wrenches = np.linalg.inv(J4)[3:].T
    actuation = []
    for i in (1, 2, 3):
        Ai = A + R @ trimule.A_OFFSETS_M[i]
        u = pose.limb_dirs[i]
        actuation.append(np.concatenate([u, np.cross(Ai - A, u)]))
    return np.column_stack(actuation + [constraint_wrenches])


def test_statics_with_massless_limbs_match_the_generalized_jacobian(tmp_path: Path) -> None:
    d = load_description(_massless_limbs_copy(tmp_path, "trimule"))
    positions = description_samples(d, samples=9).position
    samples = TaskSamples(time_s=np.arange(len(positions), dtype=float), position=positions,
                          velocity=np.zeros_like(positions), acceleration=np.zeros_like(positions))
    result = solve(d, samples)
    m_p = d.links["platform"].inertial.mass_kg
    g = np.array(d.gravity_m_s2)
    for k, A in enumerate(positions):
        R = trimule.inverse_kinematics(A).R_platform
        com = A + R @ np.array(trimule.PLATFORM.com_m)
        gravity_A = np.concatenate([m_p * g, np.cross(com - A, m_p * g)])
        W = _generalized_jacobian(A)
        F = np.concatenate([result.F_a[k], result.F_c[k]])
        # W F balances the weight: the actuators and limb 4's constraints hold the platform
        np.testing.assert_allclose(W @ F, -gravity_A, rtol=0, atol=1e-9 * m_p * 9.81, err_msg=f"pose {k}")
    assert np.abs(result.F_c).max() > 1.0  # the constraint part is exercised [N, N m]


# ---- the shared-frame (physical) topology ----------------------------------------------------
def test_shared_frame_actuator_forces_equal_the_paper_model(trajectory_results) -> None:
    paper, shared = trajectory_results["trimule"], trajectory_results["trimule_shared_frame"]
    scale = np.abs(paper.F_a).max()
    np.testing.assert_allclose(shared.F_a, paper.F_a, rtol=0, atol=1e-12 * scale)  # round-off of two solves
    # Fn (along n = s2 x s) is determinate and the same in both models
    k = paper.forces.constraint_names.index("Fn")
    np.testing.assert_allclose(shared.F_c[:, k], paper.F_c[:, k], rtol=0, atol=1e-12 * scale)


def test_shared_frame_reports_the_indeterminate_rows(trajectory_results) -> None:
    paper, shared = trajectory_results["trimule"], trajectory_results["trimule_shared_frame"]
    assert paper.indeterminate == () and paper.indeterminate_constraints == ()
    assert paper.is_determinate
    assert shared.indeterminate == ("S2.fx", "S3.fx")
    assert shared.indeterminate_constraints == ("Mc", "Fs2")
    assert "S2.fx" in shared.indeterminacy_note and "Mc" in shared.indeterminacy_note
    # the minimum-norm choice puts no force along the null direction
    for label in shared.indeterminate:
        np.testing.assert_allclose(shared.lambda_[:, shared.lambda_labels.index(label)], 0.0, atol=1e-9)
    # while the paper model's own R1 revolutes do carry a force along s2 there
    assert np.abs(paper.lambda_[:, paper.lambda_labels.index("S2.fx")]).max() > 10.0
    # and F_c components Mc, Fs2 differ between the two modelling choices
    for name in ("Mc", "Fs2"):
        k = paper.forces.constraint_names.index(name)
        assert np.abs(paper.F_c[:, k] - shared.F_c[:, k]).max() > 10.0


def test_shared_frame_null_direction_is_the_force_along_s2() -> None:
    """Independently of the solver: at a closed pose, the closure Jacobian of S2/S3 has a zero
    row along the rod frame's x axis, which is s2 = Rx(alpha) y (a force along s2 does no work
    on any motion of the shared-frame mechanism)."""
    d = _description("trimule_shared_frame")
    clm = build_closed_loop_model(d)
    result = solve_model(clm, description_samples(d, samples=5))
    model, data = clm.model, clm.model.createData()
    cdatas = pin.StdVec_ConstraintData()
    for index in range(len(clm.constraint_models)):
        cdatas.append(clm.constraint_models[index].createData())
    for k, q in enumerate(result.q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for index in range(len(clm.constraint_models)):
            clm.constraint_models[index].extract().calc(model, data, cdatas[index].extract())
        J = pin.getConstraintsJacobian(model, data, clm.constraint_models, cdatas)
        alpha = result.joint("R1")[0][k]
        s2 = trimule.rot_x(alpha) @ np.array([0.0, 1.0, 0.0])
        for label in ("S2.fx", "S3.fx"):
            np.testing.assert_allclose(J[clm.lambda_labels.index(label)], 0.0, atol=1e-14)
            rod = model.getFrameId(f"L{label[1]}_S_rod", pin.FrameType.BODY)
            np.testing.assert_allclose(data.oMf[rod].rotation[:, 0], s2, atol=1e-12)
        assert np.linalg.matrix_rank(np.delete(J, [clm.lambda_labels.index("S2.fx"), clm.lambda_labels.index("S3.fx")], axis=0)) == 7
