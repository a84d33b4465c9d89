"""The descriptions with angle task coordinates, each solver on its own: the spherical 3-RRR
(ZYX Euler angles) and the Gough-Stewart pose variant (position plus rotation vector).

Per solver: the task coordinates recomputed from its joint positions by an independent route
(Pinocchio's ``rpy`` / a test-local rotation log on a fresh Pinocchio model) equal the
trajectory; its joint rates and accelerations equal finite differences of its positions and rates
(so the task Jacobian rows and the acceleration drift of the angles are right); the power balance
``F_a . qdot_a = d/dt (kinetic + potential energy)`` holds. Then the spherical 3-RRR's own facts.
"""
from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from pkm_dyn import screw
from pkm_dyn.description import load_description
from pkm_dyn.pinocchio_model import build_closed_loop_model, solve_model
from pkm_dyn.screw.chains import compile_description
from pkm_dyn.screw.dynamics import PaperAssumptions, dynamic_bodies
from pkm_dyn.trajectory import description_samples, description_trajectory

from .conftest import assert_generated_text

ROOT = Path(__file__).resolve().parents[1]
SPECS = {
    "spherical_3rrr": ROOT / "urdf" / "spherical_3rrr" / "spherical_3rrr.yaml",
    "stewart_pose": ROOT / "urdf" / "stewart" / "stewart_pose.yaml",
}
NAMES = sorted(SPECS)
#: samples of the screw runs: a 4th-order difference at dt = T/800 has truncation dt^4 |x^(5)| / 30
#: ~ 1e-9 of the peak (T = 1.5-2 s, angular rates ~5 rad/s) and round-off 1e-13 / dt ~ 1e-10
SAMPLES = 801
#: half step of the Pinocchio stencils [s]: the spherical 3-RRR's roll runs at up to ~17 rad/s of
#: path frequency, so the central difference's truncation h^2/6 |x'''| ~ h^2/6 (17/s)^2 ~ 2e-8
#: of the peak; round-off (1e-13 of Newton) / h ~ 5e-9 of it
H_S = 2e-5


def _log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (angle < pi), test-local: angle from the trace, axis from R - R^T."""
    angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return w * (angle / np.sin(angle) if angle > 1e-8 else 1.0)


def task_from_urdf(name: str, description, model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Task coordinates at tree configuration ``q`` of a plain Pinocchio model of the URDF."""
    pin.framesForwardKinematics(model, data, q)
    if name == "spherical_3rrr":
        roll, pitch, yaw = pin.rpy.matrixToRpy(data.oMf[model.getFrameId("platform")].rotation)
        return np.array([yaw, pitch, roll])
    M = data.oMf[model.getFrameId("A")]
    return np.concatenate([M.translation, _log(M.rotation)])


def _q_of(model: pin.Model, description, values: np.ndarray) -> np.ndarray:
    q = pin.neutral(model)
    for name, value in zip(description.joint_order, values):
        q[model.joints[model.getJointId(name)].idx_q] = value
    return q


@pytest.fixture(scope="module")
def screw_runs():
    out = {}
    for name in NAMES:
        d = load_description(SPECS[name])
        samples = description_samples(d, samples=SAMPLES)
        out[name] = (d, samples, screw.solve(d, samples))
    return out


STENCIL_FRACTIONS = np.linspace(0.03, 0.97, 15)


@pytest.fixture(scope="module")
def pinocchio_runs():
    out = {}
    for name in NAMES:
        d = load_description(SPECS[name])
        trajectory = description_trajectory(d)
        times = (STENCIL_FRACTIONS[:, None] * trajectory.duration_s + np.array([-H_S, 0.0, H_S])[None, :]).ravel()
        samples = trajectory.evaluate(times)
        clm = build_closed_loop_model(d)
        out[name] = (d, samples, clm, solve_model(clm, samples))
    return out


# ---- the screw solver -------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_screw_positions_meet_the_task_by_an_independent_route(name: str, screw_runs) -> None:
    d, samples, result = screw_runs[name]
    model = pin.buildModelFromUrdf(d.urdf_path)
    data = model.createData()
    for k in range(0, samples.count, 40):
        x = task_from_urdf(name, d, model, data, _q_of(model, d, result.joint_positions[k]))
        # the position floor (1e-12) times a few: the independent log loses a digit near 0
        np.testing.assert_allclose(x, samples.position[k], rtol=0, atol=1e-11, err_msg=f"sample {k}")


@pytest.mark.parametrize("name", NAMES)
def test_screw_rates_and_accelerations_match_finite_differences(name: str, screw_runs) -> None:
    _, samples, result = screw_runs[name]
    dt = samples.time_s[1] - samples.time_s[0]

    def d1(x: np.ndarray) -> np.ndarray:
        return (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * dt)

    q, v, a = result.joint_positions, result.joint_velocities, result.joint_accelerations
    # 1e-6 of the peak: truncation and round-off of the difference ~1e-9 of it (SAMPLES); a missing
    # drift term of the angles is percent-level
    np.testing.assert_allclose(d1(q), v[2:-2], rtol=0, atol=1e-6 * np.abs(v).max())
    np.testing.assert_allclose(d1(v), a[2:-2], rtol=0, atol=1e-6 * np.abs(a).max())
    assert np.abs(v).max() > 0.5 and np.abs(a).max() > 1.0  # the motion is not trivial [rad/s, rad/s^2]


@pytest.mark.parametrize("name", NAMES)
def test_screw_power_balance(name: str, screw_runs) -> None:
    """F_a . qdot_a = d/dt (kinetic + potential energy), energies from the solver's own body
    twists and poses."""
    d, samples, result = screw_runs[name]
    model = compile_description(d)
    bodies, inertias = dynamic_bodies(model, PaperAssumptions.none())
    kinetic = 0.5 * np.einsum("nbi,bij,nbj->n", result.body_twists_L, inertias, result.body_twists_L)
    com_K = result.body_p_K + np.einsum("nbij,bj->nbi", result.body_R_K, np.array([b.com_m for b in bodies]))
    potential = -np.einsum("nbi,b,i->n", com_K, np.array([b.mass_kg for b in bodies]), d.gravity_m_s2)
    energy = kinetic + potential
    dt = samples.time_s[1] - samples.time_s[0]
    d_energy = (-energy[4:] + 8 * energy[3:-1] - 8 * energy[1:-3] + energy[:-4]) / (12 * dt)
    power = np.sum(result.forces.F_a * result.qdot[:, :d.dof], axis=1)[2:-2]
    peak = np.abs(power).max()
    assert peak > 0.5  # W: the motion does work
    # 4th-order truncation ~1e-9 of the peak (SAMPLES), energy round-off / (12 dt) ~ 1e-12 W;
    # a wrong acceleration term is percent-level
    np.testing.assert_allclose(power, d_energy, rtol=0.0, atol=1e-6 * peak)


# ---- the Pinocchio model ----------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_positions_meet_the_task_by_an_independent_route(name: str, pinocchio_runs) -> None:
    d, samples, clm, result = pinocchio_runs[name]
    model = pin.buildModelFromUrdf(d.urdf_path)
    data = model.createData()
    for k in range(samples.count):
        values = np.array([result.q[k][clm.model.joints[clm.model.getJointId(n)].idx_q] for n in d.joint_order])
        x = task_from_urdf(name, d, model, data, _q_of(model, d, values))
        np.testing.assert_allclose(x, samples.position[k], rtol=0, atol=1e-11, err_msg=f"sample {k}")


@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_rates_match_finite_differences(name: str, pinocchio_runs) -> None:
    _, _, clm, result = pinocchio_runs[name]
    q, v, a = result.q.reshape(-1, 3, clm.nq), result.v.reshape(-1, 3, clm.nv), result.a.reshape(-1, 3, clm.nv)
    fd_v = np.array([pin.difference(clm.model, qm, qp) / (2 * H_S) for qm, qp in zip(q[:, 0], q[:, 2])])
    fd_a = (v[:, 2] - v[:, 0]) / (2 * H_S)
    # 1e-6 of the peak: the central difference's error is ~2e-8 of it (H_S)
    np.testing.assert_allclose(fd_v, v[:, 1], rtol=0, atol=1e-6 * np.abs(v).max())
    np.testing.assert_allclose(fd_a, a[:, 1], rtol=0, atol=1e-6 * np.abs(a).max())


@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_power_balance(name: str, pinocchio_runs) -> None:
    _, _, clm, result = pinocchio_runs[name]
    data = clm.model.createData()
    energy = np.array([pin.computeKineticEnergy(clm.model, data, q, v) + pin.computePotentialEnergy(clm.model, data, q)
                       for q, v in zip(result.q, result.v)]).reshape(-1, 3)
    dE_dt = (energy[:, 2] - energy[:, 0]) / (2 * H_S)
    power = np.einsum("kj,kj->k", result.F_a, result.v[:, clm.actuated_v]).reshape(-1, 3)[:, 1]
    peak = np.abs(power).max()
    assert peak > 0.5  # W
    # central difference: truncation ~2e-8 of the peak (H_S), round-off 1e-16 |E| / h ~ 1e-11 W
    np.testing.assert_allclose(power, dE_dt, rtol=0, atol=1e-6 * peak)


# ---- the spherical 3-RRR itself -------------------------------------------------------------------
SPHERICAL = SPECS["spherical_3rrr"]


def test_spherical_committed_files_are_current() -> None:
    module = importlib.import_module("pkm_dyn.mechanisms.spherical_3rrr")
    for file_name, text in module.files().items():
        committed = (SPHERICAL.parent / file_name).read_text()
        assert_generated_text(committed, text, f"urdf/spherical_3rrr/{file_name} is stale: run python -m "
                                               "pkm_dyn.mechanisms.spherical_3rrr urdf/spherical_3rrr")


def test_stewart_pose_committed_file_is_current() -> None:
    module = importlib.import_module("pkm_dyn.mechanisms.stewart")
    assert_generated_text(SPECS["stewart_pose"].read_text(), module.files()["stewart_pose.yaml"],
                          "run python -m pkm_dyn.mechanisms.stewart urdf/stewart")


def test_spherical_every_axis_passes_through_the_centre() -> None:
    """At random configurations of the open tree, every joint axis line passes through O."""
    d = load_description(SPHERICAL)
    model = pin.buildModelFromUrdf(d.urdf_path)
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = _q_of(model, d, rng.uniform(-1.0, 1.0, len(d.joint_order)) * np.array(
            [0.0 if "_T" in n else 1.0 for n in d.joint_order]))
        pin.forwardKinematics(model, data, q)
        for jid in range(1, model.njoints):
            if "_T" not in model.names[jid]:
                # every joint origin is written as exactly 0 and rotations keep 0 exact: any offset
                # (the URDF's digits are 1e-16) shows
                assert np.linalg.norm(data.oMi[jid].translation) < 1e-15, model.names[jid]


def test_spherical_moves_in_pure_rotation_with_idle_floats(screw_runs) -> None:
    d, _, result = screw_runs["spherical_3rrr"]
    floats = [k for k, n in enumerate(result.joint_names) if "_T" in n]
    assert len(floats) == 6
    # the floats stay at zero (to the position floor): the description moves as the real 3-RRR
    assert np.abs(result.joint_positions[:, floats]).max() < 1e-12
    assert np.abs(result.platform_twist_K[:, :3]).max() < 1e-12  # v of the centre [m/s]
    assert np.abs(result.platform_twist_K[:, 3:]).max() > 1.0  # rad/s: it does rotate


def test_spherical_trajectory_is_well_conditioned(screw_runs, pinocchio_runs) -> None:
    """Far from singularities: W, every J_i and the task matrix stay within a factor 2 of
    isotropic (measured: at most 1.7) and so does Pinocchio's closure + task Jacobian."""
    _, _, result = screw_runs["spherical_3rrr"]
    assert result.condition_W.max() < 2.0 and result.condition_J.max() < 2.0 and result.condition_task.max() < 2.0
    _, _, _, pin_result = pinocchio_runs["spherical_3rrr"]
    assert pin_result.residuals.condition_kinematics.max() < 10.0


def test_spherical_inertias_read_back_by_yourdfpy() -> None:
    module = importlib.import_module("pkm_dyn.mechanisms.spherical_3rrr")
    robot = yourdfpy.URDF.load(str(SPHERICAL.with_suffix(".urdf")), build_scene_graph=False, load_meshes=False)
    bodies = module.bodies()
    massive = {n for n, link in robot.link_map.items() if link.inertial is not None and link.inertial.mass > 0.0}
    assert massive == set(bodies)
    for link_name, body in bodies.items():
        inertial = robot.link_map[link_name].inertial
        np.testing.assert_allclose(inertial.mass, body.mass_kg, rtol=1e-15)
        np.testing.assert_allclose(inertial.inertia, body.inertia, rtol=1e-15, atol=0)
        body.check(link_name)
        gyration = np.sqrt(np.linalg.eigvalsh(body.inertia) / body.mass_kg)
        # arcs of 0.09-0.12 m radius and a camera of a few cm: radii of gyration 1 mm .. 0.2 m
        assert np.all(gyration > 0.001) and np.all(gyration < 0.2), f"{link_name}: {gyration} m"


def test_spherical_constraint_force_holds_the_platform(screw_runs) -> None:
    """F_c is the force limb 1 exerts on the platform at O (K axes): it equals the platform's
    mass times (its centre of mass's acceleration minus gravity), by Newton's law on the platform
    alone (limbs 2, 3 transmit only couples through their floats)."""
    d, _, result = screw_runs["spherical_3rrr"]
    platform = result.body_names.index("platform")
    inertial = d.links["platform"].inertial
    R = result.body_R_K[:, platform]
    omega = result.platform_twist_K[:, 3:]
    alpha = result.platform_accelerator_K[:, 3:]
    c = np.einsum("nij,j->ni", R, inertial.com_m)
    a_com = np.cross(alpha, c) + np.cross(omega, np.cross(omega, c))
    expected = inertial.mass_kg * (a_com - d.gravity_m_s2)
    # round-off of forces of a few N (exact-level solves)
    np.testing.assert_allclose(result.forces.F_c, expected, rtol=0, atol=1e-10)


@pytest.mark.parametrize("turns", [1, -2])
def test_yaw_targets_a_whole_turn_away_give_the_same_motion(turns: int) -> None:
    """Periodic angles are taken modulo 2 pi: the spherical 3-RRR's trajectory with its yaw
    shifted by whole turns (targets beyond pi) solves on both solvers to the same forces, starting
    from the same home (not after a detour of whole turns)."""
    from pkm_dyn.pinocchio_model import solve as pin_solve
    from pkm_dyn.trajectory import TaskSamples

    d = load_description(SPHERICAL)
    samples = description_samples(d, samples=61)
    shifted = TaskSamples(samples.time_s, samples.position + np.array([2 * np.pi * turns, 0.0, 0.0]),
                          samples.velocity, samples.acceleration)
    for solver in (screw.solve, pin_solve):
        plain, moved = solver(d, samples).forces, solver(d, shifted).forces
        # round-off of torques of ~0.5 N m through a solve whose targets differ by 2 pi k
        np.testing.assert_allclose(moved.F_a, plain.F_a, rtol=0, atol=1e-12)
        np.testing.assert_allclose(moved.F_c, plain.F_c, rtol=0, atol=1e-11)


def test_pinocchio_continuation_starts_from_home_angles_near_the_target() -> None:
    """The Pinocchio model's continuation from home (when the first sample is not reached by a
    quick Newton) starts from home's task coordinates taken within pi of the first target."""
    from pkm_dyn.pinocchio_model.kinematics import KinematicsWorkspace

    d = load_description(SPHERICAL)
    clm = build_closed_loop_model(d)
    kin = KinematicsWorkspace(clm)
    home = kin.task_values(clm.q_home)
    # the home is the trajectory's start, assembled to 1e-14 and closed by Pinocchio to 1e-13
    np.testing.assert_allclose(home, [0.0, 0.35, 0.0], rtol=0, atol=1e-12)
    near = kin.task_values(clm.q_home, near=np.array([2 * np.pi + 0.1, 0.0, -2 * np.pi]))
    np.testing.assert_allclose(near, [2 * np.pi, 0.35, -2 * np.pi], rtol=0, atol=1e-12)


def test_a_trajectory_into_gimbal_lock_exits_2_naming_the_sample(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Pitch driven to 89.7 deg (|cos| < EULER_SINGULARITY_MARGIN): one clean line naming the
    sample, the coordinate and the singularity, exit status 2, no report."""
    import shutil

    from pkm_dyn.cli import main

    from .conftest import edit

    shutil.copytree(SPHERICAL.parent, tmp_path / "s")
    spec = tmp_path / "s" / SPHERICAL.name
    # pitch = 0.958 - 0.608 cos(psi): from the home's 0.35 rad up to 1.566 rad and back
    edit(spec, "  center: [0.0, 0.0, 0.0]\n  amplitude: [0.45, 0.35, 0.35]",
         "  center: [0.0, 0.958, 0.0]\n  amplitude: [0.0, 0.608, 0.0]")
    edit(spec, "phase_rad: [0.0, 1.5707963267948966, 0.0]", "phase_rad: [0.0, -1.5707963267948966, 0.0]")
    assert main(["validate", str(spec), "--out", str(tmp_path / "out"), "--samples", "101", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pkm-dyn: error:" in err and "sample" in err and "gimbal lock" in err and "'yaw'" in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out" / "report.md").exists()
    # and each solver on its own (the harness runs the Pinocchio model first)
    from pkm_dyn.errors import SingularityError
    from pkm_dyn.pinocchio_model import solve as pin_solve

    d = load_description(spec)
    for solver in (screw.solve, pin_solve):
        with pytest.raises(SingularityError, match="'yaw': ZYX angles are at gimbal lock"):
            solver(d, description_samples(d, samples=101))
