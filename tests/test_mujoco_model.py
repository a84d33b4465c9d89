"""The MuJoCo engine on its own: its reading of the URDF (masses, inertias, frames), the mass
floor's effect, its closure rows against MuJoCo's own equality rows, power balance of its F_a,
and its soft-constraint answer. The three-way comparison is in test_three_engines.py."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pkm_dyn.description import link_placements, load_description  # noqa: E402
from pkm_dyn.mujoco_model import MASS_FLOOR_KG, build_mujoco_model, inertia_mismatches, solve, urdf_for_mujoco  # noqa: E402
from pkm_dyn.mujoco_model.kinematics import MujocoKinematicsWorkspace  # noqa: E402
from pkm_dyn.mujoco_model.solver import home_qpos  # noqa: E402
from pkm_dyn.trajectory import description_samples, description_trajectory  # noqa: E402

from .conftest import REPO  # noqa: E402

ALL_SPECS = sorted(str(p.relative_to(REPO)) for p in (REPO / "urdf").glob("*/*.yaml"))
#: every shipped description, the ones with angle task coordinates (the spherical 3-RRR, the
#: Stewart pose variant) included: MuJoCo's side implements the three kinds (pkm_dyn/mujoco_model/task.py)
SPECS = ALL_SPECS


def test_the_angle_descriptions_are_among_the_specs() -> None:
    kinds = {s: {t.kind for t in load_description(REPO / s).task_coordinates} for s in SPECS}
    assert kinds["urdf/spherical_3rrr/spherical_3rrr.yaml"] == {"euler"}
    assert "rotation" in kinds["urdf/stewart/stewart_pose.yaml"]


@pytest.fixture(scope="module", params=SPECS)
def built(request: pytest.FixtureRequest):
    description = load_description(REPO / request.param)
    return description, build_mujoco_model(description)


def test_masses_and_inertias_equal_the_description(built) -> None:
    _, mm = built
    assert inertia_mismatches(mm) == []


def test_a_changed_inertia_is_caught(trimule_copy: Path) -> None:
    """The mass check is not blind: a URDF tensor that MuJoCo reads is compared entry by entry."""
    description = load_description(trimule_copy / "trimule.yaml")
    mm = build_mujoco_model(description)
    body = mm.spec.body("sleeve")
    body.fullinertia = np.array(body.fullinertia) * (1.0 + 1e-9)  # the URDF tensor as MuJoCo read it
    changed = type(mm)(**{**mm.__dict__, "model": mm.spec.compile()})
    assert any(line.startswith("sleeve: MuJoCo inertia") for line in inertia_mismatches(changed))


def test_body_frames_equal_the_description_at_home(built) -> None:
    """MuJoCo's own reading of the URDF origins and axes puts every link where pkm-dyn's loader
    does (1e-12 m: round-off of chained transforms of order 1 m)."""
    description, mm = built
    data = mujoco.MjData(mm.model)
    data.qpos[:] = mm.qpos_from_positions(description.home)
    mujoco.mj_kinematics(mm.model, data)
    placements = link_placements(description.base_link, description.joints, description.home)
    for link, T in placements.items():
        bid = mujoco.mj_name2id(mm.model, mujoco.mjtObj.mjOBJ_BODY, link)
        assert np.max(np.abs(data.xpos[bid] - T[:3, 3])) < 1e-12, link
        assert np.max(np.abs(data.xmat[bid].reshape(3, 3) - T[:3, :3])) < 1e-12, link


def test_compiler_block_in_memory_only(trimule_copy: Path) -> None:
    urdf = trimule_copy / "trimule.urdf"
    before = hashlib.sha256(urdf.read_bytes()).hexdigest()
    description = load_description(trimule_copy / "trimule.yaml")
    text = urdf_for_mujoco(description)
    for attribute in ('fusestatic="false"', 'inertiafromgeom="false"', 'balanceinertia="false"'):
        assert attribute in text
    mm = build_mujoco_model(description)
    assert hashlib.sha256(urdf.read_bytes()).hexdigest() == before
    # fusestatic off: the fixed frames (A, the S centres) are bodies of their own
    assert mujoco.mj_name2id(mm.model, mujoco.mjtObj.mjOBJ_BODY, "platform_S1") >= 0
    assert set(mm.floored_bodies) == {"L2_base", "L3_base"}  # the massless moving links


def test_massive_root_link_gets_no_free_joint(trimule_copy: Path) -> None:
    """MuJoCo's URDF parser can give a root link with mass a free joint (its source does unless
    the URDF is read as static; mujoco 4.0.1's from_string does not, so this guards the model
    against a parser that does); the description's base is fixed, so the model has none."""
    urdf = trimule_copy / "trimule.urdf"
    text = urdf.read_text()
    text = text.replace('<link name="base"/>', '<link name="base"><inertial><origin xyz="0 0 0" rpy="0 0 0"/>'
                        '<mass value="50"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>')
    urdf.write_text(text)
    mm = build_mujoco_model(load_description(trimule_copy / "trimule.yaml"))
    assert mm.model.nv == 12 and not any(mm.model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)


def _trimule_samples(count: int = 9):
    description = load_description(REPO / "urdf/trimule/trimule.yaml")
    return description, description_samples(description, samples=count)


def test_mass_floor_effect_is_below_the_threshold() -> None:
    """F_a with the floor and with half of it: the difference is the half floor's effect. It is
    linear in the floor, so it is measured at a floor of 1e-4 kg (where it stands above
    round-off) and scaled back; at the shipped floor it must stay below 1e-10 of peak, two decades
    inside the exact level's 1e-8."""
    description, samples = _trimule_samples()
    large = 1e-4  # [kg]
    F = {floor: solve(build_mujoco_model(description, mass_floor_kg=floor), samples, soft=False).F_a
         for floor in (large, large / 2, MASS_FLOOR_KG, MASS_FLOOR_KG / 2)}
    peak = np.max(np.abs(F[MASS_FLOOR_KG]))
    effect_large = np.max(np.abs(F[large] - F[large / 2])) / peak
    assert effect_large > 1e-9  # the floor acts on F_a (L2_base, L3_base carry it on the R1 axis)
    assert effect_large * (MASS_FLOOR_KG / large) < 1e-10  # linear extrapolation to the shipped floor
    assert np.max(np.abs(F[MASS_FLOOR_KG] - F[MASS_FLOOR_KG / 2])) / peak < 1e-10


@pytest.mark.parametrize("spec", SPECS)
def test_mass_floor_effect_on_every_description(spec: str) -> None:
    """Every channel, every shipped description: the floor's effect (twice the change from
    halving it) stays below 1e-9 of the channel's peak, a decade inside the exact level's 1e-8
    (the largest, the spherical 3-RRR's F_c, is 5.1e-11)."""
    description = load_description(REPO / spec)
    samples = description_samples(description, samples=5)
    full, half = (solve(build_mujoco_model(description, mass_floor_kg=floor), samples, soft=False)
                  for floor in (MASS_FLOOR_KG, MASS_FLOOR_KG / 2))
    for a, b in ((full.F_a, half.F_a), (full.F_c, half.F_c)):
        if a.size == 0:  # a 6-DOF mechanism has no constraint channel
            continue
        peak = np.max(np.abs(a), axis=0)
        assert np.all(2.0 * np.max(np.abs(a - b), axis=0) < 1e-9 * np.maximum(peak, 1e-6 * np.max(peak)))


@pytest.mark.parametrize("spec", ["urdf/trimule/trimule_full.yaml", "urdf/exechon/exechon.yaml"])
def test_closure_rows_match_mujocos_equality_rows(spec: str) -> None:
    """The closure Jacobian built from site Jacobians spans MuJoCo's own equality rows (efc_J of
    mj_fwdPosition): connect rows are equal (same sign: MuJoCo's object 1 is the platform
    side), weld rotation rows are a rotation of them scaled by 1/2 (MuJoCo's quaternion error)."""
    description = load_description(REPO / spec)
    mm = build_mujoco_model(description)
    kin = MujocoKinematicsWorkspace(mm)
    q = home_qpos(mm, kin)
    kin.set_state(q)
    J = kin.fill_K()[: mm.closure_rows].copy()
    data = mujoco.MjData(mm.model)
    data.qpos[:] = q
    mujoco.mj_fwdPosition(mm.model, data)
    efc = np.array(data.efc_J).reshape(data.nefc, mm.nv)
    assert data.nefc == mm.closure_rows
    for c in mm.closures:
        rows = efc[c.rows]
        mine = J[c.rows]
        assert np.max(np.abs(rows[:3] - mine[:3])) < 1e-12, c.name
        if c.type == "weld":
            C, *_ = np.linalg.lstsq(mine[3:].T, rows[3:].T, rcond=None)
            assert np.max(np.abs(C.T @ mine[3:] - rows[3:])) < 1e-12
            assert np.allclose(4.0 * C @ C.T, np.eye(3), atol=1e-9)


def test_power_balance() -> None:
    """F_a . (actuated joint rates) = dE/dt, E = MuJoCo's kinetic + potential energy
    (``mj_energyVel`` + ``mj_energyPos``: armature included): the closure forces do no work on
    a motion that keeps the loops closed. dE/dt by a central difference over +-1e-4 s (error
    ~ dt^2/6 |E'''| ~ 1e-8 x ~1e3 W/s^2, far below the 1e-6 x peak power tolerance)."""
    description = load_description(REPO / "urdf/trimule/trimule.yaml")
    mm = build_mujoco_model(description)
    trajectory = description_trajectory(description)
    dt = 1e-4
    centres = np.linspace(0.0, 2.0, 9)[1:-1]
    times = np.sort(np.concatenate([np.linspace(0.0, 2.0, 9), centres - dt, centres + dt]))
    result = solve(mm, trajectory.evaluate(times), soft=False)
    data = mujoco.MjData(mm.model)

    def energy(k: int) -> float:
        data.qpos[:], data.qvel[:] = result.qpos[k], result.qvel[k]
        mujoco.mj_kinematics(mm.model, data)
        mujoco.mj_comPos(mm.model, data)
        mujoco.mj_makeM(mm.model, data)
        M = np.zeros((mm.nv, mm.nv))
        mujoco.mj_fullM(mm.model, data, M)
        potential = -sum(mm.model.body_mass[b] * (mm.model.opt.gravity @ data.xipos[b]) for b in range(mm.model.nbody))
        return 0.5 * result.qvel[k] @ M @ result.qvel[k] + potential

    power = np.einsum("ij,ij->i", result.F_a, result.qvel[:, mm.actuated_dof])
    peak = np.max(np.abs(power))
    for centre in centres:
        k = int(np.argmin(np.abs(times - centre)))
        dE = (energy(k + 1) - energy(k - 1)) / (times[k + 1] - times[k - 1])
        assert abs(power[k] - dE) < 1e-6 * peak, centre


def test_soft_answer_is_reported_and_far_from_exact() -> None:
    """mj_inverse at an exactly closed, consistent state: J a equals MuJoCo's reference
    acceleration -Jdot v (with J v = 0, r = 0), so the equality constraints carry no force
    (round-off against ~2 kN closure forces: this also checks our accelerations against MuJoCo's
    Jdot v), MuJoCo's actuated qfrc_inverse is far from F_a and the unactuated joints are asked
    for forces. Reported so that nobody trusts it as the inverse dynamics."""
    _, samples = _trimule_samples(5)
    result = solve(load_description(REPO / "urdf/trimule/trimule.yaml"), samples)
    soft = result.soft
    assert soft is not None and soft.solref == (0.02, 1.0)
    assert soft.max_exact_lambda > 1e3 and soft.max_constraint_force < 1e-9 * soft.max_exact_lambda
    assert np.all(soft.max_rel > 0.1)
    assert np.max(soft.unactuated_residual) > 100.0  # N or N m, against F_a peaks of ~2 kN
    doc = soft.as_json()
    assert set(doc) == {"solref", "solimp", "F_a_max_rel_to_exact", "max_unactuated_qfrc_inverse",
                        "max_constraint_force", "max_exact_lambda"}


@pytest.mark.parametrize("spec", ["urdf/trimule/trimule.yaml", "urdf/exechon/exechon.yaml"])
def test_recorded_residuals_from_mujocos_own_recursions(spec: str) -> None:
    """The closure velocity (``mj_objectVelocity``) and acceleration (``mj_objectAcceleration``)
    rows, evaluated by MuJoCo's recursive body motion rather than by the Jacobians the solve
    used, vanish to the floors of the Pinocchio side (1e-10 m/s, 1e-8 m/s^2 for unit-scale
    motion); the closure forces mapped by ``mj_applyFT`` balance the tree to 1e-12 of the
    largest F_a (round-off of sums of ~1e3 N terms)."""
    description = load_description(REPO / spec)
    result = solve(description, description_samples(description, samples=9), soft=False)
    r = result.residuals
    assert np.max(r["closure_velocity"]) < 1e-10
    assert np.max(r["site_acceleration"]) < 1e-8
    assert np.max(r["fext"]) < 1e-12 * np.max(np.abs(result.F_a))


def test_mujoco_reads_the_compiled_xacro_text(trimule_copy: Path) -> None:
    """A sidecar naming a xacro file: MuJoCo parses the description's compiled text (a xacro file
    is not a URDF), and the masses match."""
    from .test_xacro import _trimule_xacro

    _trimule_xacro(trimule_copy)
    sidecar = trimule_copy / "trimule_xacro.yaml"
    sidecar.write_text((trimule_copy / "trimule.yaml").read_text().replace("urdf: trimule.urdf", "urdf: trimule.urdf.xacro"))
    mm = build_mujoco_model(load_description(sidecar))
    assert mm.model.nv == 12 and inertia_mismatches(mm) == []
