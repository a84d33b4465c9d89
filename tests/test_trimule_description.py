"""The TriMule description reproduces the paper's Table 1 and Table 2 and closes at home."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from pkm_dyn.description import link_placements, load_description
from pkm_dyn.mechanisms import trimule

from .conftest import TRIMULE_DIR, TRIMULE_SPEC, assert_generated_text

REGENERATE = "regenerate with: python -m pkm_dyn.mechanisms.trimule urdf/trimule"

# Table 2: link -> (mass [kg], diag inertia at the centre of mass [kg m^2], r_C [m])
TABLE_2 = {
    "L1_ucross": (14.449, (0.059, 0.123, 0.168), (0, 0, 0)),
    "rotary_frame": (115.870, (1.172, 8.106, 8.628), (0, 0, 0)),
    "sleeve": (14.329, (0.126, 0.086, 0.115), (0, 0, 0)),
    "platform": (80.077, (16.066, 16.043, 0.638), (0, 0, -0.453)),
    **{f"L{i}_cylinder": (31.071, (4.541, 4.538, 0.062), (0, 0, -0.178)) for i in (1, 2, 3)},
    **{f"L{i}_rod": (11.449, (0.865, 0.865, 0.007), (0, 0, 0)) for i in (1, 2, 3)},
}
VARIANTS = ["trimule", "trimule_shared_frame"]


@pytest.mark.parametrize("stem", VARIANTS)
def test_inertia_read_back_by_yourdfpy_equals_table_2(stem: str) -> None:
    robot = yourdfpy.URDF.load(str(TRIMULE_DIR / f"{stem}.urdf"), load_meshes=False, build_scene_graph=False)
    massive = {name for name, link in robot.link_map.items() if link.inertial is not None}
    assert massive == set(TABLE_2)
    for name, (mass, diag, com) in TABLE_2.items():
        inertial = robot.link_map[name].inertial
        # the generator writes repr() of each value: exact decimal round trip
        assert inertial.mass == mass, name
        np.testing.assert_array_equal(np.diag(inertial.inertia), diag, err_msg=name)
        np.testing.assert_array_equal(inertial.inertia - np.diag(np.diag(inertial.inertia)), 0.0, err_msg=name)
        np.testing.assert_array_equal(inertial.origin[:3, 3], com, err_msg=name)
        np.testing.assert_array_equal(inertial.origin[:3, :3], np.eye(3), err_msg=name)


@pytest.mark.parametrize("stem", VARIANTS)
def test_inertia_read_back_by_pinocchio_equals_table_2(stem: str) -> None:
    model = pin.buildModelFromUrdf(str(TRIMULE_DIR / f"{stem}.urdf"))
    for name, (mass, diag, com) in TABLE_2.items():
        assert model.existFrame(name), name
        frame = model.frames[model.getFrameId(name)]
        inertia = model.inertias[frame.parentJoint]
        # every massive link is the child of a moving joint, so its frame is the joint frame
        np.testing.assert_allclose(frame.placement.homogeneous, np.eye(4), atol=0, err_msg=name)
        assert inertia.mass == pytest.approx(mass, rel=1e-15), name
        np.testing.assert_allclose(inertia.lever, com, atol=1e-15, err_msg=name)
        np.testing.assert_allclose(inertia.inertia, np.diag(diag), atol=1e-14, err_msg=name)


@pytest.mark.parametrize("stem", VARIANTS + ["trimule_full"])
def test_home_closes_to_1e_12_with_pinocchio(stem: str) -> None:
    description = load_description(TRIMULE_DIR / f"{stem}.yaml")
    model = pin.buildModelFromUrdf(description.urdf_path)
    data = model.createData()
    q = pin.neutral(model)
    for name, value in description.home.items():
        joint = model.joints[model.getJointId(name)]
        q[joint.idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    for closure in description.closures.values():
        assert model.existFrame(closure.frame1) and model.existFrame(closure.frame2)
        M1 = data.oMf[model.getFrameId(closure.frame1)]
        M2 = data.oMf[model.getFrameId(closure.frame2)]
        assert np.linalg.norm(M1.translation - M2.translation) < 1e-12, closure.name
        if closure.type == "weld":
            assert np.linalg.norm(pin.log3(M1.rotation.T @ M2.rotation)) < 1e-12, closure.name


def test_home_geometry_equals_table_1_and_method_md() -> None:
    description = load_description(TRIMULE_SPEC)
    X = link_placements(description.base_link, description.joints, description.home)
    A = X["A"][:3, 3]
    np.testing.assert_allclose(A, [0.0, 0.305, 0.75], atol=1e-15)  # start of the Eq. (11) circle
    expected_B = {1: (0, -0.555, 0), 2: (0.32, 0, 0), 3: (-0.32, 0, 0)}
    for i in (1, 2, 3):
        B_i = X[f"L{i}_cylinder"][:3, 3]  # cylinder frame origin = the limb's base pivot
        A_i = X[f"platform_S{i}"][:3, 3]
        np.testing.assert_allclose(B_i, expected_B[i], atol=1e-15)
        assert np.linalg.norm(A_i - A) == pytest.approx(0.135, abs=1e-15)  # |A A_i|
        assert np.linalg.norm(B_i) == pytest.approx(0.555 if i == 1 else 0.32, abs=1e-15)  # |B B_i|
        # the actuated joint variable is |B_i A_i|
        assert description.home[f"L{i}_P"] == pytest.approx(np.linalg.norm(A_i - B_i), abs=1e-14)
        # the rod's S frame and the platform's S frame coincide
        np.testing.assert_allclose(X[f"L{i}_S_rod"][:3, 3], A_i, atol=1e-14)
    # passive limb: |OA| is the P stroke, the platform orientation is Rx(alpha) Ry(beta)
    assert description.home["P4"] == pytest.approx(np.linalg.norm(A), abs=1e-15)
    R = trimule.rot_x(description.home["R1"]) @ trimule.rot_y(description.home["R2"])
    np.testing.assert_allclose(X["platform"][:3, :3], R, atol=1e-15)
    np.testing.assert_allclose(X["platform"][:3, :3] @ [0, 0, 1], A / np.linalg.norm(A), atol=1e-15)
    # body frames of docs/method.md: rotary frame z along s2 = R y; sleeve y along s2, z along s
    s2 = R @ [0, 1, 0]
    np.testing.assert_allclose(X["rotary_frame"][:3, 2], s2, atol=1e-15)
    np.testing.assert_allclose(X["rotary_frame"][:3, 0], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(X["sleeve"][:3, 1], s2, atol=1e-15)
    for i in (2, 3):
        np.testing.assert_allclose(X[f"L{i}_cylinder"][:3, 0], s2, atol=1e-15)  # x along s2
    u1 = X["platform_S1"][:3, 3] - X["L1_cylinder"][:3, 3]
    u1 /= np.linalg.norm(u1)
    w = np.cross([1, 0, 0], u1)
    w /= np.linalg.norm(w)
    np.testing.assert_allclose(X["L1_ucross"][:3, 2], w, atol=1e-15)  # second U axis
    np.testing.assert_allclose(X["L1_cylinder"][:3, 2], u1, atol=1e-15)  # z along the limb


def test_description_records() -> None:
    d = load_description(TRIMULE_SPEC)
    assert d.dof == 3
    assert d.actuated_joints == ("L1_P", "L2_P", "L3_P")
    assert [vj.name for _, vj in d.virtual_joints] == ["Mc", "Fs2", "Fn"]
    assert d.constraint_units == ("N m", "N", "N")
    assert d.actuator_units == ("N", "N", "N")
    assert [limb.joint_count for limb in d.limbs] == [6, 6, 6, 6]
    assert d.total_moving_mass_kg() == pytest.approx(14.449 + 3 * (31.071 + 11.449) + 115.870 + 14.329 + 80.077)
    np.testing.assert_array_equal(d.gravity_m_s2, [0, 0, 9.81])


def test_shared_frame_names_the_owner_of_the_rotary_frame() -> None:
    d = load_description(TRIMULE_DIR / "trimule_shared_frame.yaml")
    owners = {limb.name: limb.bodies for limb in d.limbs}
    assert "rotary_frame" in owners["limb4"]
    assert all("rotary_frame" not in owners[n] for n in ("limb1", "limb2", "limb3"))
    assert "R1" in d.limbs[1].tree_joints and "R1" in d.limbs[3].tree_joints


@pytest.mark.parametrize("variant", trimule.VARIANTS)
def test_committed_files_are_current(variant: str) -> None:
    stem = trimule.FILE_STEMS[variant]
    assert_generated_text((TRIMULE_DIR / f"{stem}.urdf").read_text(), trimule.build_urdf(variant), REGENERATE)
    assert_generated_text((TRIMULE_DIR / f"{stem}.yaml").read_text(), trimule.build_sidecar(variant), REGENERATE)


def test_committed_csv_variant_is_current() -> None:
    # trimule_csv.yaml: like the others; trimule_csv.csv: the same header and comment,
    # values equal to 1e-12 relative (the file's 12 significant digits; a platform whose libm
    # differs in the last ulp may round a 12th digit the other way)
    stem = trimule.CSV_STEM
    assert_generated_text((TRIMULE_DIR / f"{stem}.yaml").read_text(), trimule.build_sidecar("paper", csv=True),
                          REGENERATE)
    committed = (TRIMULE_DIR / f"{stem}.csv").read_text().splitlines()
    generated = trimule.build_csv_trajectory().splitlines()
    assert committed[:2] == generated[:2] and len(committed) == len(generated)
    np.testing.assert_allclose(np.loadtxt(committed[2:], delimiter=","), np.loadtxt(generated[2:], delimiter=","),
                               rtol=1e-12, atol=1e-15)


def test_the_loader_and_trajectory_never_import_pinocchio() -> None:
    # the screw-theory side builds on the loader: it must stay free of pinocchio
    import subprocess
    import sys

    code = ("import sys; from pkm_dyn.description import load_description; from pkm_dyn.trajectory import description_samples; "
            f"d = load_description({str(TRIMULE_SPEC)!r}); description_samples(d, samples=11); "
            "assert 'pinocchio' not in sys.modules, 'pinocchio was imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
