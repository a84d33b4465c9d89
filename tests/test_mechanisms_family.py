"""The mechanism family (Tricept-like, 3-RPS, Gough-Stewart, Exechon-like): each
description loads, its home configuration closes to round-off in Pinocchio, its trajectory stays
inside the workspace and away from singularities, its inertial data read back by an independent
URDF parser equal the generator's, and the committed files are the generator's current output.

The kinematics here are our own (Pinocchio frames + a Newton on closures and task coordinates),
independent of the generators' numpy Newton and of both solvers.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from pkm_dyn.description.loader import load_description
from pkm_dyn.description.model import Description
from pkm_dyn.description.tree import link_placements
from pkm_dyn.trajectory import description_samples

from .conftest import assert_generated_text

ROOT = Path(__file__).resolve().parents[1]

#: mechanism module -> (folder, stem). Each module has ``files()`` and ``bodies()``.
MECHANISMS = {
    "tricept": ("urdf/tricept", "tricept"),
    "three_rps": ("urdf/three_rps", "three_rps"),
    "stewart": ("urdf/stewart", "stewart"),
    "exechon": ("urdf/exechon", "exechon"),
}

#: 200 samples of each trajectory
SAMPLES = 200


def _spec(name: str) -> Path:
    folder, stem = MECHANISMS[name]
    return ROOT / folder / f"{stem}.yaml"


# ---- Pinocchio kinematics of a description ----------------------------------------------------
class PinKinematics:
    """Closure + task equations of a description on its Pinocchio model, frames by name."""

    def __init__(self, desc: Description) -> None:
        self.desc = desc
        self.model = pin.buildModelFromUrdf(desc.urdf_path)
        self.data = self.model.createData()
        self.frame_ids: dict[str, int] = {}
        names = [n for c in desc.closures.values() for n in (c.frame1, c.frame2)] + [t.frame for t in desc.task_coordinates]
        names.append(desc.reference_frame)
        for name in names:
            assert self.model.existFrame(name), f"{desc.sidecar_path}: frame {name!r} is not in the Pinocchio model"
            self.frame_ids[name] = self.model.getFrameId(name)
        self.joint_names = [n for n in self.model.names[1:]]
        for name in self.joint_names:
            assert self.model.joints[self.model.getJointId(name)].nq == 1, f"joint {name} is not 1-DOF with nq = 1"

    def q_of(self, values: dict[str, float]) -> np.ndarray:
        q = pin.neutral(self.model)
        for name in self.joint_names:
            q[self.model.joints[self.model.getJointId(name)].idx_q] = values[name]
        return q

    def values_of(self, q: np.ndarray) -> dict[str, float]:
        return {name: float(q[self.model.joints[self.model.getJointId(name)].idx_q]) for name in self.joint_names}

    def closure_residual(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, q)
        rows = []
        for c in self.desc.closures.values():
            M1, M2 = self.data.oMf[self.frame_ids[c.frame1]], self.data.oMf[self.frame_ids[c.frame2]]
            rows.append(M2.translation - M1.translation)
            if c.type == "weld":
                rows.append(M1.rotation @ pin.log3(M1.rotation.T @ M2.rotation))
        return np.concatenate(rows) if rows else np.zeros(0)

    def system(self, q: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residual and Jacobian (nv columns) of closures (K axes) and task coordinates."""
        model, data = self.model, self.data
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)

        def jac(name: str) -> np.ndarray:
            return pin.getFrameJacobian(model, data, self.frame_ids[name], pin.LOCAL_WORLD_ALIGNED)

        rows, jrows = [], []
        for c in self.desc.closures.values():
            M1, M2 = data.oMf[self.frame_ids[c.frame1]], data.oMf[self.frame_ids[c.frame2]]
            J1, J2 = jac(c.frame1), jac(c.frame2)
            rows.append(M2.translation - M1.translation)
            jrows.append(J2[:3] - J1[:3])
            if c.type == "weld":
                rows.append(M1.rotation @ pin.log3(M1.rotation.T @ M2.rotation))
                jrows.append(J2[3:] - J1[3:])
        for t, target in zip(self.desc.task_coordinates, targets):
            rows.append(np.array([t.axis_K @ data.oMf[self.frame_ids[t.frame]].translation - target]))
            jrows.append(t.axis_K @ jac(t.frame)[:3])
        return np.concatenate(rows), np.vstack(jrows)

    def solve(self, q0: np.ndarray, targets: np.ndarray, tol: float = 1e-13) -> np.ndarray:
        q = q0.copy()
        for _ in range(30):
            r, J = self.system(q, targets)
            if np.abs(r).max() < tol:
                return q
            q = pin.integrate(self.model, q, -np.linalg.solve(J, r))
        raise AssertionError(f"Newton did not converge: residual {np.abs(r).max():.3e}")

    def reference_velocity(self, q: np.ndarray, task_velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint velocity and the linear velocity of the reference point A for a task velocity."""
        _, J = self.system(q, np.zeros(len(self.desc.task_coordinates)))
        n_closure = J.shape[0] - len(task_velocity)
        v = np.linalg.solve(J, np.concatenate([np.zeros(n_closure), task_velocity]))
        JA = pin.getFrameJacobian(self.model, self.data, self.frame_ids[self.desc.reference_frame], pin.LOCAL_WORLD_ALIGNED)
        return v, JA[:3] @ v


# ---- screws of each limb (docs/method.md conventions: twist (v; w) at A, K axes) -------------------
def limb_screws(desc: Description, values: dict[str, float]) -> dict[str, list[tuple[str, np.ndarray]]]:
    """Per limb, its six (joint name, unit twist at A in K): tree joints, cut S revolutes (K's x,
    y, z through the S centre), virtual joints."""
    T = link_placements(desc.base_link, desc.joints, values)
    A = T[desc.reference_frame][:3, 3]

    def revolute(s: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.concatenate([np.cross(r - A, s), s])

    def prismatic(s: np.ndarray) -> np.ndarray:
        return np.concatenate([s, np.zeros(3)])

    out = {}
    for limb in desc.limbs:
        screws = []
        for name in limb.tree_joints:
            joint = desc.joints[name]
            Tc = T[joint.child]
            s = Tc[:3, :3] @ joint.axis
            screws.append((name, revolute(s, Tc[:3, 3]) if joint.type != "prismatic" else prismatic(s)))
        if limb.cut_joint_count:
            centre = T[desc.closures[limb.closure].frame1][:3, 3]
            for k, axis in enumerate(np.eye(3)):
                screws.append((f"{limb.closure}_cut{k}", revolute(axis, centre)))
        for vj in limb.virtual_joints:
            Tl = T[vj.link]
            s = Tl[:3, :3] @ vj.axis
            r = Tl[:3, :3] @ vj.point_m + Tl[:3, 3]
            screws.append((vj.name, revolute(s, r) if vj.type == "revolute" else prismatic(s)))
        out[limb.name] = screws
    return out


def wrench_matrix(desc: Description, screws: dict[str, list[tuple[str, np.ndarray]]]) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """W (unit wrenches of actuation then constraint, as columns), diag(A), and cond(J_i) per limb."""
    columns, a_diag, conds = [], [], []
    limbs = {}
    for limb in desc.limbs:
        J = np.column_stack([s for _, s in screws[limb.name]])
        conds.append(float(np.linalg.cond(J)))
        limbs[limb.name] = (np.linalg.inv(J), [n for n, _ in screws[limb.name]], J)
    wanted = list(desc.actuated_joints) + [vj.name for _, vj in desc.virtual_joints]
    for name in wanted:
        owners = [value for value in limbs.values() if name in value[1]]
        assert len(owners) == 1, f"joint {name} is on {len(owners)} limbs"
        Jinv, names, J = owners[0]
        k = names.index(name)
        row = Jinv[k]  # reciprocal to every other joint of the limb
        force = np.linalg.norm(row[:3])
        w = row / (force if force > 1e-9 * np.linalg.norm(row) else np.linalg.norm(row[3:]))
        columns.append(w)
        a_diag.append(float(w @ J[:, k]))
    return np.column_stack(columns), np.array(a_diag), conds


# ---- one trajectory study per mechanism, computed once ----------------------------------------
@dataclass
class Study:
    desc: Description
    kin: PinKinematics
    q: list[np.ndarray]
    cond_system: np.ndarray
    cond_limbs: np.ndarray  # (samples, limbs)
    cond_W: np.ndarray
    a_diag: np.ndarray  # (samples, 6)
    speed_A: np.ndarray
    joint_values: list[dict[str, float]]


_STUDIES: dict[str, Study] = {}


def study(name: str) -> Study:
    if name in _STUDIES:
        return _STUDIES[name]
    desc = load_description(_spec(name))
    kin = PinKinematics(desc)
    samples = description_samples(desc, samples=SAMPLES)
    q = kin.q_of(desc.home)
    qs, cs, cl, cw, ad, sp, jv = [], [], [], [], [], [], []
    for x, xd in zip(samples.position, samples.velocity):
        q = kin.solve(q, x)
        _, J = kin.system(q, x)
        values = kin.values_of(q)
        W, a_diag, conds = wrench_matrix(desc, limb_screws(desc, values))
        _, vA = kin.reference_velocity(q, xd)
        qs.append(q.copy())
        cs.append(np.linalg.cond(J))
        cl.append(conds)
        cw.append(np.linalg.cond(W))
        ad.append(a_diag)
        sp.append(np.linalg.norm(vA))
        jv.append(values)
    result = Study(desc, kin, qs, np.array(cs), np.array(cl), np.array(cw), np.array(ad), np.array(sp), jv)
    _STUDIES[name] = result
    return result


NAMES = sorted(MECHANISMS)


@pytest.mark.parametrize("name", NAMES)
def test_loads(name: str) -> None:
    desc = load_description(_spec(name))
    assert all(limb.joint_count == 6 for limb in desc.limbs)
    assert desc.dof + len(desc.virtual_joints) == 6
    assert desc.trajectory, "each description carries its own trajectory"


@pytest.mark.parametrize("name", NAMES)
def test_committed_files_are_current(name: str) -> None:
    folder, _ = MECHANISMS[name]
    module = importlib.import_module(f"pkm_dyn.mechanisms.{name}")
    for file_name, text in module.files().items():
        committed = (ROOT / folder / file_name).read_text()
        assert_generated_text(committed, text, f"{folder}/{file_name} is stale: run python -m pkm_dyn.mechanisms.{name} {folder}")


@pytest.mark.parametrize("name", NAMES)
def test_home_closes_to_round_off_in_pinocchio(name: str) -> None:
    desc = load_description(_spec(name))
    kin = PinKinematics(desc)
    residual = kin.closure_residual(kin.q_of(desc.home))
    assert np.abs(residual).max() < 1e-12, f"home closure error {np.abs(residual).max():.3e}"
    # and home is the start of the trajectory
    x0 = description_samples(desc, samples=2).position[0]
    values = [t.axis_K @ kin.data.oMf[kin.frame_ids[t.frame]].translation for t in desc.task_coordinates]
    np.testing.assert_allclose(values, x0, rtol=0.0, atol=1e-12, err_msg="home is not the trajectory's start")


@pytest.mark.parametrize("name", NAMES)
def test_inertias_read_back_by_yourdfpy(name: str) -> None:
    folder, stem = MECHANISMS[name]
    module = importlib.import_module(f"pkm_dyn.mechanisms.{name}")
    robot = yourdfpy.URDF.load(str(ROOT / folder / f"{stem}.urdf"), build_scene_graph=False, load_meshes=False)
    bodies = module.bodies()
    massive = {n for n, link in robot.link_map.items() if link.inertial is not None and link.inertial.mass > 0.0}
    assert massive == set(bodies), f"massive links {sorted(massive)} != generator bodies {sorted(bodies)}"
    for link_name, body in bodies.items():
        inertial = robot.link_map[link_name].inertial
        np.testing.assert_allclose(inertial.mass, body.mass_kg, rtol=1e-15, err_msg=link_name)
        np.testing.assert_allclose(inertial.origin[:3, 3], body.com_m, rtol=0, atol=1e-15, err_msg=link_name)
        np.testing.assert_allclose(inertial.origin[:3, :3], np.eye(3), rtol=0, atol=1e-15, err_msg=link_name)
        np.testing.assert_allclose(inertial.inertia, body.inertia, rtol=1e-15, atol=0, err_msg=link_name)
        body.check(link_name)  # positive definite, triangle inequality
        principal = np.linalg.eigvalsh(body.inertia)
        # plausible for a body of this mass and a machine of metre size: radius of gyration 1 cm .. 1 m
        gyration = np.sqrt(principal / body.mass_kg)
        assert np.all(gyration > 0.01) and np.all(gyration < 1.0), f"{link_name}: radii of gyration {gyration} m"


@pytest.mark.parametrize("name", NAMES)
def test_trajectory_inside_workspace(name: str) -> None:
    s = study(name)
    for values in s.joint_values:
        for jname, value in values.items():
            joint = s.desc.joints[jname]
            if joint.lower is not None:
                assert joint.lower <= value <= joint.upper, f"{jname} = {value} leaves [{joint.lower}, {joint.upper}]"


@pytest.mark.parametrize("name", NAMES)
def test_trajectory_well_conditioned(name: str) -> None:
    s = study(name)
    assert s.cond_system.max() < 1e3, f"closure + task Jacobian condition number up to {s.cond_system.max():.3g}"
    assert s.cond_limbs.max() < 1e3, f"limb screw matrices J_i condition number up to {s.cond_limbs.max():.3g}"
    assert s.cond_W.max() < 1e2, f"W condition number up to {s.cond_W.max():.3g}"
    # nothing approaches a singularity along the way: conditioning varies by less than a factor 3
    assert s.cond_system.max() < 3.0 * s.cond_system.min()
    assert np.all(s.cond_limbs.max(axis=0) < 3.0 * s.cond_limbs.min(axis=0))


@pytest.mark.parametrize("name", NAMES)
def test_virtual_joints_make_A_identity(name: str) -> None:
    """Each unit wrench has unit reciprocal product with its own joint's unit twist (docs/method.md)."""
    s = study(name)
    np.testing.assert_allclose(s.a_diag, 1.0, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_platform_speed_plausible(name: str) -> None:
    s = study(name)
    assert 0.1 <= s.speed_A.max() <= 1.0, f"peak speed of A {s.speed_A.max():.3f} m/s"


@pytest.mark.parametrize("name", NAMES)
def test_mobility_from_closure_rank_matches_actuators(name: str) -> None:
    """nv - rank(closure Jacobian) = f at home and along the trajectory (no redundant closure rows)."""
    s = study(name)
    for q in s.q[:: SAMPLES // 10]:
        _, J = s.kin.system(q, np.zeros(s.desc.dof))
        Jc = J[: J.shape[0] - s.desc.dof]
        sv = np.linalg.svd(Jc, compute_uv=False)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        assert rank == Jc.shape[0], f"closure rows are redundant: rank {rank} of {Jc.shape[0]}"
        assert s.kin.model.nv - rank == s.desc.dof


def test_exechon_like_moves_as_the_real_exechon() -> None:
    """The roll bearings that make the variant non-overconstrained are idle: along the trajectory
    the rolls stay at zero and limbs 1, 2 keep one plane (equal first U angles). Frozen rolls give
    back the real machine: 12 weld rows of rank 10, two redundant constraints."""
    s = study("exechon")
    rolls = np.array([[v["L1_roll"], v["L2_roll"]] for v in s.joint_values])
    np.testing.assert_allclose(rolls, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose([v["L1_U1"] for v in s.joint_values], [v["L2_U1"] for v in s.joint_values], rtol=0, atol=1e-12)
    model = s.kin.model
    roll_columns = [model.joints[model.getJointId(n)].idx_v for n in ("L1_roll", "L2_roll")]
    _, J = s.kin.system(s.q[SAMPLES // 3], np.zeros(3))
    Jc = np.delete(J[:12], roll_columns, axis=1)
    sv = np.linalg.svd(Jc, compute_uv=False)
    assert int(np.sum(sv > 1e-9 * sv[0])) == 10


def test_three_rps_has_parasitic_motion() -> None:
    """The 3-RPS task coordinates are three heights; x_A, y_A and the rotation about the platform
    normal follow from the constraints and are not zero along the trajectory (README values)."""
    s = study("three_rps")
    xs, ys, yaws = [], [], []
    for q in s.q:
        pin.framesForwardKinematics(s.kin.model, s.kin.data, q)
        M = s.kin.data.oMf[s.kin.frame_ids["A"]]
        xs.append(M.translation[0])
        ys.append(M.translation[1])
        yaws.append(np.arctan2(M.rotation[1, 0], M.rotation[0, 0]))
    for values, what in ((xs, "x_A"), (ys, "y_A"), (yaws, "yaw")):
        assert 1e-4 < np.ptp(values) < 0.05, f"{what} range {np.ptp(values):.3g}"
