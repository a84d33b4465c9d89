"""Dynamics of the screw solver (Eqs. 6-10) on the TriMule: statics with massless limbs, power
balance along the trajectory, mirror symmetry, and the paper's simplifications."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import Link, load_description
from pkm_dyn.mechanisms import trimule
from pkm_dyn.screw import PaperAssumptions, compile_description, solve, solve_joint_state
from pkm_dyn.screw.dynamics import dynamic_bodies
from pkm_dyn.screw.kinematics import configuration
from pkm_dyn.screw.position import solve_positions
from pkm_dyn.trajectory import CycloidalLissajous, description_samples, description_trajectory

TRIMULE = Path(__file__).resolve().parent.parent / "urdf" / "trimule"


@pytest.fixture(scope="module")
def paper():
    return load_description(TRIMULE / "trimule.yaml")


@pytest.fixture(scope="module")
def full():
    return load_description(TRIMULE / "trimule_full.yaml")


def _closed_form_W(A_point: np.ndarray) -> np.ndarray:
    """W of the TriMule at platform position ``A_point`` [m] from its closed-form geometry
    (docs/method.md), in K' (moments about A): unit forces along each active limb's u_i through its
    S centre A_i, then limb 4's constraint wrenches, the unit couple along
    c = (x × s2)/|x × s2| and the unit forces along s2 and n = s2 × s through O."""
    pose = trimule.inverse_kinematics(A_point)
    x = np.array([1.0, 0.0, 0.0])
    s2 = trimule.rot_x(pose.alpha_rad) @ np.array([0.0, 1.0, 0.0])
    s = pose.R_platform @ np.array([0.0, 0.0, 1.0])
    c = np.cross(x, s2) / np.linalg.norm(np.cross(x, s2))
    n = np.cross(s2, s)
    O = np.zeros(3)
    columns = []
    for i in (1, 2, 3):
        A_i = A_point + pose.R_platform @ trimule.A_OFFSETS_M[i]
        u = pose.limb_dirs[i]
        columns.append(np.concatenate([u, np.cross(A_i - A_point, u)]))
    columns.append(np.concatenate([np.zeros(3), c]))
    columns += [np.concatenate([d, np.cross(O - A_point, d)]) for d in (s2, n)]
    return np.column_stack(columns)


def test_statics_with_massless_limbs(paper) -> None:
    """Limb masses removed, zero velocity: the solver's W is the closed-form W of docs/method.md
    (each column up to the sign fixed by w_k . $_k > 0), and W F balances the platform's weight
    (wrench at A in K') with that independent W; A = I for the TriMule."""
    platform_body = paper.body_of(paper.platform_link)
    links = {name: (link if paper.body_of(name) == platform_body else Link(name=name, inertial=None))
             for name, link in paper.links.items()}
    limbs = tuple(dataclasses.replace(limb, bodies=()) for limb in paper.limbs)
    massless = dataclasses.replace(paper, links=links, limbs=limbs)
    model = compile_description(massless)
    assert [b.link for b in model.bodies] == ["platform"]
    rng = np.random.default_rng(1)
    points = np.array([0.0, -0.145, 0.75]) + rng.uniform(-0.3, 0.3, (8, 3))
    q = np.array([solve_positions(model, _still(point))[0] for point in points])
    zeros = np.zeros_like(q)
    result = solve_joint_state(massless, q, zeros, zeros)
    config = configuration(model, q, np.zeros(len(q)), use_task=False)
    F = np.concatenate([result.forces.F_a, result.forces.F_c], axis=1)
    inertial = paper.links["platform"].inertial
    m_g = inertial.mass_kg * np.asarray(paper.gravity_m_s2)
    for k, point in enumerate(points):
        W = _closed_form_W(point)
        signs = np.sign(np.einsum("ik,ik->k", W, config.W[k]))
        # round-off of unit vectors from a few rotations and 6x6 inverses (cond < 10)
        np.testing.assert_allclose(config.W[k], W * signs, rtol=0.0, atol=1e-12, err_msg=f"pose {k}")
        R = trimule.inverse_kinematics(point).R_platform
        weight_A = np.concatenate([m_g, np.cross(R @ inertial.com_m, m_g)])  # weight at the CoM, about A
        # round-off of 6x6 solves on ~800 N forces: ~1e-12 N; 1e-9 N leaves margin
        np.testing.assert_allclose((W * signs) @ F[k], -weight_A, rtol=0.0, atol=1e-9, err_msg=f"pose {k}")
    assert np.abs(F).max() > 100.0  # the check is not vacuous
    assert np.abs(F[:, 3:]).max() > 1.0  # the constraint columns carry load [N m, N]


def _still(point: np.ndarray):
    trajectory = CycloidalLissajous(center=point, amplitude=np.zeros(3), multiplier=np.ones(3), phase_rad=np.zeros(3),
                                    duration_s=1.0)
    return trajectory.evaluate(np.array([0.0]))


def _energy(description, result, assumptions: PaperAssumptions) -> np.ndarray:
    """Kinetic plus potential energy [J] from the solver's own body twists and poses."""
    model = compile_description(description)
    bodies, inertias = dynamic_bodies(model, assumptions)
    assert tuple(b.link for b in bodies) == result.body_names
    kinetic = 0.5 * np.einsum("nbi,bij,nbj->n", result.body_twists_L, inertias, result.body_twists_L)
    if not assumptions.neglect_armature:
        f = model.dof
        kinetic += 0.5 * np.sum(model.armature * result.qdot[:, :f] ** 2, axis=1)
    com_K = result.body_p_K + np.einsum("nbij,bj->nbi", result.body_R_K, np.array([b.com_m for b in bodies]))
    potential = -np.einsum("nbi,b,i->n", com_K, np.array([b.mass_kg for b in bodies]), description.gravity_m_s2)
    return kinetic + potential


@pytest.mark.parametrize("variant,assumptions", [
    ("trimule", PaperAssumptions.none()),
    ("trimule_full", PaperAssumptions.none()),
    ("trimule_full", PaperAssumptions.paper()),
    ("trimule_shared_frame", PaperAssumptions.none()),
], ids=["paper-model", "full", "full-paper-assumptions", "shared-frame"])
def test_power_balance_along_the_trajectory(variant: str, assumptions: PaperAssumptions) -> None:
    """F_a . qdot_a = d/dt (kinetic + potential energy), the derivative by a fourth-order central
    difference of the energy sampled along the TriMule's trajectory."""
    description = load_description(TRIMULE / f"{variant}.yaml")
    samples = description_samples(description, samples=801)
    result = solve(description, samples, assumptions=assumptions)
    energy = _energy(description, result, assumptions)
    dt = samples.time_s[1] - samples.time_s[0]
    d_energy = (-energy[4:] + 8 * energy[3:-1] - 8 * energy[1:-3] + energy[:-4]) / (12 * dt)
    power = np.sum(result.forces.F_a * result.qdot[:, :description.dof], axis=1)[2:-2]
    scale = np.abs(power).max()
    assert scale > 100.0  # W: the motion does work
    # fourth-order truncation dt^4 |E^(5)| / 30 ~ 1e-7 W at dt = 2.5 ms; round-off of energies of
    # ~1e3 J over 12 dt ~ 1e-10 W; 1e-6 relative is far below a missing term (percent level)
    np.testing.assert_allclose(power, d_energy, rtol=0.0, atol=1e-6 * scale)


def test_mirror_symmetry(paper) -> None:
    """Under x -> -x the TriMule maps to itself with limbs 2 and 3 swapped: F_a1 is unchanged,
    F_a2 and F_a3 swap; the constraint couple about c and the force along n (axial and
    mirrored vectors with no x part) change sign, the force along s2 does not."""
    rng = np.random.default_rng(17)
    base = CycloidalLissajous(center=np.array([0.07, -0.1, 0.78]), amplitude=rng.uniform(0.1, 0.25, 3),
                              multiplier=np.array([1.0, 2.0, 1.0]), phase_rad=rng.uniform(0, 2 * np.pi, 3), duration_s=1.5)
    mirror = CycloidalLissajous(center=base.center * [-1, 1, 1], amplitude=base.amplitude * [-1, 1, 1],
                                multiplier=base.multiplier, phase_rad=base.phase_rad, duration_s=base.duration_s)
    times = np.linspace(0.0, base.duration_s, 61)
    direct, mirrored = solve(paper, base.evaluate(times)), solve(paper, mirror.evaluate(times))
    Fa, Fa_m = direct.forces.F_a, mirrored.forces.F_a
    assert np.abs(Fa[:, 1] - Fa[:, 2]).max() > 50.0  # N: the path is not symmetric by itself
    # round-off of forces of ~1e3 N through cond < 10 solves: ~1e-12 relative; 1e-9 with margin
    scale = np.abs(Fa).max()
    np.testing.assert_allclose(Fa_m, Fa[:, [0, 2, 1]], atol=1e-9 * scale)
    np.testing.assert_allclose(mirrored.forces.F_c, direct.forces.F_c * [-1, 1, -1], atol=1e-9 * scale)


def test_paper_assumptions_reduce_the_full_model_to_the_paper_model(paper, full) -> None:
    """The full TriMule (S joints in the tree with masses, welds, products of inertia,
    armature) under all three simplifications is the paper model: the cut S joint's three
    revolutes (K's axes) and the tree's gimbal give the same wrenches of actuation and
    constraint, and every neglected term is gone."""
    samples = description_samples(paper, samples=101)
    reference = solve(paper, samples)
    simplified = solve(full, samples, assumptions=PaperAssumptions.paper())
    scale = np.abs(reference.forces.F_a).max()
    # round-off (~1e-12 relative) of two different chains through the same algebra
    np.testing.assert_allclose(simplified.forces.F_a, reference.forces.F_a, atol=1e-10 * scale)
    np.testing.assert_allclose(simplified.forces.F_c, reference.forces.F_c, atol=1e-10 * scale)


def test_each_simplification_acts_on_its_own(full) -> None:
    samples = description_samples(full, samples=41)
    complete = solve(full, samples)
    changes = {}
    for field in ("neglect_s_joint_bodies", "neglect_armature", "diagonal_active_inertia"):
        one = solve(full, samples, assumptions=PaperAssumptions(**{field: True}))
        changes[field] = (np.abs(one.forces.F_a - complete.forces.F_a).max(),
                          np.abs(one.forces.F_c - complete.forces.F_c).max())
    # each changes F_a by far more than round-off (1e-9 N)
    assert all(change[0] > 1e-3 for change in changes.values()), changes
    # the armature is the inertia of the actuated joints alone: no virtual motion moves it
    assert changes["neglect_armature"][1] < 1e-9
    # neglected S-joint bodies leave the result's bodies
    reduced = solve(full, samples, assumptions=PaperAssumptions(neglect_s_joint_bodies=True))
    assert not set(reduced.body_names) & set(full.s_joint_bodies)
    assert set(full.s_joint_bodies) <= set(complete.body_names)


def test_armature_term_is_armature_times_actuator_acceleration(full) -> None:
    """The armature adds armature * qddot_a to F_a, qddot_a from a five-point second difference
    of the closed-form actuated joint positions (docs/method.md inverse kinematics), not from the
    solver's own accelerations."""
    trajectory = description_trajectory(full)
    times = np.linspace(0.1, 0.9, 9) * trajectory.duration_s
    samples = trajectory.evaluate(times)
    with_armature = solve(full, samples)
    without = solve(full, samples, assumptions=PaperAssumptions(neglect_armature=True))
    armature = np.array([full.armature[name] for name in full.actuated_joints])
    h = 1e-3  # [s]: truncation h^4 |q^(6)| / 90 ~ 1e-11 m/s^2, round-off ~1e-16 / h^2 ~ 1e-10 m/s^2

    def actuated(t: float) -> np.ndarray:
        position = trajectory.evaluate(np.array([t])).position[0]
        joints = trimule.inverse_kinematics(position).joints
        return np.array([joints[name] for name in full.actuated_joints])

    expected = []
    for t in times:
        q = [actuated(t + j * h) for j in (-2, -1, 0, 1, 2)]
        expected.append(armature * (-q[0] + 16 * q[1] - 30 * q[2] + 16 * q[3] - q[4]) / (12 * h**2))
    scale = np.abs(expected).max()
    assert scale > 1.0  # N: the armature term is exercised
    # difference error ~1e-10 m/s^2 times armature ~10 kg, with margin
    np.testing.assert_allclose(with_armature.forces.F_a - without.forces.F_a, np.array(expected), rtol=0.0, atol=1e-7)


def test_force_series_metadata(paper) -> None:
    result = solve(paper, description_samples(paper, samples=11))
    series = result.forces
    assert series.solver == "screw" and series.mechanism == paper.name
    assert series.actuator_names == paper.actuated_joints and series.actuator_units == ("N", "N", "N")
    assert series.constraint_names == ("Mc", "Fs2", "Fn") and series.constraint_units == ("N m", "N", "N")
    assert 1.0 <= result.max_condition_number < 100.0
    assert result.condition_J.shape == (11, 4) and result.limb_names == ("limb1", "limb2", "limb3", "limb4")
